//! The beam fan of a 2-D lidar: where the sensor sits on the robot, which way each beam
//! looks, which beams fall inside an angular span, and how a beam's hit becomes a reading.
//!
//! Beams are spread evenly over the field of view, centred on the heading and counted
//! counter-clockwise (to the left). A full circle (`fov_deg: 360`) has `beams` beams
//! `360 / beams` degrees apart starting straight behind (`-180`), so beam `beams / 2` looks
//! straight ahead when `beams` is even; a partial fan covers both of its edges
//! (`-fov / 2 .. fov / 2`, `fov / (beams - 1)` apart, one beam looks straight ahead).

use std::f64::consts::{PI, TAU};

use shopfloor_core::components::Pose2;
use shopfloor_core::scenario::{LidarConfig, Scenario};

/// Slack added to an angular span before picking its beams, radians: the span is computed
/// in floating point, and the crossing test after it is exact, so erring wide is free.
const ANGLE_MARGIN: f64 = 1e-9;

/// A 2-D lidar's geometry: the mount, the beams, the range limits. [`Lidar::scan`] is the
/// exact fast scan; `scan_reference` the per-beam ray-cast check of it.
#[derive(Debug, Clone, PartialEq)]
pub struct Lidar {
    beams: usize,
    /// Angle of beam 0 from the heading, radians (counter-clockwise positive).
    start: f64,
    /// Angle between neighbouring beams, radians (0 with a single beam).
    step: f64,
    /// The fan covers the full circle (beam indices wrap around).
    full: bool,
    range: f64,
    min_range: f64,
    mount: (f64, f64, f64),
    /// `(cos, sin)` of each beam's angle from the heading.
    dirs: Vec<[f64; 2]>,
}

impl Lidar {
    /// A lidar as configured.
    pub fn new(cfg: &LidarConfig) -> Self {
        let beams = cfg.beams.max(1) as usize;
        let full = cfg.fov_deg >= 360.0 - 1e-9;
        let fov = cfg.fov_deg.to_radians();
        let (start, step) = if full {
            (-PI, TAU / beams as f64)
        } else if beams == 1 {
            (0.0, 0.0)
        } else {
            (-0.5 * fov, fov / (beams - 1) as f64)
        };
        let dirs = (0..beams)
            .map(|k| {
                let (s, c) = (start + k as f64 * step).sin_cos();
                [c, s]
            })
            .collect();
        Self {
            beams,
            start,
            step,
            full,
            range: cfg.range,
            min_range: cfg.min_range,
            mount: cfg.mount,
            dirs,
        }
    }

    /// The lidar a scenario describes (`sensors.lidar`), if any.
    pub fn from_scenario(s: &Scenario) -> Option<Self> {
        s.sensors.lidar.as_ref().map(Self::new)
    }

    /// Number of beams.
    pub fn beams(&self) -> usize {
        self.beams
    }

    /// Maximum range, metres: what a beam that hits nothing reads.
    pub fn range(&self) -> f64 {
        self.range
    }

    /// Minimum range, metres: what a hit nearer than it reads.
    pub fn min_range(&self) -> f64 {
        self.min_range
    }

    /// Height of the beams above the floor, metres.
    pub fn height(&self) -> f64 {
        self.mount.2
    }

    /// Angle of beam `k` from the heading, radians, counter-clockwise.
    pub fn beam_angle(&self, k: usize) -> f64 {
        self.start + k as f64 * self.step
    }

    /// Where the beams start, `(x, y, z)` in the world, for a robot at `pose`.
    pub fn origin(&self, pose: Pose2) -> [f64; 3] {
        let (s, c) = pose.theta.sin_cos();
        let (f, l, u) = self.mount;
        [pose.x + f * c - l * s, pose.y + f * s + l * c, u]
    }

    /// The unit direction of beam `k` on the floor plane, for a robot at `pose`.
    pub fn beam_direction(&self, pose: Pose2, k: usize) -> [f64; 2] {
        rotate(self.dirs[k], pose.theta.sin_cos())
    }

