//! The built-in vector fields, registered by [`BuiltinFieldsPlugin`] through the same
//! [`SimBuilder::register_observation_field`] a plugin's field uses. Each is computed from the
//! [`VectorReadings`] the assembler wrote and normalised to a documented range:
//!
//! | field | elements | range |
//! |---|---|---|
//! | `Position` | `position.x`, `position.y`: (x - floor origin) / floor width, likewise y / floor depth | `[0, 1]` (clamped) |
//! | `Heading` | `heading.sin`, `heading.cos` | `[-1, 1]` |
//! | `YawRate` | `yaw_rate`: yaw rate / (2 max_speed / axle_length) | `[-1, 1]` (clamped) |
//! | `WheelSpeeds` | `wheel_speeds.left`, `.right`: rim speed / max_speed | `[-1, 1]` (clamped) |
//! | `NextGate` | `next_gate.0` .. `next_gate.{gates}`: one-hot of the next gate, last = all passed | `[0, 1]` |
//! | `GateRange` | `gate_range.distance` (/ floor diagonal), `.bearing_sin`, `.bearing_cos` | `[0, 1]`, `[-1, 1]` |
//! | `GateFrame` | `gate_frame.along`, `.across` (/ [`GATE_FRAME_SCALE`]), `.heading_sin`, `.heading_cos` | `[-1, 1]` |
//! | `GateAhead` | `gate_ahead.distance` (/ [`GATE_AHEAD_RANGE`]), `.bearing_sin`, `.bearing_cos`, `.width` (/ [`GATE_WIDTH_SCALE`]), `.axis_sin`, `.axis_cos`, `.left_sin`, `.left_cos`, `.right_sin`, `.right_cos` (bearings of the posts) | `[0, 1]`, `[-1, 1]` |
//! | `GateAfter` | `gate_after.*`: `GateAhead` for the gate after the due one | as `GateAhead` |
//! | `GatesLeft` | `gates_left`: gates not yet passed / gates | `[0, 1]` |
//!
//! `GateRange`, `GateFrame` and `GateAhead` are zeros once every gate is passed, `GateAfter`
//! once the last gate is due. `Position`, `NextGate` and `GateRange` depend on the floor (its
//! size, its gate count); `GateAhead`, `GateAfter`, `GatesLeft` and `GateFrame` mean the same
//! on every floor, so a policy that reads only those (and the robot's own readings) runs on a
//! floor it was not trained on. The fields' documentation in
//! full is on the names, [`VectorField`].

use bevy_ecs::prelude::*;

use super::{FieldElement, Observation, ObservationField};
use crate::components::{Pose2, ScenarioConfig};
use crate::floor_map::FloorMap;
use crate::geometry::{Vec2, wrap_angle};
use crate::scenario::{
    GATE_AHEAD_RANGE, GATE_FRAME_SCALE, GATE_WIDTH_SCALE, Scenario, VectorField,
};
use crate::schedule::{Plugin, SimBuilder};

/// The readings the built-in fields are computed from, written by the assembler in
/// [`ObservationSystems::Readings`](super::ObservationSystems).
#[derive(Debug, Clone, Copy, PartialEq, Default, Resource)]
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

/// Registers the built-in fields (the table above) and the [`VectorReadings`] resource. Added by
/// every assembler that writes the readings.
#[derive(Debug, Clone, Copy, Default)]
pub struct BuiltinFieldsPlugin;

impl Plugin for BuiltinFieldsPlugin {
    fn build(&self, sim: &mut SimBuilder) {
        sim.init_resource::<VectorReadings>();
        for field in builtin_fields() {
            sim.register_observation_field(field);
        }
    }
}

/// Computes a built-in field's values from the readings into its slice.
type Values = fn(&Scenario, &FloorMap, &VectorReadings, &mut [f32]);

