//! Observations from ground truth, for core-only tests, benchmarks and planners.

use bevy_ecs::prelude::*;

use super::{BuiltinFieldsPlugin, ObservationAssembly, ObservationSystems, VectorReadings};
use crate::components::{BodyVelocity, Pose2, Robot, ScenarioConfig, Wheels};
use crate::diff_drive::DiffDrive;
use crate::mission::MissionState;
use crate::schedule::{Plugin, SimBuilder};

/// Assembles observations from ground truth: the vector fields from the true pose and wheel
/// speeds, no image and no noise. For core-only tests, benchmarks and planners; real runs use
/// `shopfloor_sensors::SensorsPlugin`. Adds the [`BuiltinFieldsPlugin`].
#[derive(Debug, Clone, Copy, Default)]
pub struct TruthObservationPlugin;

impl Plugin for TruthObservationPlugin {
    fn build(&self, sim: &mut SimBuilder) {
        sim.add_plugin(BuiltinFieldsPlugin)
            .insert_resource(ObservationAssembly { image_shape: None })
            .add_perceive_systems(|| truth_readings.in_set(ObservationSystems::Readings));
    }
}

fn truth_readings(
    scenario: Res<ScenarioConfig>,
    mission: Res<MissionState>,
    mut readings: ResMut<VectorReadings>,
    robot: Query<(&Pose2, &BodyVelocity, &Wheels), With<Robot>>,
) {
    let Ok((pose, vel, wheels)) = robot.single() else {
        return;
    };
    let drive = DiffDrive::from_config(&scenario.0.robot);
    *readings = VectorReadings {
        pose: *pose,
        yaw_rate: vel.w,
        wheel_speeds: (
            wheels.left_rate * drive.wheel_radius,
            wheels.right_rate * drive.wheel_radius,
        ),
        next_gate: mission.next_gate,
    };
}
