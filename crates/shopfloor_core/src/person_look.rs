//! What a person looks like to the camera when `people.appearance.body` is `Human`: a
//! [`Look`] drawn per person and episode (height, shoulder width, top, trousers and skin
//! colours) and the body it gives at a pose and gait phase, as seven vertical prisms
//! ([`BodyPart`]s): two legs, the torso, two arms, the neck and the head.
//!
//! Proportions follow a standing adult of height `H` (scale `k = H / 1.75`): legs of radius
//! `0.065 k` from the floor to `0.48 H`, `0.085 k` either side of the centre line; the torso a box
//! `0.22 k` deep from `0.46 H` to `0.81 H`, as wide as the shoulders less both arms; arms of
//! radius `0.045 k` from `0.45 H` to `0.81 H` at the shoulders' ends; the neck (radius `0.05 k`) to
//! `0.87 H` and the head (radius `0.095 k`) to `H`. Walking swings the legs forward and back by
//! up to `0.1 k` (in opposition) and the arms by 60% of that against their leg, in a phase
//! that advances one cycle per stride of `1.4 k` metres; the swing fades in with speed up to
//! 0.6 m/s, so a standing person stands straight.
//!
//! The physics body stays the cylinder of `people.radius`: every part lies inside it
//! (validation keeps the shoulders within the diameter), so the lidar, contacts and the
//! label's "near" definition are those of the cylinder and only the camera sees the shape.

use bevy_ecs::prelude::*;
use rand::RngExt;

use crate::geometry::Vec2;
use crate::rng::SimRng;
use crate::scenario::{Appearance, Rgb};

/// One person's drawn appearance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Look {
    /// Standing height, metres.
    pub height: f64,
    /// Shoulder width (arm to arm), metres.
    pub shoulder: f64,
    /// Colour of the top (torso and arms).
    pub top: Rgb,
    /// Colour of the trousers (legs).
    pub legs: Rgb,
    /// Skin colour (neck and head).
    pub skin: Rgb,
    /// Hue of the top in degrees (`NaN` when the colours were pinned): what a detector's
    /// accuracy is broken down by.
    pub top_hue_deg: f64,
}

/// A person's look and gait on its entity (people of `Human` scenarios only).
#[derive(Component, Debug, Clone, Copy, PartialEq)]
pub struct PersonLook {
    /// The drawn look.
    pub look: Look,
    /// Gait phase, radians.
    pub phase: f64,
    /// Facing direction, radians (the walking direction while walking).
    pub heading: f64,
    /// Walking speed, m/s (sets the swing).
    pub speed: f64,
}

/// A vertical prism's footprint, world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PartShape {
    /// A disc.
    Disc {
        /// Centre, metres.
        centre: Vec2,
        /// Radius, metres.
        radius: f64,
    },
    /// A rectangle turned to `forward` (unit), half extents along and across it.
    Box {
        /// Centre, metres.
        centre: Vec2,
        /// Unit vector of the first axis.
        forward: Vec2,
        /// Half extent along `forward`, metres.
        half_along: f64,
        /// Half extent across `forward`, metres.
        half_across: f64,
    },
}

/// One part of a body: a footprint, its height range and its colour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyPart {
    /// Footprint.
    pub shape: PartShape,
    /// Bottom and top, metres above the floor.
    pub z: (f64, f64),
    /// Material colour.
    pub colour: Rgb,
}

/// Parts of one body.
pub const PARTS: usize = 7;

/// Draws a look from the scenario's ranges.
pub fn draw_look(a: &Appearance, rng: &mut SimRng) -> Look {
    let height = draw(rng, a.height_m);
    let shoulder = draw(rng, a.shoulder_m);
    let (top, legs, top_hue_deg) = match a.clothing.pinned {
        Some((top, legs)) => (top, legs, f64::NAN),
        None => {
            let (top, hue) = draw_clothing(a, rng);
            let (legs, _) = draw_clothing(a, rng);
            (top, legs, hue)
        }
    };
    let skin = if a.skin.is_empty() {
        Rgb(0.8, 0.6, 0.45)
    } else {
        a.skin[rng.random_range(0..a.skin.len())]
    };
    Look {
        height,
        shoulder,
        top,
        legs,
        skin,
        top_hue_deg,
    }
}

