//! The observation the policy sees: its layout (image shape, vector fields and bounds), the
//! resource the `Perceive` systems fill, and the normalisation of the vector fields, shared by
//! the ground-truth plugin here and the noisy sensors in `shopfloor_sensors`.

use bevy_ecs::prelude::*;

use crate::components::{BodyVelocity, Pose2, Robot, ScenarioConfig, Wheels};
use crate::diff_drive::DiffDrive;
use crate::floor_map::FloorMap;
use crate::geometry::{Vec2, wrap_angle};
use crate::mission::MissionState;
use crate::scenario::{Scenario, VectorField};
use crate::schedule::{Plugin, SimBuilder};
use crate::spaces::Space;

/// The shape of observations, declared by the plugin that assembles them.
#[derive(Debug, Clone, PartialEq, Resource)]
pub struct ObservationLayout {
    /// `[frames, height, width]` of the image stack, if the policy sees one.
    pub image_shape: Option<[usize; 3]>,
    /// Bounds of each vector element.
    pub vector_bounds: Vec<(f32, f32)>,
    /// Name of each vector element (`position.x`, `next_gate.2`, ...).
    pub vector_names: Vec<String>,
}

impl ObservationLayout {
    /// The layout for a scenario's vector spec, with or without an image.
    pub fn for_scenario(s: &Scenario, image_shape: Option<[usize; 3]>) -> Self {
        let gates = s.gates.len();
        let mut bounds = Vec::new();
        let mut names = Vec::new();
        for f in &s.observation.vector {
            let b = f.bounds(gates);
            let prefix = field_name(*f);
            let suffixes: Vec<String> = match f {
                VectorField::Position => vec!["x".into(), "y".into()],
                VectorField::Heading => vec!["sin".into(), "cos".into()],
                VectorField::YawRate => vec!["".into()],
                VectorField::WheelSpeeds => vec!["left".into(), "right".into()],
                VectorField::NextGate => (0..=gates).map(|i| i.to_string()).collect(),
                VectorField::GateRange => {
                    vec![
                        "distance".into(),
                        "bearing_sin".into(),
                        "bearing_cos".into(),
                    ]
                }
            };
            for (bound, suffix) in b.into_iter().zip(suffixes) {
                bounds.push(bound);
                names.push(if suffix.is_empty() {
                    prefix.to_string()
                } else {
                    format!("{prefix}.{suffix}")
                });
            }
        }
        Self {
            image_shape,
            vector_bounds: bounds,
            vector_names: names,
        }
    }

    /// Number of vector elements.
    pub fn vector_len(&self) -> usize {
        self.vector_bounds.len()
    }

    /// Number of image elements (0 without an image).
    pub fn image_len(&self) -> usize {
        self.image_shape.map_or(0, |s| s.iter().product())
    }

    /// The observation space: a `Dict` of `image` (if any) and `vector`.
    pub fn space(&self) -> Space {
        let mut items = Vec::new();
        if let Some(shape) = self.image_shape {
            items.push((
                "image".to_string(),
                Space::uniform_box(0.0, 1.0, shape.to_vec()),
            ));
        }
        items.push((
            "vector".to_string(),
            Space::Box {
                low: self.vector_bounds.iter().map(|b| b.0).collect(),
                high: self.vector_bounds.iter().map(|b| b.1).collect(),
                shape: vec![self.vector_len()],
            },
        ));
        Space::Dict(items)
    }
}

fn field_name(f: VectorField) -> &'static str {
    match f {
        VectorField::Position => "position",
        VectorField::Heading => "heading",
        VectorField::YawRate => "yaw_rate",
        VectorField::WheelSpeeds => "wheel_speeds",
        VectorField::NextGate => "next_gate",
        VectorField::GateRange => "gate_range",
    }
}

/// The current observation, written by the `Perceive` systems.
#[derive(Debug, Clone, Default, PartialEq, Resource)]
pub struct Observation {
    /// Image stack, row-major `[frames, height, width]`, values in `[0, 1]`; empty without one.
    pub image: Vec<f32>,
    /// The vector of non-visual readings.
    pub vector: Vec<f32>,
}

