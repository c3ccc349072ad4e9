//! A 2-D scanning lidar, as crowd-navigation simulators have it (IR-SIM, robot_sf): a
//! horizontal fan of beams at the mount height that sees walls, obstacles, gate posts and
//! people (whatever the plane of the beams cuts), not the robot's own body.
//!
//! **Geometry** ([`fan`]): the beams start at `mount = (forward, left, up)` in the robot
//! frame and spread evenly over `fov_deg`, centred on the heading, counted counter-clockwise
//! (a full circle starts straight behind). **Readings**: each beam's range is the distance to
//! its nearest hit, clamped to `[min_range, range]`; a beam that hits nothing within `range`
//! reads `range` and has no hit in [`LidarScan::hits`]. A solid is seen only if its top is at
//! or above the beams' height.
//!
//! **Scans**: [`Lidar::scan`] is the exact fast path (2-D crossings of the prisms' footprints,
//! [`scan`]); [`scan_reference`] casts one rapier ray per beam and checks it. [`LidarModel`]
//! adds the scan rate and the range noise, from the `sensors.lidar` stream. The observation
//! field `Lidar` ([`field`]) puts the ranges / `range` into the vector.

pub mod fan;
pub mod field;
pub mod model;
pub mod range_fan;
pub mod range_sectors;
pub mod reference;
pub mod scan;

use bevy_ecs::prelude::*;
use shopfloor_core::physics::Physics;
use shopfloor_core::prelude::*;
use shopfloor_core::rng::derive_rng;

pub use fan::Lidar;
pub use field::lidar_field;
pub use model::LidarModel;
pub use range_fan::{RANGE_FAN, range_fan_field};
pub use range_sectors::{RANGE_SECTORS, range_sectors_field};
pub use reference::{reference_beam, scan_reference};

use crate::ensure_robot_component;
use crate::sets::SensorSystems;

/// The latest scan, on the robot entity (held between scans).
#[derive(Component, Debug, Clone, PartialEq, Default)]
pub struct LidarScan {
    /// Range of each beam, metres, in `[min_range, range]`; `range` where nothing is hit.
    pub ranges: Vec<f32>,
    /// Whether each beam hit something within `range`.
    pub hits: Vec<bool>,
    /// Episode time of the scan, seconds.
    pub time: f64,
    /// The scan was taken during this control step (false while one is held).
    pub fresh: bool,
}

impl LidarScan {
    /// A scan of `lidar`'s size that sees nothing.
    pub fn empty(lidar: &Lidar) -> Self {
        Self {
            ranges: vec![lidar.range() as f32; lidar.beams()],
            hits: vec![false; lidar.beams()],
            time: 0.0,
            fresh: false,
        }
    }
}

/// The lidar mounted on the robot.
#[derive(Component, Debug, Clone)]
pub struct LidarSensor(pub LidarModel);

/// Adds the lidar (`sensors.lidar`): a [`LidarScan`] on the robot, taken in
/// [`SensorSystems::Lidar`], and the `Lidar` observation field. A scenario without
/// `sensors.lidar` fails the build.
#[derive(Debug, Clone, Copy, Default)]
pub struct LidarPlugin;

impl Plugin for LidarPlugin {
    fn build(&self, sim: &mut SimBuilder) {
        let s = sim.scenario_arc();
        let Some(cfg) = &s.sensors.lidar else {
            sim.fail("LidarPlugin: the scenario has no lidar: set sensors.lidar: Some(())");
            return;
        };
        let model = LidarModel::new(cfg, derive_rng(0, 0, "sensors.lidar"));
        let scan = LidarScan::empty(model.lidar());
        ensure_robot_component(sim, LidarSensor(model));
        ensure_robot_component(sim, scan);
        sim.add_reset_systems(ResetSystems::Init, reset_lidar)
            .add_perceive_systems(|| SensorSystems::Lidar.configure(lidar_system))
            .register_observation_field(lidar_field());
    }
}

fn reset_lidar(streams: Res<RngStreams>, mut q: Query<&mut LidarSensor, With<Robot>>) {
    for mut l in &mut q {
        l.0.restart(streams.stream("sensors.lidar"));
    }
}

fn lidar_system(
    clock: Res<SimClock>,
    physics: Res<Physics>,
    mut q: Query<(&Pose2, &mut LidarSensor, &mut LidarScan), With<Robot>>,
) {
    for (pose, mut sensor, mut scan) in &mut q {
        sensor.0.sample(clock.time, &physics, *pose, &mut scan);
    }
}
