//! The pose estimator: an extended Kalman filter that fuses wheel odometry, the gyro and GPS
//! fixes into a pose and velocity estimate, the classical baseline that learned policies are
//! compared with. It also scores itself: `localization.rmse`, `localization.final_error` and
//! `localization.heading_rmse` in the episode metrics.
//!
//! **State** `s = [x, y, theta, b]`: position (m), heading (rad) and gyro bias (rad/s).
//!
//! **Prediction** (every control step, odometry as the input): with `dl`, `dr` the wheel
//! distances from the encoder tick changes, `ds = (dl + dr) / 2`, `w_m` the measured yaw rate
//! and `dtheta = (w_m - b) dt`, the robot moves along the mid-step heading
//! `theta_m = theta + dtheta / 2`: `x += ds cos theta_m`, `y += ds sin theta_m`,
//! `theta += dtheta`, `b` constant. Input noise: `var(ds) = (odometry_noise * ds)^2 + q^2 / 12`
//! (`q` the rim length of one tick) and `var(w_m) = gyro_noise_std^2`; process noise on the
//! heading `heading_noise^2 dt` and on the bias `gyro_bias_walk^2 dt`.
//!
//! **Updates.**
//! 1. Gyro bias from the encoders, every step: `z = w_m - (dr - dl) / (axle_length dt)`
//!    measures `b`, with variance `gyro_noise_std^2` plus the encoders' (each wheel:
//!    `(odometry_noise * d)^2 + q^2 / 6`). When the wheels stand still this is exact
//!    zero-velocity information, so the bias settles quickly.
//! 2. GPS, on every fresh fix: `z = (x, y)` with variance `noise_std^2` per axis. A fix whose
//!    Mahalanobis distance exceeds `outlier_gate_sigma` is rejected; after three rejections in
//!    a row the filter re-localises on the fix (it had become overconfident).
//!
//! Covariance updates use the Joseph form, so `P` stays symmetric positive definite.
//!
//! **Start.** The first reading initialises the filter: position from the first fix
//! (variance `noise_std^2`), or from the centre of the start region (its spread as variance)
//! when the receiver has no fix yet; heading from the aligned IMU (std 0.01 rad); bias 0 with
//! std `max(|gyro_bias|, 0.005)` rad/s.

use bevy_ecs::prelude::*;
use nalgebra::{Matrix2, Matrix4, SMatrix, Vector2, Vector4};
use serde::{Deserialize, Serialize};
use shopfloor_core::geometry::wrap_angle;
use shopfloor_core::prelude::*;
use shopfloor_core::scenario::Start;

use crate::sets::SensorSystems;
use crate::{SensorReadings, ensure_robot_component, set_metric};

/// Noise parameters of the filter, from the scenario's estimator and sensor sections.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EkfParams {
    /// Relative std of each wheel's (and the mean) odometry distance.
    pub odometry_noise: f64,
    /// Heading process noise, rad per sqrt(s).
    pub heading_noise: f64,
    /// Mahalanobis gate for GPS fixes.
    pub outlier_gate_sigma: f64,
    /// Gyro white noise per sample, rad/s.
    pub gyro_noise_std: f64,
    /// Gyro bias random walk, rad/s per sqrt(s).
    pub gyro_bias_walk: f64,
    /// GPS noise per axis, m.
    pub gps_noise_std: f64,
    /// Rim length of one encoder tick, m.
    pub metres_per_tick: f64,
    /// Distance between the wheels, m.
    pub axle_length: f64,
}

impl EkfParams {
    /// The parameters a scenario describes.
    pub fn from_scenario(s: &Scenario) -> Self {
        let e = &s.sensors.estimator;
        Self {
            odometry_noise: e.odometry_noise,
            heading_noise: e.heading_noise,
            outlier_gate_sigma: e.outlier_gate_sigma,
            gyro_noise_std: s.sensors.imu.gyro_noise_std,
            gyro_bias_walk: s.sensors.imu.gyro_bias_walk,
            gps_noise_std: s.sensors.gps.noise_std,
            metres_per_tick: std::f64::consts::TAU * s.robot.wheel_radius
                / s.sensors.encoders.ticks_per_rev as f64,
            axle_length: s.robot.axle_length,
        }
    }
}