/// The built-in fields, in the order of [`VectorField`]'s constants.
pub fn builtin_fields() -> Vec<ObservationField> {
    let fixed = |elements: &'static [(&'static str, f32, f32)]| {
        move |_: &Scenario| {
            elements
                .iter()
                .map(|&(suffix, low, high)| FieldElement::new(suffix, low, high))
                .collect()
        }
    };
    vec![
        builtin(
            VectorField::Position,
            fixed(&[("x", 0.0, 1.0), ("y", 0.0, 1.0)]),
            position,
        ),
        builtin(
            VectorField::Heading,
            fixed(&[("sin", -1.0, 1.0), ("cos", -1.0, 1.0)]),
            heading,
        ),
        builtin(VectorField::YawRate, fixed(&[("", -1.0, 1.0)]), yaw_rate),
        builtin(
            VectorField::WheelSpeeds,
            fixed(&[("left", -1.0, 1.0), ("right", -1.0, 1.0)]),
            wheel_speeds,
        ),
        builtin(
            VectorField::NextGate,
            |s: &Scenario| {
                (0..=s.gates.len())
                    .map(|i| FieldElement::new(i.to_string(), 0.0, 1.0))
                    .collect()
            },
            next_gate,
        ),
        builtin(
            VectorField::GateRange,
            fixed(&[
                ("distance", 0.0, 1.0),
                ("bearing_sin", -1.0, 1.0),
                ("bearing_cos", -1.0, 1.0),
            ]),
            gate_range,
        ),
        builtin(
            VectorField::GateFrame,
            fixed(&[
                ("along", -1.0, 1.0),
                ("across", -1.0, 1.0),
                ("heading_sin", -1.0, 1.0),
                ("heading_cos", -1.0, 1.0),
            ]),
            gate_frame,
        ),
        builtin(VectorField::GateAhead, fixed(&GATE_IN_FRAME), gate_ahead),
        builtin(VectorField::GateAfter, fixed(&GATE_IN_FRAME), gate_after),
        builtin(VectorField::GatesLeft, fixed(&[("", 0.0, 1.0)]), gates_left),
    ]
}

/// The elements of `GateAhead` and `GateAfter`.
const GATE_IN_FRAME: [(&str, f32, f32); 10] = [
    ("distance", 0.0, 1.0),
    ("bearing_sin", -1.0, 1.0),
    ("bearing_cos", -1.0, 1.0),
    ("width", 0.0, 1.0),
    ("axis_sin", -1.0, 1.0),
    ("axis_cos", -1.0, 1.0),
    ("left_sin", -1.0, 1.0),
    ("left_cos", -1.0, 1.0),
    ("right_sin", -1.0, 1.0),
    ("right_cos", -1.0, 1.0),
];

/// A built-in field: its values come from the readings, the scenario and the floor map.
fn builtin(
    name: VectorField,
    elements: impl Fn(&Scenario) -> Vec<FieldElement> + Send + Sync + 'static,
    values: Values,
) -> ObservationField {
    ObservationField::new(name, elements, move |slot| {
        move |scenario: Res<ScenarioConfig>,
              map: Res<FloorMap>,
              readings: Res<VectorReadings>,
              mut obs: ResMut<Observation>| {
            values(&scenario.0, &map, &readings, slot.values_mut(&mut obs));
        }
    })
}

fn position(_: &Scenario, map: &FloorMap, r: &VectorReadings, out: &mut [f32]) {
    out[0] = ((r.pose.x - map.origin.x) / map.size.x).clamp(0.0, 1.0) as f32;
    out[1] = ((r.pose.y - map.origin.y) / map.size.y).clamp(0.0, 1.0) as f32;
}

fn heading(_: &Scenario, _: &FloorMap, r: &VectorReadings, out: &mut [f32]) {
    out[0] = r.pose.theta.sin() as f32;
    out[1] = r.pose.theta.cos() as f32;
}

fn yaw_rate(s: &Scenario, _: &FloorMap, r: &VectorReadings, out: &mut [f32]) {
    let max_yaw = 2.0 * s.robot.max_speed / s.robot.axle_length;
    out[0] = (r.yaw_rate / max_yaw).clamp(-1.0, 1.0) as f32;
}

