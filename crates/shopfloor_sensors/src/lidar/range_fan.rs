//! The `RangeFan` observation field: a coarse ring of range readings around the robot, like the
//! Pioneer 3-DX's ring of sonars, that every scenario can observe without configuring a
//! sensor. [`RANGE_FAN_BEAMS`] beams spread evenly over the full circle (the first straight
//! behind, counter-clockwise), [`RANGE_FAN_RANGE`] metres long at [`RANGE_FAN_HEIGHT`] above the
//! floor, from the robot's centre and true pose; each value is the exact distance to the
//! nearest wall, obstacle, post or person on the beam / [`RANGE_FAN_RANGE`], in `[0, 1]`
//! (`range_fan.0` .. `range_fan.31`; 32 beams, 11.25 degrees apart, so a post 1 m off falls on a beam). Unlike `Lidar`, it has no noise and needs no
//! `sensors.lidar`: it says what is around the robot in a way that means the same on every
//! floor.

use bevy_ecs::prelude::*;
use shopfloor_core::observation::{FieldElement, Observation, ObservationField};
use shopfloor_core::physics::Physics;
use shopfloor_core::prelude::*;
use shopfloor_core::scenario::{LidarConfig, VectorField};

use super::{Lidar, LidarScan};
use crate::sets::SensorSystems;

/// The field's name.
pub const RANGE_FAN: VectorField = VectorField::named("RangeFan");
/// Number of beams.
pub const RANGE_FAN_BEAMS: u32 = 32;
/// Longest reading, metres.
pub const RANGE_FAN_RANGE: f64 = 5.0;
/// Height of the beams above the floor, metres.
pub const RANGE_FAN_HEIGHT: f64 = 0.25;

/// The fan's geometry, as a noise-free lidar.
pub fn range_fan() -> Lidar {
    Lidar::new(&LidarConfig {
        beams: RANGE_FAN_BEAMS,
        fov_deg: 360.0,
        range: RANGE_FAN_RANGE,
        min_range: 0.0,
        noise_std: 0.0,
        rate_hz: None,
        mount: (0.0, 0.0, RANGE_FAN_HEIGHT),
    })
}

/// The field, registered by [`SensorsPlugin`](crate::SensorsPlugin).
pub fn range_fan_field() -> ObservationField {
    ObservationField::new(
        RANGE_FAN,
        |_: &Scenario| {
            (0..RANGE_FAN_BEAMS)
                .map(|k| FieldElement::new(k.to_string(), 0.0, 1.0))
                .collect()
        },
        |slot| {
            let fan = range_fan();
            let mut scan = LidarScan::empty(&fan);
            (move |physics: Res<Physics>,
                   q: Query<&Pose2, With<Robot>>,
                   mut obs: ResMut<Observation>| {
                let Ok(pose) = q.single() else {
                    return;
                };
                fan.scan(&physics, *pose, &mut scan);
                for (v, &r) in slot.values_mut(&mut obs).iter_mut().zip(&scan.ranges) {
                    *v = (r as f64 / RANGE_FAN_RANGE).clamp(0.0, 1.0) as f32;
                }
            })
            .after(SensorSystems::Lidar)
        },
    )
}
