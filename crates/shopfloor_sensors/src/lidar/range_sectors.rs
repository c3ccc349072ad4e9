//! The `RangeSectors` observation field: the nearest thing around the robot in each of
//! [`SECTORS`] sectors of the full circle, as a lidar binned by sector reports it: a noise-free
//! fan of [`SECTORS`] x [`BEAMS_PER_SECTOR`] beams (about one degree apart) at
//! [`RANGE_FAN_HEIGHT`] from the robot's centre and true pose, each sector's value the least
//! range of its beams / [`RANGE_FAN_RANGE`], in `[0, 1]` (`range_sectors.0` ..
//! `range_sectors.31`, sector 0 centred straight behind, counter-clockwise). Where the 32 rays
//! of `RangeFan` slip past a gate post 0.2 m wide from 1.2 m away, the sectors see it from 5 m.
//! Like `RangeFan` it needs no sensor section and means the same on every floor.

use bevy_ecs::prelude::*;
use shopfloor_core::observation::{FieldElement, Observation, ObservationField};
use shopfloor_core::physics::Physics;
use shopfloor_core::prelude::*;
use shopfloor_core::scenario::{LidarConfig, VectorField};

use super::range_fan::{RANGE_FAN_HEIGHT, RANGE_FAN_RANGE};
use super::{Lidar, LidarScan};
use crate::sets::SensorSystems;

/// The field's name.
pub const RANGE_SECTORS: VectorField = VectorField::named("RangeSectors");
/// Number of sectors.
pub const SECTORS: u32 = 32;
/// Beams cast in each sector.
pub const BEAMS_PER_SECTOR: u32 = 12;

/// The fan's geometry: `SECTORS * BEAMS_PER_SECTOR` beams over the full circle, the first
/// `BEAMS_PER_SECTOR / 2` beams before straight behind, so sector `k` is centred on
/// `-180 + k * 360 / SECTORS` degrees like `RangeFan`'s beam `k`.
pub fn sector_fan() -> Lidar {
    Lidar::new(&LidarConfig {
        beams: SECTORS * BEAMS_PER_SECTOR,
        fov_deg: 360.0,
        range: RANGE_FAN_RANGE,
        min_range: 0.0,
        noise_std: 0.0,
        rate_hz: None,
        mount: (0.0, 0.0, RANGE_FAN_HEIGHT),
    })
}

/// The least range of each sector's beams, from a scan of [`sector_fan`]: beam `b` lies in
/// sector `((b + BEAMS_PER_SECTOR / 2) / BEAMS_PER_SECTOR) % SECTORS`.
pub fn sector_minima(ranges: &[f32], out: &mut [f32]) {
    out.fill(f32::INFINITY);
    let per = BEAMS_PER_SECTOR as usize;
    for (b, &r) in ranges.iter().enumerate() {
        let k = ((b + per / 2) / per) % SECTORS as usize;
        out[k] = out[k].min(r);
    }
}

/// The field, registered by [`SensorsPlugin`](crate::SensorsPlugin).
pub fn range_sectors_field() -> ObservationField {
    ObservationField::new(
        RANGE_SECTORS,
        |_: &Scenario| {
            (0..SECTORS)
                .map(|k| FieldElement::new(k.to_string(), 0.0, 1.0))
                .collect()
        },
        |slot| {
            let fan = sector_fan();
            let mut scan = LidarScan::empty(&fan);
            let mut minima = vec![0.0f32; SECTORS as usize];
            (move |physics: Res<Physics>,
                   q: Query<&Pose2, With<Robot>>,
                   mut obs: ResMut<Observation>| {
                let Ok(pose) = q.single() else {
                    return;
                };
                fan.scan(&physics, *pose, &mut scan);
                sector_minima(&scan.ranges, &mut minima);
                for (v, &r) in slot.values_mut(&mut obs).iter_mut().zip(&minima) {
                    *v = (r as f64 / RANGE_FAN_RANGE).clamp(0.0, 1.0) as f32;
                }
            })
            .after(SensorSystems::Lidar)
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn beams_fall_in_the_sector_centred_on_them() {
        let n = (SECTORS * BEAMS_PER_SECTOR) as usize;
        let mut ranges = vec![5.0f32; n];
        // Beam 0 looks straight behind, the middle of sector 0; the sixth before it (the last
        // beams of the circle) belongs to sector 0 too.
        ranges[n - BEAMS_PER_SECTOR as usize / 2] = 1.0;
        ranges[BEAMS_PER_SECTOR as usize * 3] = 2.0;
        let mut out = vec![0.0; SECTORS as usize];
        sector_minima(&ranges, &mut out);
        assert_eq!(out[0], 1.0);
        assert_eq!(out[3], 2.0);
        assert_eq!(out[1], 5.0);
    }
}