fn wheel_speeds(s: &Scenario, _: &FloorMap, r: &VectorReadings, out: &mut [f32]) {
    out[0] = (r.wheel_speeds.0 / s.robot.max_speed).clamp(-1.0, 1.0) as f32;
    out[1] = (r.wheel_speeds.1 / s.robot.max_speed).clamp(-1.0, 1.0) as f32;
}

fn next_gate(_: &Scenario, map: &FloorMap, r: &VectorReadings, out: &mut [f32]) {
    let hot = r.next_gate.min(map.gates.len());
    for (i, v) in out.iter_mut().enumerate() {
        *v = if i == hot { 1.0 } else { 0.0 };
    }
}

fn gate_range(_: &Scenario, map: &FloorMap, r: &VectorReadings, out: &mut [f32]) {
    match map.gates.get(r.next_gate) {
        Some(g) => {
            let d: Vec2 = g.mid - r.pose.position();
            let bearing = wrap_angle(d.y.atan2(d.x) - r.pose.theta);
            out[0] = (d.norm() / map.diagonal()).clamp(0.0, 1.0) as f32;
            out[1] = bearing.sin() as f32;
            out[2] = bearing.cos() as f32;
        }
        None => out.fill(0.0),
    }
}

fn gate_frame(_: &Scenario, map: &FloorMap, r: &VectorReadings, out: &mut [f32]) {
    match map.gates.get(r.next_gate) {
        Some(g) => {
            let d: Vec2 = r.pose.position() - g.mid;
            let scaled = |x: f64| (x / GATE_FRAME_SCALE).clamp(-1.0, 1.0) as f32;
            let relative = wrap_angle(r.pose.theta - g.forward.y.atan2(g.forward.x));
            out[0] = scaled(d.dot(&g.forward));
            out[1] = scaled(d.dot(&g.across()));
            out[2] = relative.sin() as f32;
            out[3] = relative.cos() as f32;
        }
        None => out.fill(0.0),
    }
}

/// A gate in the robot's frame (the `GateAhead` layout); zeros for no gate.
fn gate_in_frame(gate: Option<&crate::floor_map::GateGeometry>, pose: Pose2, out: &mut [f32]) {
    let Some(g) = gate else {
        out.fill(0.0);
        return;
    };
    let d: Vec2 = g.mid - pose.position();
    let bearing = wrap_angle(d.y.atan2(d.x) - pose.theta);
    let axis = wrap_angle(g.forward.y.atan2(g.forward.x) - pose.theta);
    out[0] = (d.norm() / GATE_AHEAD_RANGE).clamp(0.0, 1.0) as f32;
    out[1] = bearing.sin() as f32;
    out[2] = bearing.cos() as f32;
    out[3] = (g.opening / GATE_WIDTH_SCALE).clamp(0.0, 1.0) as f32;
    out[4] = axis.sin() as f32;
    out[5] = axis.cos() as f32;
    // The bearings of the posts: heading between them is heading through the opening.
    for (k, post) in [g.left, g.right].into_iter().enumerate() {
        let d: Vec2 = post - pose.position();
        let b = wrap_angle(d.y.atan2(d.x) - pose.theta);
        out[6 + 2 * k] = b.sin() as f32;
        out[7 + 2 * k] = b.cos() as f32;
    }
}

fn gate_ahead(_: &Scenario, map: &FloorMap, r: &VectorReadings, out: &mut [f32]) {
    gate_in_frame(map.gates.get(r.next_gate), r.pose, out);
}

fn gate_after(_: &Scenario, map: &FloorMap, r: &VectorReadings, out: &mut [f32]) {
    gate_in_frame(map.gates.get(r.next_gate + 1), r.pose, out);
}

