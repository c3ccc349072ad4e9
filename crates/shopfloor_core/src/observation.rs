//! The observation the policy sees: its layout (image shape, vector fields and bounds), the
//! resource the `Perceive` systems fill, and the normalisation of the vector fields, shared by
//! the ground-truth plugin here and the noisy sensors in `shopfloor_sensors`.

use bevy_ecs::prelude::*;

use crate::components::{BodyVelocity, Pose2, Robot, ScenarioConfig, Wheels};
use crate::diff_drive::DiffDrive;
use crate::floor_map::FloorMap;
use crate::geometry::{Vec2, wrap_angle};
use crate::mission::MissionState;
use crate::scenario::{GATE_FRAME_SCALE, Scenario, VectorField};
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
                VectorField::GateFrame => vec![
                    "along".into(),
                    "across".into(),
                    "heading_sin".into(),
                    "heading_cos".into(),
                ],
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
        VectorField::GateFrame => "gate_frame",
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
            VectorField::GateFrame => match map.gates.get(r.next_gate) {
                Some(g) => {
                    let d: Vec2 = r.pose.position() - g.mid;
                    let scaled = |x: f64| (x / GATE_FRAME_SCALE).clamp(-1.0, 1.0) as f32;
                    let relative = wrap_angle(r.pose.theta - g.forward.y.atan2(g.forward.x));
                    out.push(scaled(d.dot(&g.forward)));
                    out.push(scaled(d.dot(&g.across())));
                    out.push(relative.sin() as f32);
                    out.push(relative.cos() as f32);
                }
                None => out.extend([0.0; 4]),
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::PoseSource;

    fn readings(x: f64, y: f64, theta: f64, next_gate: usize) -> VectorReadings {
        VectorReadings {
            pose: Pose2 { x, y, theta },
            yaw_rate: 0.0,
            wheel_speeds: (0.0, 0.0),
            next_gate,
        }
    }

    #[test]
    fn gate_range_and_gate_frame_describe_the_next_gate() {
        let mut s = Scenario::bundled("factory").unwrap();
        s.observation.vector = vec![VectorField::GateRange, VectorField::GateFrame];
        s.observation.pose_source = PoseSource::Truth;
        let map = FloorMap::from_scenario(&s);
        let layout = ObservationLayout::for_scenario(&s, None);
        assert_eq!(
            layout.vector_names[3..],
            [
                "gate_frame.along",
                "gate_frame.across",
                "gate_frame.heading_sin",
                "gate_frame.heading_cos"
            ]
        );
        let g = &map.gates[0];
        // 2 m before the opening on its axis, 0.5 m toward the right post, heading along the
        // axis turned 30 degrees to the left.
        let axis = g.forward.y.atan2(g.forward.x);
        let at = g.mid - g.forward * 2.0 + g.across() * 0.5;
        let mut out = Vec::new();
        let r = readings(at.x, at.y, axis + 30f64.to_radians(), 0);
        assemble_vector(&s, &map, &r, &mut out);
        let distance = (2.0f64.powi(2) + 0.25).sqrt() / map.diagonal();
        assert!((out[0] as f64 - distance).abs() < 1e-6, "{out:?}");
        let frame = [
            -2.0 / GATE_FRAME_SCALE,
            0.5 / GATE_FRAME_SCALE,
            0.5,
            3f64.sqrt() / 2.0,
        ];
        for (got, want) in out[3..].iter().zip(frame) {
            assert!((*got as f64 - want).abs() < 1e-5, "{out:?}");
        }
        // Far away the offsets saturate at ±1; with every gate passed the fields are zeros.
        out.clear();
        let far = g.mid - g.forward * 40.0;
        assemble_vector(&s, &map, &readings(far.x, far.y, axis, 0), &mut out);
        assert_eq!(out[3], -1.0);
        out.clear();
        assemble_vector(&s, &map, &readings(1.0, 1.0, 0.0, 4), &mut out);
        assert_eq!(out, vec![0.0; 7]);
    }
}