    /// The unit directions of every beam in order, for a robot at `pose` (each the same as
    /// [`Self::beam_direction`] gives, for the cost of one `sin_cos`).
    pub fn beam_directions(&self, pose: Pose2) -> impl Iterator<Item = [f64; 2]> + '_ {
        let sc = pose.theta.sin_cos();
        self.dirs.iter().map(move |&d| rotate(d, sc))
    }

    /// The unit directions of every beam for a robot heading `theta`, into `out`.
    pub(crate) fn directions_into(&self, theta: f64, out: &mut Vec<[f64; 2]>) {
        let sc = theta.sin_cos();
        out.clear();
        out.extend(self.dirs.iter().map(|&d| rotate(d, sc)));
    }

    /// Calls `f` with every beam whose angle from the heading lies within `half` of `centre`
    /// (radians; `half >= PI` is every beam), each beam once.
    pub(crate) fn for_each_beam_within(&self, centre: f64, half: f64, mut f: impl FnMut(usize)) {
        let w = half + ANGLE_MARGIN;
        let n = self.beams;
        if w >= PI {
            (0..n).for_each(f);
            return;
        }
        if self.step == 0.0 {
            if wrap(centre).abs() <= w {
                f(0);
            }
            return;
        }
        if self.full {
            // The span is narrower than the circle, so it holds at most `n` beams.
            let lo = ((centre - w - self.start) / self.step).ceil() as i64;
            let hi = ((centre + w - self.start) / self.step).floor() as i64;
            for k in lo..=hi {
                f(k.rem_euclid(n as i64) as usize);
            }
            return;
        }
        // A partial fan lies inside (-PI, PI]; the span may reach it across the back.
        let c = wrap(centre);
        for shift in [-TAU, 0.0, TAU] {
            let lo = ((c + shift - w - self.start) / self.step).ceil().max(0.0);
            let hi = ((c + shift + w - self.start) / self.step)
                .floor()
                .min((n - 1) as f64);
            if lo <= hi {
                (lo as usize..=hi as usize).for_each(&mut f);
            }
        }
    }

    /// The reading of a beam whose nearest hit is at `t` metres (`None`: no hit): the range
    /// clamped to `[min_range, range]` and whether something was hit within `range`.
    pub fn reading(&self, t: Option<f64>) -> (f32, bool) {
        match t {
            Some(t) if t <= self.range => (t.max(self.min_range) as f32, true),
            _ => (self.range as f32, false),
        }
    }
}

fn rotate(d: [f64; 2], (s, c): (f64, f64)) -> [f64; 2] {
    [d[0] * c - d[1] * s, d[0] * s + d[1] * c]
}

/// An angle wrapped to `(-PI, PI]`.
pub(crate) fn wrap(a: f64) -> f64 {
    let r = a.rem_euclid(TAU);
    if r > PI { r - TAU } else { r }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lidar(beams: u32, fov_deg: f64) -> Lidar {
        Lidar::new(&LidarConfig {
            beams,
            fov_deg,
            ..LidarConfig::default()
        })
    }

    fn within(l: &Lidar, centre: f64, half: f64) -> Vec<usize> {
        let mut v = Vec::new();
        l.for_each_beam_within(centre, half, |k| v.push(k));
        v
    }

    #[test]
    fn full_circle_beams_wrap_around_the_back() {
        let l = lidar(8, 360.0);
        assert!((l.beam_angle(4)).abs() < 1e-15, "beam n/2 looks ahead");
        assert!((l.beam_angle(0) + PI).abs() < 1e-15);
        assert_eq!(within(&l, 0.0, 0.1), vec![4]);
        // Straight behind: beam 0 only (and no beam twice).
        assert_eq!(within(&l, PI, 0.1), vec![0]);
        let mut v = within(&l, PI, PI / 4.0 + 1e-6);
        v.sort();
        assert_eq!(v, vec![0, 1, 7]);
        assert_eq!(within(&l, 0.3, PI).len(), 8);
    }

    #[test]
    fn a_partial_fan_covers_both_edges() {
        let l = lidar(5, 180.0);
        assert!((l.beam_angle(0) + PI / 2.0).abs() < 1e-15);
        assert!((l.beam_angle(4) - PI / 2.0).abs() < 1e-15);
        assert_eq!(within(&l, 0.0, 0.1), vec![2]);
        assert_eq!(within(&l, PI, 0.1), Vec::<usize>::new());
        // A span across the back reaches the left edge from the other side.
        assert_eq!(within(&l, -PI, PI / 2.0 + 1e-6), vec![0, 4]);
        let one = lidar(1, 90.0);
        assert_eq!(within(&one, 0.05, 0.1), vec![0]);
        assert_eq!(within(&one, 1.0, 0.1), Vec::<usize>::new());
    }

    #[test]
    fn readings_follow_the_convention() {
        let l = lidar(4, 360.0);
        assert_eq!(l.reading(None), (10.0, false));
        assert_eq!(l.reading(Some(10.5)), (10.0, false));
        assert_eq!(l.reading(Some(3.0)), (3.0, true));
        assert_eq!(l.reading(Some(0.0)), (0.05, true));
    }
}