fn gates_left(_: &Scenario, map: &FloorMap, r: &VectorReadings, out: &mut [f32]) {
    let total = map.gates.len().max(1);
    out[0] = (total.saturating_sub(r.next_gate) as f64 / total as f64) as f32;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::observation::{ObservationFields, ObservationLayout};

    fn readings(x: f64, y: f64, theta: f64, next_gate: usize) -> VectorReadings {
        VectorReadings {
            pose: Pose2 { x, y, theta },
            yaw_rate: 0.0,
            wheel_speeds: (0.0, 0.0),
            next_gate,
        }
    }

    fn registry() -> ObservationFields {
        let mut r = ObservationFields::default();
        for f in builtin_fields() {
            r.register(f).unwrap();
        }
        r
    }

    /// `GateRange` then `GateFrame`, as the assembled vector lays them out.
    fn range_and_frame(s: &Scenario, map: &FloorMap, r: &VectorReadings) -> Vec<f32> {
        let mut out = vec![0.0; 7];
        gate_range(s, map, r, &mut out[..3]);
        gate_frame(s, map, r, &mut out[3..]);
        out
    }

    #[test]
    fn gate_range_and_gate_frame_describe_the_next_gate() {
        let mut s = Scenario::bundled("factory").unwrap();
        s.observation.vector = vec![VectorField::GateRange, VectorField::GateFrame];
        let map = FloorMap::from_scenario(&s);
        let layout = ObservationLayout::new(&registry(), &s, None).unwrap();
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
        let r = readings(at.x, at.y, axis + 30f64.to_radians(), 0);
        let out = range_and_frame(&s, &map, &r);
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
        let far = g.mid - g.forward * 40.0;
        let out = range_and_frame(&s, &map, &readings(far.x, far.y, axis, 0));
        assert_eq!(out[3], -1.0);
        let mut out = vec![9.0; 7];
        let done = readings(1.0, 1.0, 0.0, 4);
        gate_range(&s, &map, &done, &mut out[..3]);
        gate_frame(&s, &map, &done, &mut out[3..]);
        assert_eq!(out, vec![0.0; 7]);
    }

    #[test]
    fn gate_ahead_and_after_are_in_the_robot_frame() {
        let s = Scenario::bundled("factory").unwrap();
        let map = FloorMap::from_scenario(&s);
        let g = &map.gates[1];
        let axis = g.forward.y.atan2(g.forward.x);
        // 3 m before gate 1 on its axis, facing along it: bearing 0, axis 0.
        let at = g.mid - g.forward * 3.0;
        let r = readings(at.x, at.y, axis, 1);
        let mut out = [9.0f32; 10];
        gate_ahead(&s, &map, &r, &mut out);
        // The left post is half the post spacing to the left at 3 m: bearing atan(h / 3).
        let h = (g.left - g.right).norm() / 2.0;
        let post = h.atan2(3.0);
        let want = [
            3.0 / GATE_AHEAD_RANGE,
            0.0,
            1.0,
            g.opening / GATE_WIDTH_SCALE,
            0.0,
            1.0,
            post.sin(),
            post.cos(),
            -post.sin(),
            post.cos(),
        ];
        for (got, want) in out.iter().zip(want) {
            assert!((*got as f64 - want).abs() < 1e-5, "{out:?}");
        }
        // Turned 90 degrees left, the gate is on the right: bearing -90, axis -90.
        let r = readings(at.x, at.y, axis + std::f64::consts::FRAC_PI_2, 1);
        gate_ahead(&s, &map, &r, &mut out);
        assert!(
            (out[1] + 1.0).abs() < 1e-5 && (out[4] + 1.0).abs() < 1e-5,
            "{out:?}"
        );
        // The gate after the last is none; the gates left count down.
        gate_after(&s, &map, &readings(1.0, 1.0, 0.0, 3), &mut out);
        assert_eq!(out, [0.0; 10]);
        let mut left = [0.0f32];
        gates_left(&s, &map, &readings(1.0, 1.0, 0.0, 1), &mut left);
        assert_eq!(left[0], 0.75);
        gates_left(&s, &map, &readings(1.0, 1.0, 0.0, 4), &mut left);
        assert_eq!(left[0], 0.0);
    }
}
