//! The forces of the social-force model (Helbing & Molnar 1995), per unit mass, as pure
//! functions of positions and velocities:
//!
//! - driving: `(v0 e - v) / tau`, toward the desired velocity;
//! - another person `j`: the gradient of the potential `a exp(-b_ell / b)`, where `b_ell` is
//!   the semi-minor axis of the ellipse through the person with foci at `j` and at `j`'s next
//!   step `v_j step_time` (so a walker's potential reaches ahead of it), weighted by the
//!   anisotropy `lambda + (1 - lambda) (1 + cos phi) / 2` (`phi`: angle between the person's
//!   desired direction and the direction to `j`), plus the sidestep extension `side_bias`;
//! - a solid: `a_wall / b_wall exp(-d / b_wall)` away from its nearest point at distance `d`.

use shopfloor_core::geometry::Vec2;

use crate::params::SocialForceParams;

/// The semi-minor axis `b` of the ellipse with foci at the origin and at `y` through `r`
/// (Helbing & Molnar 1995: `2b = sqrt((|r| + |r - y|)^2 - |y|^2)`), and its gradient with
/// respect to `r`. With `y = 0` it is the distance `|r|` and the unit vector along `r`.
pub fn ellipse_b(r: Vec2, y: Vec2) -> (f64, Vec2) {
    let rn = r.norm();
    let ry = r - y;
    let ryn = ry.norm();
    let sum = rn + ryn;
    let b2 = 0.25 * (sum * sum - y.norm_squared());
    let b = b2.max(0.0).sqrt();
    let unit = |v: Vec2, n: f64| if n > 1e-12 { v / n } else { Vec2::zeros() };
    let dir = unit(r, rn) + unit(ry, ryn);
    if b < 1e-6 || dir.norm_squared() < 1e-18 {
        // On the segment between the foci: push straight away from the person.
        return (b, unit(r, rn));
    }
    (b, dir * (sum / (4.0 * b)))
}

/// The driving force toward the desired velocity.
pub fn driving(p: &SocialForceParams, vel: Vec2, desired: Vec2) -> Vec2 {
    (desired - vel) / p.tau
}

/// What a body needs to know about itself to feel the others.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Walker {
    /// Position, m.
    pub pos: Vec2,
    /// Unit desired direction (the heading while standing).
    pub dir: Vec2,
}

/// The repulsion on `me` from a body at `pos` moving at `vel`; `shift` is subtracted from
/// `b_ell` (the robot's extra radius over a person's), `weight` scales the result.
pub fn repulsion(
    p: &SocialForceParams,
    me: &Walker,
    pos: Vec2,
    vel: Vec2,
    shift: f64,
    weight: f64,
) -> Vec2 {
    let r = me.pos - pos;
    let (b_ell, grad) = ellipse_b(r, vel * p.step_time);
    let b_ell = (b_ell - shift).max(0.0);
    if b_ell > p.cutoff || weight == 0.0 {
        return Vec2::zeros();
    }
    let magnitude = p.a / p.b * (-b_ell / p.b).exp();
    let toward = match (-r).try_normalize(1e-12) {
        Some(t) => t,
        None => -me.dir,
    };
    let cos_phi = me.dir.dot(&toward);
    let w = p.lambda + (1.0 - p.lambda) * (1.0 + cos_phi) * 0.5;
    let mut f = grad * (magnitude * w);
    if p.side_bias > 0.0 && cos_phi > 0.0 {
        let right = Vec2::new(me.dir.y, -me.dir.x);
        f += right * (p.side_bias * magnitude * w * cos_phi);
    }
    f * weight
}

/// The repulsion from a solid whose nearest point to the person is `closest`.
pub fn wall(p: &SocialForceParams, pos: Vec2, closest: Vec2) -> Vec2 {
    let d = pos - closest;
    let dist = d.norm();
    if dist > p.cutoff || dist < 1e-12 {
        return Vec2::zeros();
    }
    d / dist * (p.a_wall / p.b_wall * (-dist / p.b_wall).exp())
}

