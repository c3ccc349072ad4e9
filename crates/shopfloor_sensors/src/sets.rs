//! The order of the sensor systems inside `SimSystems::Perceive` (and `ResetSystems::Perceive`).

use bevy_ecs::prelude::*;
use bevy_ecs::schedule::ScheduleConfigs;
use bevy_ecs::system::ScheduleSystem;

/// The phases of perception, in order. Each sensor system runs after every earlier phase, so
/// the order holds even when a plugin of an earlier phase is left out. Plugins that read
/// sensor data (a person detector, a recorder) order themselves after the phase they need
/// with [`SensorSystems::after_phase`], e.g. `SensorSystems::Camera.after_phase(system)`:
/// a plain `.after(SensorSystems::Lidar)` orders nothing in a world without a lidar (an empty
/// set), since the phases are ordered system by system, not set by set.
///
/// 1. [`SensorSystems::Gps`]: a new fix (or the held one).
/// 2. [`SensorSystems::Imu`]: gyro, integrated heading, accelerometer.
/// 3. [`SensorSystems::Encoders`]: tick counts and wheel speeds.
/// 4. [`SensorSystems::Estimate`]: the EKF fuses the readings; localisation metrics.
/// 5. [`SensorSystems::Camera`]: the RGB-D frame.
/// 6. [`SensorSystems::Lidar`]: the lidar scan.
/// 7. [`SensorSystems::Assemble`]: the frame stack and the observation.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SensorSystems {
    /// GPS fixes.
    Gps,
    /// Gyro and accelerometer.
    Imu,
    /// Wheel encoders.
    Encoders,
    /// Pose estimation.
    Estimate,
    /// Camera rendering.
    Camera,
    /// Lidar scans.
    Lidar,
    /// Frame stack and observation assembly.
    Assemble,
}

impl SensorSystems {
    /// All phases in order.
    pub const ORDER: [SensorSystems; 7] = [
        SensorSystems::Gps,
        SensorSystems::Imu,
        SensorSystems::Encoders,
        SensorSystems::Estimate,
        SensorSystems::Camera,
        SensorSystems::Lidar,
        SensorSystems::Assemble,
    ];

    /// Puts `systems` in this phase, after every earlier phase.
    pub fn configure<M>(
        self,
        systems: impl IntoScheduleConfigs<ScheduleSystem, M>,
    ) -> ScheduleConfigs<ScheduleSystem> {
        let mut configs = systems.in_set(self);
        for earlier in Self::ORDER.iter().take_while(|s| **s != self) {
            configs = configs.after(*earlier);
        }
        configs
    }

    /// Orders `systems` (outside every phase) after this phase and every earlier one, so they
    /// see every reading up to this phase whichever sensors the world has; add
    /// `.before(SensorSystems::Assemble)` to feed the observation.
    pub fn after_phase<M>(
        self,
        systems: impl IntoScheduleConfigs<ScheduleSystem, M>,
    ) -> ScheduleConfigs<ScheduleSystem> {
        let mut configs = systems.into_configs();
        for phase in Self::ORDER.iter() {
            configs = configs.after(*phase);
            if *phase == self {
                break;
            }
        }
        configs
    }
}

#[cfg(test)]
mod tests {
    use bevy_ecs::schedule::{LogLevel, ScheduleBuildSettings};

    use super::*;

    #[derive(Resource, Default)]
    struct Log(Vec<&'static str>);

    /// A schedule that refuses two systems writing the same data in no fixed order, with a GPS
    /// system and no lidar system.
    fn schedule(mine: ScheduleConfigs<ScheduleSystem>) -> Result<(), String> {
        let mut world = World::new();
        world.init_resource::<Log>();
        let mut schedule = Schedule::default();
        schedule.set_build_settings(ScheduleBuildSettings {
            ambiguity_detection: LogLevel::Error,
            ..Default::default()
        });
        schedule
            .add_systems(SensorSystems::Gps.configure(|mut log: ResMut<Log>| log.0.push("gps")));
        schedule.add_systems(mine);
        schedule
            .initialize(&mut world)
            .map_err(|e| format!("{e:?}"))?;
        schedule.run(&mut world);
        assert_eq!(world.resource::<Log>().0, ["gps", "mine"]);
        Ok(())
    }

    fn mine(mut log: ResMut<Log>) {
        log.0.push("mine");
    }

    #[test]
    fn after_phase_orders_after_every_earlier_phase_even_when_the_phase_is_empty() {
        schedule(SensorSystems::Lidar.after_phase(mine)).unwrap();
        schedule(SensorSystems::Gps.after_phase(mine)).unwrap();
        // The trap it avoids: after the (empty) lidar set alone is no order at all.
        let err = schedule(mine.after(SensorSystems::Lidar)).unwrap_err();
        assert!(err.to_lowercase().contains("ambigu"), "{err}");
    }
}
