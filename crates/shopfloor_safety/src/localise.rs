//! Where the person a detector sees is, from the camera through the learned model (no ground
//! truth): occlusion attribution. The frame is scored once as it is and once with each of
//! [`STRIPS`] vertical strips blanked (depth 0 and black, what the camera shows where it sees
//! nothing); the strip whose blanking lowers the detector's evidence most (its logit:
//! `Detector::evidence`, which does not saturate as the probability does) holds what the
//! detector fired on. When no single strip lowers it, the frame is scored with only three
//! neighbouring strips kept, and the window that keeps the probability highest (above 0.5) is
//! the one. In that strip and its neighbours whose drop is at least half the
//! largest, the pixels above the floor (their height from the depth and the row's slope is
//! above [`FLOOR_Z`]) are split into depth layers (ranges apart by more than [`LAYER_GAP`]);
//! with more than one (a machine in front of a person), each of the nearest [`MAX_LAYERS`] is
//! blanked in turn and the one whose blanking lowers the evidence most is kept. Its nearest
//! pixel gives the estimate: its bearing (left positive, from the column) and its range (the
//! distance from the camera along the pixel's horizontal ray).
//!
//! A rule that needs to know whether the person is ahead, beside or how far (rather than only
//! whether one is near) calls [`locate`] with the robot's detector and frame: `1 + STRIPS`
//! detector passes, `1 + 2 STRIPS` with the fallback, and up to [`MAX_LAYERS`] more for the
//! layers (1.5 to 3.5 ms with the shipped CNN), so call it when the detector fires.
//! `tests/safety_localise.rs` measures it against the labels' ground truth on episodes the
//! detector never trained on.

use shopfloor_sensors::{CameraFrame, ColumnCamera};

use crate::SafetyError;
use crate::detector::Detector;

/// Vertical strips the frame is blanked in, one at a time.
pub const STRIPS: usize = 8;
/// Pixels whose surface lies lower than this above the floor are floor, metres.
pub const FLOOR_Z: f64 = 0.05;

/// Surfaces of the chosen strips lie in different layers when their ranges differ by more than
/// this, metres.
pub const LAYER_GAP: f64 = 0.3;
/// At most this many layers (the nearest) are tried, one detector pass each.
pub const MAX_LAYERS: usize = 3;

/// The index ranges of `solid` (sorted by range) that form depth layers: runs without a gap
/// above [`LAYER_GAP`], the nearest [`MAX_LAYERS`] of them.
fn depth_layers(solid: &[(f64, usize, usize)]) -> Vec<std::ops::Range<usize>> {
    let mut layers = Vec::new();
    let mut start = 0;
    for k in 1..=solid.len() {
        if k == solid.len() || solid[k].0 - solid[k - 1].0 > LAYER_GAP {
            layers.push(start..k);
            start = k;
            if layers.len() == MAX_LAYERS {
                break;
            }
        }
    }
    layers
}

/// Where the detected person is, as the camera sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PersonEstimate {
    /// Bearing from the optical axis, radians, left positive.
    pub bearing: f64,
    /// Horizontal distance from the camera to the nearest surface point, metres.
    pub range: f64,
    /// That point's depth along the optical axis, metres (what "a person is near" is defined
    /// by).
    pub depth: f64,
    /// The image column of that point.
    pub column: usize,
    /// The largest drop of the evidence when a strip was blanked (the kept window's probability
    /// when the fallback chose it).
    pub drop: f32,
}

/// The estimate for `frame` (see the module docs); `None` when no strip holds evidence (no
/// blanking lowers the probability and no window keeps it above 0.5) or no pixel above the
/// floor is in the chosen strips.
pub fn locate(
    detector: &mut dyn Detector,
    camera: &ColumnCamera,
    frame: &CameraFrame,
) -> Result<Option<PersonEstimate>, SafetyError> {
    let w = frame.width as usize;
    let evidence = detector.evidence(frame)?;
    let strip = w.div_ceil(STRIPS).max(1);
    let mut blanked = frame.clone();
    let mut drops = strip_drops(detector, frame, &mut blanked, strip, evidence)?;
    let (mut best, drop) = largest(&drops);
    if drop <= 0.0 {
        // A person wide enough that no single strip matters: keep three strips at a time
        // instead, blank the rest, and take the window the detector still fires on most.
        let kept = window_probabilities(detector, frame, &mut blanked, strip)?;
        let (k, p) = largest(&kept);
        if p <= 0.5 {
            return Ok(None);
        }
        best = k;
        drops.fill(0.0);
        drops[k] = p;
    }
    let drop = drops[best];
    let (lo, hi) = chosen_strips(&drops, best);
    let fx = camera.focal_length();
    let cz = camera.frame(Default::default()).0[2];
    let columns = (lo * strip).min(w)..((hi + 1) * strip).min(w);
    let solid = solid_pixels(frame, columns, fx, cz);
    let layers = depth_layers(&solid);
    let layer = if layers.len() > 1 {
        // Several surfaces one behind another (a machine in front, a person behind it): the
        // one whose blanking lowers the evidence most is what the detector fired on.
        strongest_layer(detector, frame, &mut blanked, &solid, &layers, evidence)?
    } else {
        0..solid.len()
    };
    let nearest = solid[layer].first().map(|&(range, _, u)| (range, u));
    Ok(nearest.map(|(range, column)| {
        let x = (column as f64 + 0.5 - w as f64 * 0.5) / fx;
        PersonEstimate {
            bearing: -x.atan(),
            range,
            depth: range / (1.0 + x * x).sqrt(),
            column,
            drop,
        }
    }))
}