/// Semi-implicit Euler on the velocity: `v + f dt`, clamped to `v_max`.
pub fn integrate(vel: Vec2, force: Vec2, dt: f64, v_max: f64) -> Vec2 {
    let v = vel + force * dt;
    let speed = v.norm();
    if speed > v_max && speed > 0.0 {
        v * (v_max / speed)
    } else {
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn numeric_grad(r: Vec2, y: Vec2) -> Vec2 {
        let h = 1e-6;
        let b = |r: Vec2| ellipse_b(r, y).0;
        Vec2::new(
            (b(r + Vec2::new(h, 0.0)) - b(r - Vec2::new(h, 0.0))) / (2.0 * h),
            (b(r + Vec2::new(0.0, h)) - b(r - Vec2::new(0.0, h))) / (2.0 * h),
        )
    }

    #[test]
    fn ellipse_axis_and_gradient() {
        // Standing still: b is the distance.
        let (b, g) = ellipse_b(Vec2::new(3.0, 4.0), Vec2::zeros());
        assert!((b - 5.0).abs() < 1e-12);
        assert!((g - Vec2::new(0.6, 0.8)).norm() < 1e-12);
        // A walker's potential reaches ahead: the same distance in front gives a smaller b.
        let y = Vec2::new(2.0, 0.0);
        let ahead = ellipse_b(Vec2::new(3.0, 0.0), y).0;
        let behind = ellipse_b(Vec2::new(-3.0, 0.0), y).0;
        assert!(ahead < behind, "{ahead} vs {behind}");
        // The closed-form gradient matches finite differences.
        for r in [
            Vec2::new(1.0, 0.7),
            Vec2::new(-2.0, 0.3),
            Vec2::new(0.4, -1.5),
        ] {
            let g = ellipse_b(r, y).1;
            assert!((g - numeric_grad(r, y)).norm() < 1e-5, "{r}: {g}");
        }
    }

    #[test]
    fn repulsion_pushes_away_stronger_in_front() {
        let p = SocialForceParams {
            side_bias: 0.0,
            ..Default::default()
        };
        let me = Walker {
            pos: Vec2::zeros(),
            dir: Vec2::new(1.0, 0.0),
        };
        let front = repulsion(&p, &me, Vec2::new(0.8, 0.0), Vec2::zeros(), 0.0, 1.0);
        let back = repulsion(&p, &me, Vec2::new(-0.8, 0.0), Vec2::zeros(), 0.0, 1.0);
        assert!(front.x < 0.0 && back.x > 0.0);
        assert!((front.norm() / back.norm() - 1.0 / p.lambda).abs() < 1e-9);
        // Magnitude: a / b exp(-d / b) for a standing person.
        let expected = p.a / p.b * (-0.8f64 / p.b).exp();
        assert!((front.norm() - expected).abs() < 1e-12);
        // The sidestep goes to the walker's right (-y when walking along +x).
        let biased = SocialForceParams::default();
        let f = repulsion(&biased, &me, Vec2::new(0.8, 0.0), Vec2::zeros(), 0.0, 1.0);
        assert!(f.y < 0.0);
        // Beyond the cutoff, and with zero weight, nothing.
        let far = repulsion(&p, &me, Vec2::new(2.5, 0.0), Vec2::zeros(), 0.0, 1.0);
        assert_eq!(far, Vec2::zeros());
        let ignored = repulsion(&p, &me, Vec2::new(0.8, 0.0), Vec2::zeros(), 0.0, 0.0);
        assert_eq!(ignored, Vec2::zeros());
    }

    #[test]
    fn wall_force_and_speed_clamp() {
        let p = SocialForceParams::default();
        let f = wall(&p, Vec2::new(0.3, 1.0), Vec2::new(0.0, 1.0));
        let expected = p.a_wall / p.b_wall * (-0.3f64 / p.b_wall).exp();
        assert!((f - Vec2::new(expected, 0.0)).norm() < 1e-12);
        let v = integrate(Vec2::new(1.0, 0.0), Vec2::new(10.0, 0.0), 0.1, 1.5);
        assert!((v.norm() - 1.5).abs() < 1e-12);
        let v = integrate(Vec2::new(1.0, 0.0), Vec2::new(-1.0, 0.0), 0.1, 1.5);
        assert!((v.x - 0.9).abs() < 1e-12);
    }
}