/// The extended Kalman filter, usable outside the ECS.
#[derive(Debug, Clone, PartialEq)]
pub struct Ekf {
    /// State `[x, y, theta, gyro_bias]`.
    pub state: Vector4<f64>,
    /// State covariance.
    pub cov: Matrix4<f64>,
    /// Noise parameters.
    pub params: EkfParams,
    /// GPS fixes accepted so far.
    pub gps_accepted: u32,
    /// GPS fixes rejected by the gate so far.
    pub gps_rejected: u32,
    rejected_in_a_row: u32,
}

/// Measurement variance floor, so a noiseless sensor never makes `S` singular.
const MIN_VAR: f64 = 1e-9;

impl Ekf {
    /// A filter at `pose` with diagonal initial variances.
    pub fn new(params: EkfParams, pose: Pose2, var_xy: f64, var_theta: f64, var_bias: f64) -> Self {
        Self {
            state: Vector4::new(pose.x, pose.y, pose.theta, 0.0),
            cov: Matrix4::from_diagonal(&Vector4::new(var_xy, var_xy, var_theta, var_bias)),
            params,
            gps_accepted: 0,
            gps_rejected: 0,
            rejected_in_a_row: 0,
        }
    }

    /// The estimated pose.
    pub fn pose(&self) -> Pose2 {
        Pose2 {
            x: self.state[0],
            y: self.state[1],
            theta: self.state[2],
        }
    }

    /// The estimated gyro bias, rad/s.
    pub fn bias(&self) -> f64 {
        self.state[3]
    }

    fn wheel_var(&self, d: f64) -> f64 {
        let q = self.params.metres_per_tick;
        (self.params.odometry_noise * d).powi(2) + q * q / 6.0
    }

    /// Propagates the state over `dt` seconds with wheel distances `dl`, `dr` (m) and the
    /// measured yaw rate `w_m` (rad/s).
    pub fn predict(&mut self, dl: f64, dr: f64, w_m: f64, dt: f64) {
        let p = self.params;
        let ds = 0.5 * (dl + dr);
        let theta = self.state[2];
        let dtheta = (w_m - self.state[3]) * dt;
        let tm = theta + 0.5 * dtheta;
        let (s, c) = tm.sin_cos();
        self.state[0] += ds * c;
        self.state[1] += ds * s;
        self.state[2] = wrap_angle(theta + dtheta);

        let mut f = Matrix4::identity();
        f[(0, 2)] = -ds * s;
        f[(0, 3)] = ds * s * dt * 0.5;
        f[(1, 2)] = ds * c;
        f[(1, 3)] = -ds * c * dt * 0.5;
        f[(2, 3)] = -dt;
        let mut g = SMatrix::<f64, 4, 2>::zeros();
        g[(0, 0)] = c;
        g[(1, 0)] = s;
        g[(0, 1)] = -ds * s * dt * 0.5;
        g[(1, 1)] = ds * c * dt * 0.5;
        g[(2, 1)] = dt;
        let q = p.metres_per_tick;
        let var_ds = (p.odometry_noise * ds).powi(2) + q * q / 12.0;
        let var_w = p.gyro_noise_std.powi(2);
        let u = Matrix2::new(var_ds, 0.0, 0.0, var_w);
        let mut qm = g * u * g.transpose();
        qm[(2, 2)] += p.heading_noise.powi(2) * dt;
        qm[(3, 3)] += p.gyro_bias_walk.powi(2) * dt;
        self.cov = f * self.cov * f.transpose() + qm;
        self.symmetrise();
    }

