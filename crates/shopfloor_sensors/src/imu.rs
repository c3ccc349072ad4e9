//! IMU: a z-axis gyro with white noise and a random-walk bias, the heading integrated from it,
//! and a two-axis accelerometer in the robot frame.
//!
//! One sample per control step of length `dt`. The true yaw rate is the heading change over
//! the step divided by `dt` (so a noiseless gyro integrates to the true heading exactly), the
//! true forward acceleration is the change of the body speed over the step, and the lateral
//! one is the centripetal `v * w`. Per sample the `sensors.imu` stream gives four standard
//! normals, always in this order: gyro noise, bias walk, forward and lateral accelerometer
//! noise. Then
//!
//! - yaw rate `w_m = w + b + gyro_noise_std * n1`,
//! - heading `psi += w_m * dt` (wrapped to `(-pi, pi]`),
//! - bias `b += gyro_bias_walk * sqrt(dt) * n2` (starting at `gyro_bias`),
//! - acceleration `a_m = a + accel_noise_std * (n3, n4)`.
//!
//! At reset the heading is aligned with the true heading (as after a known docking pose or a
//! compass alignment); from there only the gyro drives it.

use bevy_ecs::prelude::*;
use serde::{Deserialize, Serialize};
use shopfloor_core::geometry::wrap_angle;
use shopfloor_core::prelude::*;
use shopfloor_core::rng::SimRng;
use shopfloor_core::scenario::ImuConfig;

use crate::noise::normal;
use crate::sets::SensorSystems;
use crate::{SensorReadings, ensure_robot_component};

/// The latest IMU reading.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ImuReading {
    /// Heading integrated from the gyro, radians in `(-pi, pi]`.
    pub heading: f64,
    /// Measured yaw rate, rad/s.
    pub yaw_rate: f64,
    /// Measured acceleration in the robot frame `(forward, left)`, m/s^2.
    pub accel: (f64, f64),
}

/// The IMU model, usable outside the ECS.
#[derive(Debug, Clone)]
pub struct ImuModel {
    cfg: ImuConfig,
    rng: SimRng,
    bias: f64,
    heading: f64,
    /// True heading and speed at the previous sample.
    prev: Option<(f64, f64)>,
    reading: ImuReading,
}

impl ImuModel {
    /// An IMU that has not sampled yet.
    pub fn new(cfg: &ImuConfig, rng: SimRng) -> Self {
        Self {
            cfg: cfg.clone(),
            rng,
            bias: cfg.gyro_bias,
            heading: 0.0,
            prev: None,
            reading: ImuReading::default(),
        }
    }

    /// The current (true) gyro bias, rad/s.
    pub fn bias(&self) -> f64 {
        self.bias
    }

    /// Takes a sample: the robot's true heading `theta` and speed `v` now, `dt` seconds after
    /// the previous sample. The first sample aligns the heading with `theta`.
    pub fn sample(&mut self, dt: f64, theta: f64, v: f64) -> ImuReading {
        let n_gyro = normal(&mut self.rng);
        let n_walk = normal(&mut self.rng);
        let n_fwd = normal(&mut self.rng);
        let n_lat = normal(&mut self.rng);
        let (w, a_fwd) = match self.prev {
            Some((theta0, v0)) if dt > 0.0 => (wrap_angle(theta - theta0) / dt, (v - v0) / dt),
            _ => {
                self.heading = theta;
                (0.0, 0.0)
            }
        };
        let first = self.prev.is_none() || dt <= 0.0;
        let w_m = w + self.bias + self.cfg.gyro_noise_std * n_gyro;
        if !first {
            self.heading = wrap_angle(self.heading + w_m * dt);
            self.bias += self.cfg.gyro_bias_walk * dt.sqrt() * n_walk;
        }
        self.prev = Some((theta, v));
        self.reading = ImuReading {
            heading: self.heading,
            yaw_rate: w_m,
            accel: (
                a_fwd + self.cfg.accel_noise_std * n_fwd,
                v * w + self.cfg.accel_noise_std * n_lat,
            ),
        };
        self.reading
    }

    /// The current reading.
    pub fn reading(&self) -> ImuReading {
        self.reading
    }
}

/// The IMU on the robot.
#[derive(Component, Debug, Clone)]
pub struct ImuSensor(pub ImuModel);

/// Adds the IMU (`sensors.imu`).
#[derive(Debug, Clone, Copy, Default)]
pub struct ImuPlugin;

impl Plugin for ImuPlugin {
    fn build(&self, sim: &mut SimBuilder) {
        let cfg = sim.scenario().sensors.imu.clone();
        ensure_robot_component(sim, SensorReadings::default());
        ensure_robot_component(
            sim,
            ImuSensor(ImuModel::new(
                &cfg,
                shopfloor_core::rng::derive_rng(0, 0, "sensors.imu"),
            )),
        );
        sim.add_reset_systems(ResetSystems::Init, reset_imu)
            .add_perceive_systems(|| SensorSystems::Imu.configure(imu_system));
    }
}

fn reset_imu(
    scenario: Res<ScenarioConfig>,
    streams: Res<RngStreams>,
    mut q: Query<&mut ImuSensor, With<Robot>>,
) {
    for mut imu in &mut q {
        imu.0 = ImuModel::new(&scenario.0.sensors.imu, streams.stream("sensors.imu"));
    }
}

fn imu_system(
    clock: Res<SimClock>,
    mut q: Query<(&Pose2, &BodyVelocity, &mut ImuSensor, &mut SensorReadings), With<Robot>>,
) {
    let dt = if clock.step == 0 {
        0.0
    } else {
        clock.control_period
    };
    for (pose, vel, mut imu, mut readings) in &mut q {
        readings.imu = imu.0.sample(dt, pose.theta, vel.v);
    }
}
