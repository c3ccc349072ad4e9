//! Observation assembly from the noisy readings: the image stack, and the [`VectorReadings`]
//! the built-in vector fields (`shopfloor_core::observation::builtin`) are computed from. The
//! fields themselves fill their slices of the vector right after, in the order of the
//! scenario's `observation.vector`; a plugin adds one with `SimBuilder::register_observation_field`.
//!
//! Pose-derived fields (`Position`, `Heading`, `GateRange`, `GateFrame`) take the pose from
//! `observation.pose_source`: `Gps` = the held GPS fix and the gyro-integrated heading,
//! `Estimate` = the EKF, `Truth` = ground truth. `YawRate` is the gyro's measured rate,
//! `WheelSpeeds` the encoders' rim speeds, `NextGate` the mission's progress.

use bevy_ecs::prelude::*;
use shopfloor_core::mission::MissionState;
use shopfloor_core::observation::{
    BuiltinFieldsPlugin, ObservationAssembly, ObservationSystems, VectorReadings,
};
use shopfloor_core::prelude::*;
use shopfloor_core::scenario::PoseSource;

use crate::camera::CameraFrame;
use crate::estimator::PoseEstimate;
use crate::sets::SensorSystems;
use crate::stack::FrameStack;
use crate::{SensorReadings, ensure_robot_component};

/// Assembles the [`Observation`] in [`SensorSystems::Assemble`]: declares the image
/// `[stack, height, width]` when `observation.image` is true ([`ObservationAssembly`]), writes
/// the image and the [`VectorReadings`] in [`ObservationSystems::Readings`], and adds the
/// [`BuiltinFieldsPlugin`], whose fields then fill the vector.
#[derive(Debug, Clone, Copy, Default)]
pub struct ObservationAssemblyPlugin;

impl Plugin for ObservationAssemblyPlugin {
    fn build(&self, sim: &mut SimBuilder) {
        let s = sim.scenario_arc();
        let cam = &s.sensors.camera;
        let shape = s.observation.image.then_some([
            cam.stack as usize,
            cam.height as usize,
            cam.width as usize,
        ]);
        sim.add_plugin(BuiltinFieldsPlugin)
            .insert_resource(ObservationAssembly { image_shape: shape })
            .init_resource::<Observation>();
        ensure_robot_component(sim, SensorReadings::default());
        if let Some([stack, h, w]) = shape {
            ensure_robot_component(sim, FrameStack::new(stack, cam.skip as usize, h * w));
        }
        sim.add_reset_systems(ResetSystems::Init, reset_stack)
            .add_perceive_systems(|| {
                SensorSystems::Assemble
                    .configure(assemble_observation)
                    .in_set(ObservationSystems::Readings)
            });
    }
}

fn reset_stack(mut q: Query<&mut FrameStack, With<Robot>>) {
    for mut s in &mut q {
        s.clear();
    }
}

/// The pose the observation's pose-derived fields use.
pub fn observed_pose(
    source: PoseSource,
    truth: Pose2,
    readings: &SensorReadings,
    estimate: Option<&PoseEstimate>,
) -> Pose2 {
    let gps = Pose2 {
        x: readings.gps.x,
        y: readings.gps.y,
        theta: readings.imu.heading,
    };
    match source {
        PoseSource::Truth => truth,
        PoseSource::Gps => gps,
        PoseSource::Estimate => estimate.map_or(gps, PoseEstimate::pose),
    }
}

/// What the assembly reads from the robot: its true pose, the readings, the estimate, the
/// camera frame and the frame stack it fills.
type RobotSensors<'a> = (
    &'a Pose2,
    &'a SensorReadings,
    Option<&'a PoseEstimate>,
    Option<&'a CameraFrame>,
    Option<&'a mut FrameStack>,
);

fn assemble_observation(
    scenario: Res<ScenarioConfig>,
    mission: Res<MissionState>,
    mut vector: ResMut<VectorReadings>,
    mut obs: ResMut<Observation>,
    mut q: Query<RobotSensors, With<Robot>>,
) {
    let Ok((truth, readings, estimate, frame, stack)) = q.single_mut() else {
        return;
    };
    let s = &scenario.0;
    *vector = VectorReadings {
        pose: observed_pose(s.observation.pose_source, *truth, readings, estimate),
        yaw_rate: readings.imu.yaw_rate,
        wheel_speeds: readings.encoders.wheel_speeds,
        next_gate: mission.next_gate,
    };
    let obs = obs.as_mut();
    match (stack, frame) {
        (Some(mut stack), Some(frame)) => {
            stack.push(frame);
            stack.write_to(&mut obs.image);
        }
        _ => obs.image.clear(),
    }
}
