//! # shopfloor_sensors
//!
//! The robot's senses, as plugins: a GPS ([`gps`]), an IMU ([`imu`]), wheel encoders
//! ([`encoders`]), an RGB-D camera rendered by columns ([`camera`]), a 2-D lidar ([`lidar`]),
//! an EKF pose estimator ([`estimator`]), the skipframe image stack ([`stack`]) and the
//! observation assembly ([`assembly`]). [`SensorsPlugin`] adds them all as the scenario's
//! `sensors` section configures them.
//!
//! Every sensor draws its noise from its own seeded stream (`sensors.gps`, `sensors.imu`,
//! `sensors.encoders`, `sensors.lidar`), reseeded at each reset: turning a sensor's noise on changes nothing
//! else in the episode. The sensor systems run in [`SensorSystems`] order inside
//! `SimSystems::Perceive` (and `ResetSystems::Perceive`, so a reset returns a first
//! observation).
//!
//! ```
//! use shopfloor_core::prelude::*;
//! use shopfloor_sensors::SensorsPlugin;
//!
//! let mut sim = SimBuilder::new(Scenario::bundled("factory").unwrap());
//! sim.add_plugin(SensorsPlugin);
//! let mut env = sim.build().unwrap();
//! let (obs, _) = env.reset(Some(1));
//! assert_eq!(obs.image.len(), 3 * 64 * 64);
//! env.step(0).unwrap();
//! assert!(env.info().metrics.contains_key("localization.rmse"));
//! ```

pub mod assembly;
pub mod camera;
pub mod encoders;
pub mod estimator;
pub mod gps;
pub mod imu;
pub mod lidar;
pub mod noise;
mod sets;
pub mod stack;

use bevy_ecs::prelude::*;
use serde::{Deserialize, Serialize};
use shopfloor_core::components::{EpisodeMetrics, Robot};
use shopfloor_core::scenario::LIDAR_FIELD;
use shopfloor_core::schedule::{Plugin, SimBuilder};

pub use assembly::ObservationAssemblyPlugin;
pub use camera::{CameraFrame, CameraPlugin, ColumnCamera, PixelLabel, render_reference};
pub use encoders::{EncoderPlugin, EncoderReading};
pub use estimator::{EstimatorPlugin, PoseEstimate};
pub use gps::{GpsFix, GpsPlugin};
pub use imu::{ImuPlugin, ImuReading};
pub use lidar::{Lidar, LidarPlugin, LidarScan, RANGE_FAN, scan_reference};
pub use sets::SensorSystems;
pub use stack::FrameStack;

/// The latest reading of every non-visual sensor, on the robot entity.
#[derive(Component, Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct SensorReadings {
    /// GPS fix (held between fixes).
    pub gps: GpsFix,
    /// Gyro heading, yaw rate and acceleration.
    pub imu: ImuReading,
    /// Encoder ticks and wheel speeds.
    pub encoders: EncoderReading,
}

/// All sensors, the estimator (when `sensors.estimator.enabled`), the camera (when
/// `sensors.camera.enabled`), the lidar (when `sensors.lidar` is `Some`), the `RangeFan` field
/// ([`lidar::range_fan`]) and the observation assembly.
#[derive(Debug, Clone, Copy, Default)]
pub struct SensorsPlugin;

impl Plugin for SensorsPlugin {
    fn build(&self, sim: &mut SimBuilder) {
        let s = sim.scenario_arc();
        sim.add_plugin(GpsPlugin)
            .add_plugin(ImuPlugin)
            .add_plugin(EncoderPlugin);
        if s.sensors.estimator.enabled {
            sim.add_plugin(EstimatorPlugin);
        }
        if s.sensors.camera.enabled {
            sim.add_plugin(CameraPlugin);
        }
        if s.sensors.lidar.is_some() {
            sim.add_plugin(LidarPlugin);
        } else if let Some(i) = s.observation.vector.iter().position(|f| *f == LIDAR_FIELD) {
            sim.fail(format!(
                "observation.vector[{i}]: Lidar is observed but sensors.lidar is None: \
                 add `lidar: Some(())` to the sensors section"
            ));
        }
        sim.register_observation_field(lidar::range_fan_field());
        sim.register_observation_field(lidar::range_sectors_field());
        sim.add_plugin(ObservationAssemblyPlugin);
    }
}

/// Inserts `component` on the robot entity unless it already has one of its type.
pub(crate) fn ensure_robot_component<C: Component>(sim: &mut SimBuilder, component: C) {
    let world = sim.world_mut();
    let robot = world
        .query_filtered::<Entity, With<Robot>>()
        .iter(world)
        .next();
    if let Some(e) = robot
        && !world.entity(e).contains::<C>()
    {
        world.entity_mut(e).insert(component);
    }
}

/// Sets a metric without allocating when it already exists (the per-step path).
pub(crate) fn set_metric(metrics: &mut EpisodeMetrics, name: &str, value: f64) {
    match metrics.values.get_mut(name) {
        Some(v) => *v = value,
        None => metrics.set(name, value),
    }
}