/// Blanks pixel `i` of `frame`: depth 0 and black, what the camera shows where it sees nothing.
fn blank_pixel(frame: &mut CameraFrame, i: usize) {
    frame.depth[i] = 0.0;
    frame.rgb[3 * i..3 * i + 3].fill(0);
}

/// The index and value of the largest of `values`, the first of equals.
fn largest(values: &[f32]) -> (usize, f32) {
    let (k, &value) = values
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1).then(b.0.cmp(&a.0)))
        .expect("STRIPS > 0");
    (k, value)
}

/// How much blanking each strip of `strip` columns in turn lowers the detector's `evidence` on
/// `frame`; `blanked`, a copy of `frame`, is one again afterwards.
fn strip_drops(
    detector: &mut dyn Detector,
    frame: &CameraFrame,
    blanked: &mut CameraFrame,
    strip: usize,
    evidence: f32,
) -> Result<Vec<f32>, SafetyError> {
    let (w, h) = (frame.width as usize, frame.height as usize);
    let mut drops = Vec::with_capacity(STRIPS);
    for k in 0..STRIPS {
        let (u0, u1) = ((k * strip).min(w), ((k + 1) * strip).min(w));
        for v in 0..h {
            for u in u0..u1 {
                blank_pixel(blanked, v * w + u);
            }
        }
        drops.push(evidence - detector.evidence(blanked)?);
        for v in 0..h {
            let row = v * w;
            blanked.depth[row + u0..row + u1].copy_from_slice(&frame.depth[row + u0..row + u1]);
            blanked.rgb[3 * (row + u0)..3 * (row + u1)]
                .copy_from_slice(&frame.rgb[3 * (row + u0)..3 * (row + u1)]);
        }
    }
    Ok(drops)
}

/// The detector's probability on `frame` with only the window of three strips around each
/// strip kept (the rest blanked in `blanked`), one per strip.
fn window_probabilities(
    detector: &mut dyn Detector,
    frame: &CameraFrame,
    blanked: &mut CameraFrame,
    strip: usize,
) -> Result<Vec<f32>, SafetyError> {
    let (w, h) = (frame.width as usize, frame.height as usize);
    let mut kept = Vec::with_capacity(STRIPS);
    for k in 0..STRIPS {
        let (u0, u1) = (
            (k.saturating_sub(1) * strip).min(w),
            ((k + 2) * strip).min(w),
        );
        blanked.clone_from(frame);
        for v in 0..h {
            for u in (0..u0).chain(u1..w) {
                blank_pixel(blanked, v * w + u);
            }
        }
        kept.push(detector.probability(blanked)?);
    }
    Ok(kept)
}

/// The first and last of the strips around `best` whose drop is at least half of its own.
fn chosen_strips(drops: &[f32], best: usize) -> (usize, usize) {
    let drop = drops[best];
    // The best strip and the neighbours that carry at least half its evidence.
    let mut lo = best;
    while lo > 0 && drops[lo - 1] >= 0.5 * drop {
        lo -= 1;
    }
    let mut hi = best;
    while hi + 1 < STRIPS && drops[hi + 1] >= 0.5 * drop {
        hi += 1;
    }
    (lo, hi)
}

/// The pixels of `frame` in `columns` with a surface above the floor (`fx` the focal length,
/// `cz` the camera's height), as (range, pixel index, column), nearest first.
fn solid_pixels(
    frame: &CameraFrame,
    columns: std::ops::Range<usize>,
    fx: f64,
    cz: f64,
) -> Vec<(f64, usize, usize)> {
    let (w, h) = (frame.width as usize, frame.height as usize);
    // The solid pixels of the chosen strips: (range, pixel index, column).
    let mut solid: Vec<(f64, usize, usize)> = Vec::new();
    for u in columns {
        let x = (u as f64 + 0.5 - w as f64 * 0.5) / fx;
        for v in 0..h {
            let d = f64::from(frame.depth[v * w + u]);
            if d <= 0.0 {
                continue;
            }
            let slope = -(v as f64 + 0.5 - h as f64 * 0.5) / fx;
            if cz + slope * d < FLOOR_Z {
                continue;
            }
            solid.push((d * (1.0 + x * x).sqrt(), v * w + u, u));
        }
    }
    solid.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    solid
}