/// A clothing colour drawn from `a.clothing` (HSV), with its hue in degrees.
pub fn draw_clothing(a: &Appearance, rng: &mut SimRng) -> (Rgb, f64) {
    let c = &a.clothing;
    let hue = draw_hue(&c.hue_deg, rng);
    let s = draw(rng, c.saturation);
    let v = draw(rng, c.value);
    (hsv_to_rgb(hue, s, v), hue)
}

/// A hue uniform over the union of `ranges` (weighted by length), degrees.
pub fn draw_hue(ranges: &[(f64, f64)], rng: &mut SimRng) -> f64 {
    let total: f64 = ranges.iter().map(|(lo, hi)| (hi - lo).max(0.0)).sum();
    if ranges.is_empty() {
        return 0.0;
    }
    if total <= 0.0 {
        return ranges[0].0;
    }
    let mut x = rng.random_range(0.0..total);
    for &(lo, hi) in ranges {
        let len = (hi - lo).max(0.0);
        if x < len {
            return lo + x;
        }
        x -= len;
    }
    ranges[ranges.len() - 1].1
}

/// HSV (hue in degrees, saturation and value in `[0, 1]`) to RGB.
pub fn hsv_to_rgb(hue_deg: f64, s: f64, v: f64) -> Rgb {
    let h = hue_deg.rem_euclid(360.0) / 60.0;
    let c = v * s;
    let x = c * (1.0 - (h % 2.0 - 1.0).abs());
    let (r, g, b) = match h as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    Rgb((r + m) as f32, (g + m) as f32, (b + m) as f32)
}

fn draw(rng: &mut SimRng, r: (f64, f64)) -> f64 {
    crate::rng::draw_range(rng, r)
}

impl Look {
    /// Scale of the proportions (`height / 1.75`).
    fn scale(&self) -> f64 {
        self.height / 1.75
    }

    /// Metres walked per gait cycle.
    pub fn stride(&self) -> f64 {
        1.4 * self.scale()
    }

    /// The body at `centre`, facing `heading`, at gait `phase` while walking at `speed`.
    pub fn body(&self, centre: Vec2, heading: f64, phase: f64, speed: f64) -> [BodyPart; PARTS] {
        let k = self.scale();
        let h = self.height;
        let fwd = Vec2::new(heading.cos(), heading.sin());
        let left = Vec2::new(-fwd.y, fwd.x);
        let swing = 0.1 * k * (speed / 0.6).clamp(0.0, 1.0) * phase.sin();
        let disc = |c: Vec2, r: f64, z: (f64, f64), colour: Rgb| BodyPart {
            shape: PartShape::Disc {
                centre: c,
                radius: r,
            },
            z,
            colour,
        };
        let leg_r = 0.065 * k;
        let arm_r = 0.045 * k;
        let arm_off = self.shoulder * 0.5 - arm_r;
        let legs = (0.0, 0.48 * h);
        let arms = (0.45 * h, 0.81 * h);
        [
            disc(
                centre + left * (0.085 * k) + fwd * swing,
                leg_r,
                legs,
                self.legs,
            ),
            disc(
                centre - left * (0.085 * k) - fwd * swing,
                leg_r,
                legs,
                self.legs,
            ),
            BodyPart {
                shape: PartShape::Box {
                    centre,
                    forward: fwd,
                    half_along: 0.11 * k,
                    half_across: (arm_off - arm_r).max(0.05),
                },
                z: (0.46 * h, 0.81 * h),
                colour: self.top,
            },
            disc(
                centre + left * arm_off - fwd * (0.6 * swing),
                arm_r,
                arms,
                self.top,
            ),
            disc(
                centre - left * arm_off + fwd * (0.6 * swing),
                arm_r,
                arms,
                self.top,
            ),
            disc(centre, 0.05 * k, (0.81 * h, 0.87 * h), self.skin),
            disc(centre, 0.095 * k, (0.87 * h, h), self.skin),
        ]
    }
}

impl PersonLook {
    /// A person standing still, facing `heading`.
    pub fn new(look: Look, heading: f64) -> Self {
        Self {
            look,
            phase: 0.0,
            heading,
            speed: 0.0,
        }
    }

    /// Moves the gait on by a tick of `dt` seconds at world velocity `velocity`: the phase by
    /// the distance walked, the heading to the walking direction while walking.
    pub fn advance(&mut self, velocity: Vec2, dt: f64) {
        self.speed = velocity.norm();
        if self.speed > 0.05 {
            self.heading = velocity.y.atan2(velocity.x);
            self.phase = (self.phase
                + std::f64::consts::TAU * self.speed * dt / self.look.stride())
            .rem_euclid(std::f64::consts::TAU);
        }
    }

