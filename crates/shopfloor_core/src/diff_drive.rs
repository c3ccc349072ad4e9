//! Differential-drive kinematics: body command to wheel speeds with the rim-speed limit and
//! acceleration limits, and the exact arc integration of a constant `(v, w)`.

use crate::components::Pose2;
use crate::geometry::wrap_angle;
use crate::scenario::RobotConfig;

/// A differential-drive base.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiffDrive {
    /// Wheel radius, metres.
    pub wheel_radius: f64,
    /// Distance between the wheels, metres.
    pub axle_length: f64,
    /// Top rim speed of each wheel, m/s.
    pub max_speed: f64,
    /// Linear acceleration limit, m/s^2.
    pub max_linear_accel: Option<f64>,
    /// Angular acceleration limit, rad/s^2.
    pub max_angular_accel: Option<f64>,
}

impl DiffDrive {
    /// The base described by a scenario's robot section.
    pub fn from_config(r: &RobotConfig) -> Self {
        Self {
            wheel_radius: r.wheel_radius,
            axle_length: r.axle_length,
            max_speed: r.max_speed,
            max_linear_accel: r.max_linear_accel,
            max_angular_accel: r.max_angular_accel,
        }
    }

    /// Wheel angular rates `(left, right)` in rad/s for a body velocity.
    pub fn wheel_rates(&self, v: f64, w: f64) -> (f64, f64) {
        let half = self.axle_length * 0.5;
        (
            (v - w * half) / self.wheel_radius,
            (v + w * half) / self.wheel_radius,
        )
    }

    /// Body velocity `(v, w)` for wheel angular rates `(left, right)` in rad/s.
    pub fn body_velocity(&self, left: f64, right: f64) -> (f64, f64) {
        let vl = left * self.wheel_radius;
        let vr = right * self.wheel_radius;
        ((vl + vr) * 0.5, (vr - vl) / self.axle_length)
    }

    /// Scales a command down so that neither wheel rim exceeds `max_speed`, keeping the
    /// curvature (the ratio of `w` to `v`).
    pub fn limit(&self, v: f64, w: f64) -> (f64, f64) {
        let rim = v.abs() + w.abs() * self.axle_length * 0.5;
        if rim > self.max_speed && rim > 0.0 {
            let k = self.max_speed / rim;
            (v * k, w * k)
        } else {
            (v, w)
        }
    }

    /// Moves the current velocity toward the target within the acceleration limits over `dt`.
    pub fn ramp(&self, current: (f64, f64), target: (f64, f64), dt: f64) -> (f64, f64) {
        let step = |c: f64, t: f64, limit: Option<f64>| match limit {
            Some(a) => c + (t - c).clamp(-a * dt, a * dt),
            None => t,
        };
        (
            step(current.0, target.0, self.max_linear_accel),
            step(current.1, target.1, self.max_angular_accel),
        )
    }
}

/// Exact pose after driving a constant `(v, w)` for `dt` seconds from `pose`.
pub fn integrate_arc(pose: Pose2, v: f64, w: f64, dt: f64) -> Pose2 {
    let th = pose.theta;
    let dth = w * dt;
    if dth.abs() < 1e-9 {
        // Second-order expansion of the arc: exact to ~1e-18 m here.
        let mid = th + 0.5 * dth;
        Pose2 {
            x: pose.x + v * dt * mid.cos(),
            y: pose.y + v * dt * mid.sin(),
            theta: wrap_angle(th + dth),
        }
    } else {
        let r = v / w;
        Pose2 {
            x: pose.x + r * ((th + dth).sin() - th.sin()),
            y: pose.y - r * ((th + dth).cos() - th.cos()),
            theta: wrap_angle(th + dth),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> DiffDrive {
        DiffDrive::from_config(&RobotConfig::default())
    }

    #[test]
    fn wheel_round_trip() {
        let d = base();
        let (l, r) = d.wheel_rates(0.4, 0.7);
        let (v, w) = d.body_velocity(l, r);
        assert!((v - 0.4).abs() < 1e-12 && (w - 0.7).abs() < 1e-12);
    }

    #[test]
    fn limit_keeps_curvature() {
        let d = base();
        let (v, w) = d.limit(1.2, 2.0);
        assert!((v.abs() + w.abs() * 0.165 - 1.2).abs() < 1e-12);
        assert!((w / v - 2.0 / 1.2).abs() < 1e-12);
        assert_eq!(d.limit(0.3, 0.1), (0.3, 0.1));
    }

    #[test]
    fn ramp_respects_limits() {
        let mut d = base();
        d.max_linear_accel = Some(0.5);
        d.max_angular_accel = Some(1.0);
        assert_eq!(d.ramp((0.0, 0.0), (1.0, -1.0), 0.1), (0.05, -0.1));
    }

    #[test]
    fn full_circle_returns_home() {
        let mut p = Pose2 {
            x: 1.0,
            y: 2.0,
            theta: 0.3,
        };
        let w = 1.0;
        let n = 1000;
        let dt = std::f64::consts::TAU / w / n as f64;
        for _ in 0..n {
            p = integrate_arc(p, 0.5, w, dt);
        }
        assert!((p.x - 1.0).abs() < 1e-9 && (p.y - 2.0).abs() < 1e-9);
    }
}