    /// Corrects the gyro bias with the encoders' yaw rate over the same step.
    pub fn update_bias(&mut self, dl: f64, dr: f64, w_m: f64, dt: f64) {
        if dt <= 0.0 {
            return;
        }
        let axle_dt = self.params.axle_length * dt;
        let w_enc = (dr - dl) / axle_dt;
        let var = self.params.gyro_noise_std.powi(2)
            + (self.wheel_var(dl) + self.wheel_var(dr)) / (axle_dt * axle_dt);
        let h = SMatrix::<f64, 1, 4>::new(0.0, 0.0, 0.0, 1.0);
        let innovation = (w_m - w_enc) - self.state[3];
        let s = (h * self.cov * h.transpose())[(0, 0)] + var.max(MIN_VAR);
        let k = self.cov * h.transpose() / s;
        self.state += k * innovation;
        self.joseph(&k, &h, &SMatrix::<f64, 1, 1>::new(var.max(MIN_VAR)));
    }

    /// Fuses a GPS fix with per-axis variance `var`. Returns whether it was accepted.
    pub fn update_gps(&mut self, z: (f64, f64), var: f64) -> bool {
        let var = var.max(MIN_VAR);
        let h = SMatrix::<f64, 2, 4>::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0);
        let r = Matrix2::from_diagonal_element(var);
        let nu = Vector2::new(z.0 - self.state[0], z.1 - self.state[1]);
        let s = h * self.cov * h.transpose() + r;
        let Some(s_inv) = s.try_inverse() else {
            return false;
        };
        let d2 = (nu.transpose() * s_inv * nu)[(0, 0)];
        if d2 > self.params.outlier_gate_sigma.powi(2) {
            self.gps_rejected += 1;
            self.rejected_in_a_row += 1;
            if self.rejected_in_a_row >= 3 {
                // Overconfident: re-localise on the fix, keeping heading and bias.
                self.state[0] = z.0;
                self.state[1] = z.1;
                for i in 0..4 {
                    for j in 0..2 {
                        self.cov[(i, j)] = 0.0;
                        self.cov[(j, i)] = 0.0;
                    }
                }
                self.cov[(0, 0)] = var;
                self.cov[(1, 1)] = var;
                self.rejected_in_a_row = 0;
            }
            return false;
        }
        let k = self.cov * h.transpose() * s_inv;
        self.state += k * nu;
        self.state[2] = wrap_angle(self.state[2]);
        self.joseph(&k, &h, &r);
        self.gps_accepted += 1;
        self.rejected_in_a_row = 0;
        true
    }

    fn joseph<const M: usize>(
        &mut self,
        k: &SMatrix<f64, 4, M>,
        h: &SMatrix<f64, M, 4>,
        r: &SMatrix<f64, M, M>,
    ) {
        let a = Matrix4::identity() - k * h;
        self.cov = a * self.cov * a.transpose() + k * r * k.transpose();
        self.symmetrise();
    }

    fn symmetrise(&mut self) {
        self.cov = (self.cov + self.cov.transpose()) * 0.5;
    }
}

/// The estimated pose and velocity of the robot, written every control step.
#[derive(Component, Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PoseEstimate {
    /// Estimated x, m.
    pub x: f64,
    /// Estimated y, m.
    pub y: f64,
    /// Estimated heading, radians in `(-pi, pi]`.
    pub theta: f64,
    /// Estimated forward speed, m/s.
    pub v: f64,
    /// Estimated yaw rate (bias-corrected gyro), rad/s.
    pub w: f64,
    /// Covariance of `(x, y, theta)`.
    pub covariance: [[f64; 3]; 3],
    /// Estimated gyro bias, rad/s.
    pub gyro_bias: f64,
}

impl PoseEstimate {
    /// The estimate as a pose.
    pub fn pose(&self) -> Pose2 {
        Pose2 {
            x: self.x,
            y: self.y,
            theta: self.theta,
        }
    }
}

/// The filter on the robot and its running errors against ground truth.
#[derive(Component, Debug, Clone, Default)]
pub struct PoseEstimator {
    /// The filter; `None` until the first reading of an episode.
    pub filter: Option<Ekf>,
    sum_sq_pos: f64,
    sum_sq_heading: f64,
    samples: u64,
}

/// Adds the EKF (`sensors.estimator`): the [`PoseEstimate`] component and the localisation
/// metrics. Needs the GPS, IMU and encoder plugins.
#[derive(Debug, Clone, Copy, Default)]
pub struct EstimatorPlugin;

