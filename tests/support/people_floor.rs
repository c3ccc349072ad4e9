//! The floor the people tests walk on (`tests/people_routes.rs`, `tests/people_flows.rs`): not
//! a test target of its own (cargo builds only `tests/*.rs` and `tests/*/main.rs`).

use shopfloor::core::prelude::*;
use shopfloor::core::scenario::ActionSpec;

/// A 20 x 12 m walled floor named `name`, one gate far away, a robot that stands still at
/// (1.5, 1.5), no camera, truth observations; people of `model` walking at `speed` without
/// pauses.
pub fn open_floor(name: &str, model: &str, speed: (f64, f64)) -> Scenario {
    let text = format!(
        r#"(
        name: "{name}", description: "", version: 1,
        floor: (size: (20.0, 12.0), perimeter: Some((thickness: 0.3, height: 2.0))),
        gates: [(name: "g", posts: ((19.0, 11.5), (19.0, 10.0)), colour: (0.1, 0.7, 0.2))],
        robot: (start: Pose(position: (1.5, 1.5), heading_deg: 0.0)),
        timing: (control_period: 0.1, physics_substeps: 2, max_steps: 100000),
        sensors: (camera: (enabled: false)),
        observation: (image: false, vector: [Heading], pose_source: Truth),
    )"#
    );
    let mut s = Scenario::from_ron_str(&text, name).unwrap();
    s.actions = vec![ActionSpec {
        name: "stop".into(),
        v: 0.0,
        w: 0.0,
    }];
    s.people.model = model.into();
    s.people.speed = speed;
    s.people.pause_s = (0.0, 0.0);
    s
}