    /// The body at `centre` now.
    pub fn body(&self, centre: Vec2) -> [BodyPart; PARTS] {
        self.look.body(centre, self.heading, self.phase, self.speed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::derive_rng;
    use crate::scenario::BodyShape;

    fn human() -> Appearance {
        Appearance {
            body: BodyShape::Human,
            ..Appearance::default()
        }
    }

    #[test]
    fn hsv_primaries() {
        assert_eq!(hsv_to_rgb(0.0, 1.0, 1.0), Rgb(1.0, 0.0, 0.0));
        assert_eq!(hsv_to_rgb(120.0, 1.0, 1.0), Rgb(0.0, 1.0, 0.0));
        assert_eq!(hsv_to_rgb(240.0, 1.0, 0.5), Rgb(0.0, 0.0, 0.5));
        assert_eq!(hsv_to_rgb(77.0, 0.0, 0.3), Rgb(0.3, 0.3, 0.3));
    }

    #[test]
    fn hues_stay_in_their_ranges() {
        let mut rng = derive_rng(1, 2, "test");
        let ranges = [(0.0, 180.0), (260.0, 360.0)];
        let mut counts = [0usize; 2];
        for _ in 0..2000 {
            let h = draw_hue(&ranges, &mut rng);
            assert!(
                (0.0..180.0).contains(&h) || (260.0..360.0).contains(&h),
                "{h}"
            );
            counts[usize::from(h >= 260.0)] += 1;
        }
        // Weighted by length: 180 : 100.
        let share = counts[0] as f64 / 2000.0;
        assert!((share - 180.0 / 280.0).abs() < 0.04, "{share}");
    }

    #[test]
    fn every_part_lies_inside_the_physics_body() {
        let a = human();
        let mut rng = derive_rng(3, 0, "test");
        for i in 0..200 {
            let look = draw_look(&a, &mut rng);
            let phase = i as f64 * 0.37;
            for part in look.body(Vec2::new(1.0, 2.0), i as f64, phase, 1.5) {
                let reach = match part.shape {
                    PartShape::Disc { centre, radius } => {
                        (centre - Vec2::new(1.0, 2.0)).norm() + radius
                    }
                    PartShape::Box {
                        half_along,
                        half_across,
                        ..
                    } => half_along.hypot(half_across),
                };
                assert!(reach <= 0.25, "part reaches {reach} m");
                assert!(part.z.0 >= 0.0 && part.z.1 <= look.height + 1e-12);
            }
        }
    }

    #[test]
    fn walking_swings_the_legs_and_standing_does_not() {
        let look = draw_look(&human(), &mut derive_rng(0, 0, "test"));
        let mut p = PersonLook::new(look, 0.0);
        // How far apart the feet are along the facing direction.
        let legs_apart = |p: &PersonLook| {
            let b = p.body(Vec2::zeros());
            let fwd = Vec2::new(p.heading.cos(), p.heading.sin());
            match (b[0].shape, b[1].shape) {
                (PartShape::Disc { centre: l, .. }, PartShape::Disc { centre: r, .. }) => {
                    (l - r).dot(&fwd).abs()
                }
                _ => unreachable!(),
            }
        };
        assert!(legs_apart(&p) < 1e-12);
        for _ in 0..3 {
            p.advance(Vec2::new(0.0, 1.0), 0.1);
        }
        assert!((p.heading - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        // Facing +y, the legs swing along y.
        let b = p.body(Vec2::zeros());
        let (PartShape::Disc { centre: l, .. }, PartShape::Disc { centre: r, .. }) =
            (b[0].shape, b[1].shape)
        else {
            unreachable!()
        };
        assert!((l.y - r.y).abs() > 0.05, "{l:?} {r:?}");
        p.advance(Vec2::zeros(), 0.1);
        assert!(legs_apart(&p) < 1e-12 && p.speed == 0.0);
    }

    #[test]
    fn pinned_colours_are_worn() {
        let mut a = human();
        a.clothing.pinned = Some((Rgb(0.1, 0.2, 0.3), Rgb(0.4, 0.5, 0.6)));
        let look = draw_look(&a, &mut derive_rng(0, 0, "test"));
        assert_eq!(look.top, Rgb(0.1, 0.2, 0.3));
        assert_eq!(look.legs, Rgb(0.4, 0.5, 0.6));
        assert!(look.top_hue_deg.is_nan());
    }
}