/// Of the `layers` of `solid`, the one whose blanking (in `blanked`) lowers the detector's
/// `evidence` on `frame` most, the first of equals.
fn strongest_layer(
    detector: &mut dyn Detector,
    frame: &CameraFrame,
    blanked: &mut CameraFrame,
    solid: &[(f64, usize, usize)],
    layers: &[std::ops::Range<usize>],
    evidence: f32,
) -> Result<std::ops::Range<usize>, SafetyError> {
    let mut best_layer = (0, f32::NEG_INFINITY);
    for (n, range) in layers.iter().enumerate() {
        blanked.clone_from(frame);
        for &(_, i, _) in &solid[range.clone()] {
            blank_pixel(blanked, i);
        }
        let drop = evidence - detector.evidence(blanked)?;
        if drop > best_layer.1 {
            best_layer = (n, drop);
        }
    }
    Ok(layers[best_layer.0].clone())
}

#[cfg(test)]
mod tests {
    use super::*;
    use shopfloor_core::scenario::CameraConfig;
    use shopfloor_sensors::PixelLabel;

    /// A stand-in detector: the probability is the share of person pixels still visible.
    struct CountsPeople;

    impl Detector for CountsPeople {
        fn probability(&mut self, frame: &CameraFrame) -> Result<f32, SafetyError> {
            let person = PixelLabel::Person.to_u8();
            let seen = frame
                .label
                .iter()
                .zip(&frame.depth)
                .filter(|(l, d)| **l == person && **d > 0.0)
                .count();
            Ok(seen as f32 / 100.0)
        }
        fn name(&self) -> String {
            "counts".into()
        }
    }

    /// The default camera and a frame of it: a wall at 3 m everywhere except where `surface`
    /// gives another depth and label for pixel `(u, v)`.
    fn camera_and_frame(
        surface: impl Fn(usize, usize) -> Option<(f32, PixelLabel)>,
    ) -> (ColumnCamera, CameraFrame) {
        let cfg = CameraConfig::default();
        let camera = ColumnCamera::new(&cfg, shopfloor_core::scenario::Rgb(0.5, 0.5, 0.5));
        let mut frame = camera.new_frame();
        let (w, h) = (frame.width as usize, frame.height as usize);
        for v in 0..h {
            for u in 0..w {
                let (depth, label) = surface(u, v).unwrap_or((3.0, PixelLabel::Wall));
                frame.depth[v * w + u] = depth;
                frame.label[v * w + u] = label.to_u8();
            }
        }
        (camera, frame)
    }

    #[test]
    fn the_blanked_strip_that_hides_the_person_gives_its_bearing_and_range() {
        // A person at 1.5 m in columns 44..48, rows 10..40.
        let (camera, mut frame) = camera_and_frame(|u, v| {
            ((44..48).contains(&u) && (10..40).contains(&v)).then_some((1.5, PixelLabel::Person))
        });
        let e = locate(&mut CountsPeople, &camera, &frame).unwrap().unwrap();
        assert!((44..48).contains(&e.column), "{e:?}");
        let x = (e.column as f64 + 0.5 - 32.0) / camera.focal_length();
        assert!((e.range - 1.5 * (1.0 + x * x).sqrt()).abs() < 1e-6, "{e:?}");
        assert!(e.bearing < 0.0, "right of the axis: {e:?}");
        // Nothing to attribute: no estimate.
        frame.label.fill(PixelLabel::Wall.to_u8());
        assert!(
            locate(&mut CountsPeople, &camera, &frame)
                .unwrap()
                .is_none()
        );
    }

    #[test]
    fn a_nearer_surface_in_the_same_strip_does_not_take_the_persons_range() {
        // A machine at 1 m in columns 40..48, rows 30..36, and a person at 2.2 m above it in
        // the same columns, rows 8..30: what the detector counts is the person, the nearest
        // surface of the strip is the machine.
        let (camera, frame) = camera_and_frame(|u, v| match ((40..48).contains(&u), v) {
            (true, 30..36) => Some((1.0, PixelLabel::Obstacle)),
            (true, 8..30) => Some((2.2, PixelLabel::Person)),
            _ => None,
        });
        let e = locate(&mut CountsPeople, &camera, &frame).unwrap().unwrap();
        assert!((40..48).contains(&e.column), "{e:?}");
        assert!(
            (e.depth - 2.2).abs() < 1e-6,
            "the person's depth, not the machine's: {e:?}"
        );
    }
}