/// The readings the vector fields are computed from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VectorReadings {
    /// Pose from the configured pose source.
    pub pose: Pose2,
    /// Yaw rate, rad/s.
    pub yaw_rate: f64,
    /// Left and right wheel rim speeds, m/s.
    pub wheel_speeds: (f64, f64),
    /// Index of the next gate (`gates` when all are passed).
    pub next_gate: usize,
}

/// Appends the scenario's vector fields for `r` to `out`, normalised to their documented ranges.
pub fn assemble_vector(s: &Scenario, map: &FloorMap, r: &VectorReadings, out: &mut Vec<f32>) {
    let gates = map.gates.len();
    let max_yaw = 2.0 * s.robot.max_speed / s.robot.axle_length;
    for f in &s.observation.vector {
        match f {
            VectorField::Position => {
                out.push((r.pose.x / map.size.x).clamp(0.0, 1.0) as f32);
                out.push((r.pose.y / map.size.y).clamp(0.0, 1.0) as f32);
            }
            VectorField::Heading => {
                out.push(r.pose.theta.sin() as f32);
                out.push(r.pose.theta.cos() as f32);
            }
            VectorField::YawRate => out.push((r.yaw_rate / max_yaw).clamp(-1.0, 1.0) as f32),
            VectorField::WheelSpeeds => {
                out.push((r.wheel_speeds.0 / s.robot.max_speed).clamp(-1.0, 1.0) as f32);
                out.push((r.wheel_speeds.1 / s.robot.max_speed).clamp(-1.0, 1.0) as f32);
            }
            VectorField::NextGate => {
                for i in 0..=gates {
                    out.push(if i == r.next_gate.min(gates) {
                        1.0
                    } else {
                        0.0
                    });
                }
            }
            VectorField::GateRange => match map.gates.get(r.next_gate) {
                Some(g) => {
                    let d: Vec2 = g.mid - r.pose.position();
                    let bearing = wrap_angle(d.y.atan2(d.x) - r.pose.theta);
                    out.push((d.norm() / map.diagonal()).clamp(0.0, 1.0) as f32);
                    out.push(bearing.sin() as f32);
                    out.push(bearing.cos() as f32);
                }
                None => out.extend([0.0, 0.0, 0.0]),
            },
        }
    }
}

/// Assembles observations from ground truth: the vector fields from the true pose and wheel
/// speeds, no image and no noise. For core-only tests, benchmarks and planners; real runs use
/// `shopfloor_sensors::SensorsPlugin`.
#[derive(Debug, Clone, Copy, Default)]
pub struct TruthObservationPlugin;

impl Plugin for TruthObservationPlugin {
    fn build(&self, sim: &mut SimBuilder) {
        let layout = ObservationLayout::for_scenario(sim.scenario(), None);
        sim.insert_resource(layout)
            .init_resource::<Observation>()
            .add_perceive_systems(|| truth_observation);
    }
}

fn truth_observation(
    scenario: Res<ScenarioConfig>,
    map: Res<FloorMap>,
    mission: Res<MissionState>,
    mut obs: ResMut<Observation>,
    robot: Query<(&Pose2, &BodyVelocity, &Wheels), With<Robot>>,
) {
    let Ok((pose, vel, wheels)) = robot.single() else {
        return;
    };
    let s = &scenario.0;
    let drive = DiffDrive::from_config(&s.robot);
    let readings = VectorReadings {
        pose: *pose,
        yaw_rate: vel.w,
        wheel_speeds: (
            wheels.left_rate * drive.wheel_radius,
            wheels.right_rate * drive.wheel_radius,
        ),
        next_gate: mission.next_gate,
    };
    let obs = obs.as_mut();
    obs.image.clear();
    obs.vector.clear();
    assemble_vector(s, &map, &readings, &mut obs.vector);
}