impl Plugin for EstimatorPlugin {
    fn build(&self, sim: &mut SimBuilder) {
        ensure_robot_component(sim, SensorReadings::default());
        ensure_robot_component(sim, PoseEstimator::default());
        ensure_robot_component(sim, PoseEstimate::default());
        sim.add_reset_systems(ResetSystems::Init, reset_estimator)
            .add_perceive_systems(|| SensorSystems::Estimate.configure(estimator_system));
    }
}

fn reset_estimator(mut q: Query<&mut PoseEstimator, With<Robot>>) {
    for mut e in &mut q {
        *e = PoseEstimator::default();
    }
}

/// The filter's start for the first readings of an episode.
pub fn initial_filter(s: &Scenario, readings: &SensorReadings) -> Ekf {
    let params = EkfParams::from_scenario(s);
    let gps = &readings.gps;
    let (x, y, var_xy) = if gps.valid {
        (gps.x, gps.y, params.gps_noise_std.powi(2))
    } else {
        let (x, y) = crate::gps::nominal_start(s);
        let spread = match &s.robot.start {
            Start::Pose { .. } => 0.0,
            Start::Region { min, max, .. } => {
                ((max.0 - min.0).powi(2)).max((max.1 - min.1).powi(2)) / 12.0
            }
        };
        (x, y, spread + params.gps_noise_std.powi(2) + 0.01)
    };
    let pose = Pose2 {
        x,
        y,
        theta: readings.imu.heading,
    };
    let var_bias = s.sensors.imu.gyro_bias.abs().max(0.005).powi(2);
    Ekf::new(params, pose, var_xy, 0.01f64.powi(2), var_bias)
}

fn estimator_system(
    clock: Res<SimClock>,
    scenario: Res<ScenarioConfig>,
    mut metrics: ResMut<EpisodeMetrics>,
    mut q: Query<
        (
            &Pose2,
            &SensorReadings,
            &mut PoseEstimator,
            &mut PoseEstimate,
        ),
        With<Robot>,
    >,
) {
    let dt = clock.control_period;
    for (truth, readings, mut est, mut out) in &mut q {
        let est = est.as_mut();
        let (dl, dr) = {
            let q = EkfParams::from_scenario(&scenario.0).metres_per_tick;
            let d = readings.encoders.delta_ticks;
            (d.0 as f64 * q, d.1 as f64 * q)
        };
        let w_m = readings.imu.yaw_rate;
        match est.filter.as_mut() {
            None => est.filter = Some(initial_filter(&scenario.0, readings)),
            Some(f) => {
                f.predict(dl, dr, w_m, dt);
                f.update_bias(dl, dr, w_m, dt);
                if readings.gps.fresh {
                    let var = f.params.gps_noise_std.powi(2);
                    f.update_gps((readings.gps.x, readings.gps.y), var);
                }
            }
        }
        let Some(f) = est.filter.as_ref() else {
            continue;
        };
        let pose = f.pose();
        let mut cov = [[0.0; 3]; 3];
        for (i, row) in cov.iter_mut().enumerate() {
            for (j, c) in row.iter_mut().enumerate() {
                *c = f.cov[(i, j)];
            }
        }
        let first = clock.step == 0;
        *out = PoseEstimate {
            x: pose.x,
            y: pose.y,
            theta: pose.theta,
            v: if first { 0.0 } else { 0.5 * (dl + dr) / dt },
            w: w_m - f.bias(),
            covariance: cov,
            gyro_bias: f.bias(),
        };
        let e2 = (pose.x - truth.x).powi(2) + (pose.y - truth.y).powi(2);
        let eh = wrap_angle(pose.theta - truth.theta);
        est.sum_sq_pos += e2;
        est.sum_sq_heading += eh * eh;
        est.samples += 1;
        let n = est.samples as f64;
        set_metric(
            &mut metrics,
            "localization.rmse",
            (est.sum_sq_pos / n).sqrt(),
        );
        set_metric(&mut metrics, "localization.final_error", e2.sqrt());
        set_metric(
            &mut metrics,
            "localization.heading_rmse",
            (est.sum_sq_heading / n).sqrt(),
        );
    }
}
