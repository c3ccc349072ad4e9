//! Speed-and-separation monitoring through the Env API: in a 10 x 6 m hall with the robot at
//! (2, 3) facing +x and one person placed by the test, the lidar's protective field stops the
//! robot's translation for a person just ahead, the warning field slows it (keeping the
//! curvature) for one further away, and neither reacts to a person beside the corridor. With
//! `react_to: Unmapped` a wall ahead (on the map) is left to the policy, with `Anything` it stops
//! the robot; the arbiter's brake beats a warning slow-down; a scenario with separation and no
//! lidar is rejected naming the field.

use bevy_ecs::prelude::With;
use shopfloor::core::geometry::Vec2;
use shopfloor::core::people::Person;
use shopfloor::core::physics::Physics;
use shopfloor::core::prelude::*;
use shopfloor::core::scenario::{SafetyMode, SeparationConfig, SeparationTarget};
use shopfloor_safety::SeparationState;
use shopfloor_safety::separation::Zone;
use shopfloor_sensors::camera::{RgbdCamera, SceneColours};
use shopfloor_sensors::lidar::LidarSensor;
use shopfloor_sensors::{CameraFrame, LidarScan};

/// The hall, with a lidar and the separation rule; optionally a wall (0.1 m thick) at `x = wall`.
fn scenario(wall: Option<f64>, react_to: SeparationTarget, mode: SafetyMode) -> Scenario {
    let walls = match wall {
        Some(x) => {
            format!("walls: [(from: ({x}, 1.0), to: ({x}, 5.0), thickness: 0.1, height: 2.5)],")
        }
        None => String::new(),
    };
    let text = format!(
        r#"(
        name: "separation_test",
        floor: (size: (10.0, 6.0), perimeter: Some((thickness: 0.2, height: 2.5))),
        {walls}
        gates: [(name: "g", posts: ((8.0, 3.8), (8.0, 2.2)), colour: (0.1, 0.75, 0.2))],
        robot: (start: Pose(position: (2.0, 3.0), heading_deg: 0.0)),
        people: (count: 1, speed: (0.0, 0.0), start_clearance: 0.5),
        sensors: (lidar: Some(())),
        timing: (control_period: 0.1, physics_substeps: 2, max_steps: 100),
    )"#
    );
    let mut s = Scenario::from_ron_str(&text, "separation_test").unwrap();
    s.safety.mode = mode;
    s.safety.separation = Some(SeparationConfig {
        react_to,
        ..SeparationConfig::default()
    });
    s
}

fn env_for(s: Scenario) -> Env {
    shopfloor::standard_plugins().build(s).unwrap()
}

/// Moves person 0 to `p` and scans the lidar and renders the camera again, as
/// `SimSystems::Perceive` would have.
fn place_person(env: &mut Env, p: (f64, f64)) {
    let world = env.world_mut();
    let mut q = world.query_filtered::<&mut Pose2, With<Person>>();
    for mut pose in q.iter_mut(world) {
        pose.x = p.0;
        pose.y = p.1;
    }
    let mut physics = world.resource_mut::<Physics>();
    physics.set_person_position(0, Vec2::new(p.0, p.1));
    physics.refresh();
    let mut q = world.query_filtered::<(&Pose2, &LidarSensor), With<Robot>>();
    let (pose, sensor) = q.single(world).unwrap();
    let (pose, lidar) = (*pose, sensor.0.lidar().clone());
    let mut scan = LidarScan::empty(&lidar);
    lidar.scan(world.resource::<Physics>(), pose, &mut scan);
    let mut q = world.query_filtered::<&mut LidarScan, With<Robot>>();
    *q.single_mut(world).unwrap() = scan;
    let colours = world.resource::<SceneColours>().clone();
    let mut q = world.query_filtered::<&RgbdCamera, With<Robot>>();
    let camera = q.single(world).unwrap().0.clone();
    let mut frame = camera.new_frame();
    camera.render(
        world.resource::<Physics>(),
        &|k| colours.colour(k),
        pose,
        &mut frame,
    );
    let mut q = world.query_filtered::<&mut CameraFrame, With<Robot>>();
    *q.single_mut(world).unwrap() = frame;
}

/// Proposes action 0 (forward) once; returns the proposed and the driven command and the
/// rule's state.
fn step_forward(env: &mut Env) -> (ProposedCommand, DriveCommand, SeparationState) {
    env.step(0).unwrap();
    let world = env.world_mut();
    let mut q =
        world.query_filtered::<(&ProposedCommand, &DriveCommand, &SeparationState), With<Robot>>();
    let (p, d, s) = q.single(world).unwrap();
    (*p, *d, *s)
}

fn started(s: Scenario, person: (f64, f64)) -> Env {
    let mut env = env_for(s);
    env.reset(Some(0));
    place_person(&mut env, person);
    env
}

#[test]
fn a_person_just_ahead_stops_translation() {
    let mut env = started(
        scenario(None, SeparationTarget::Unmapped, SafetyMode::Off),
        (2.9, 3.0),
    );
    let (proposed, cmd, state) = step_forward(&mut env);
    assert!(proposed.v > 0.0);
    assert_eq!(state.zone, Zone::Protective);
    // The person's surface is 0.65 m from the robot's centre, 0.39 m from its footprint.
    assert!((state.gap - 0.39).abs() < 0.02, "gap {}", state.gap);
    assert!(cmd.overridden);
    assert_eq!(cmd.v, 0.0);
    let m = &env.info().metrics;
    assert_eq!(m["separation.protective_stops"], 1.0);
    assert!((m["separation.protective_time_s"] - 0.1).abs() < 1e-12);
    assert_eq!(m["separation.warning_time_s"], 0.0);
}

#[test]
fn a_person_further_ahead_slows_the_robot_keeping_its_curvature() {
    let mut env = started(
        scenario(None, SeparationTarget::Unmapped, SafetyMode::Off),
        (3.8, 3.0),
    );
    let (proposed, cmd, state) = step_forward(&mut env);
    assert_eq!(state.zone, Zone::Warning, "gap {}", state.gap);
    assert!(cmd.overridden);
    assert!(
        cmd.v > 0.0 && cmd.v < proposed.v,
        "{} vs {}",
        cmd.v,
        proposed.v
    );
    if proposed.w != 0.0 {
        assert!((cmd.w / cmd.v - proposed.w / proposed.v).abs() < 1e-9);
    }
    assert!(env.info().metrics["separation.warning_time_s"] > 0.0);
}

#[test]
fn a_person_far_ahead_or_beside_the_corridor_changes_nothing() {
    for person in [(6.5, 3.0), (2.9, 3.85), (1.0, 3.0)] {
        let mut env = started(
            scenario(None, SeparationTarget::Unmapped, SafetyMode::Off),
            person,
        );
        let (proposed, cmd, state) = step_forward(&mut env);
        assert_eq!(state.zone, Zone::Free, "person at {person:?}");
        assert!(!cmd.overridden);
        assert_eq!(cmd.v, proposed.v);
    }
}

#[test]
fn unmapped_leaves_a_wall_to_the_policy_and_anything_stops_for_it() {
    let person = (8.0, 5.0);
    let mut env = started(
        scenario(Some(2.75), SeparationTarget::Unmapped, SafetyMode::Off),
        person,
    );
    let (_, cmd, state) = step_forward(&mut env);
    assert_eq!(state.zone, Zone::Free, "the wall is on the map");
    assert!(!cmd.overridden);
    let mut env = started(
        scenario(Some(2.75), SeparationTarget::Anything, SafetyMode::Off),
        person,
    );
    let (_, cmd, state) = step_forward(&mut env);
    assert_eq!(state.zone, Zone::Protective, "gap {}", state.gap);
    assert_eq!(cmd.v, 0.0);
}

#[test]
fn driving_at_a_wall_with_anything_never_hits_it() {
    let wall = 4.5;
    let mut env = env_for(scenario(
        Some(wall),
        SeparationTarget::Anything,
        SafetyMode::Off,
    ));
    env.reset(Some(0));
    place_person(&mut env, (8.0, 5.0));
    for _ in 0..80 {
        let s = env.step(0).unwrap();
        assert!(!s.terminated, "the robot must stop before the wall");
    }
    let world = env.world_mut();
    let mut q = world.query_filtered::<(&Pose2, &SeparationState), With<Robot>>();
    let (pose, state) = q.single(world).unwrap();
    assert_eq!(state.zone, Zone::Protective);
    // Stopped where the protective field (0.3 m + 0.5 m/s x 0.5 s) meets the wall's face.
    let stop = wall - 0.05 - 0.26 - 0.55;
    assert!(
        (pose.x - stop).abs() < 0.06,
        "stopped at x = {}, expected about {stop}",
        pose.x
    );
}

#[test]
fn the_brake_beats_a_warning_slow_down() {
    let mut env = started(
        scenario(None, SeparationTarget::Unmapped, SafetyMode::Oracle),
        (3.8, 3.0),
    );
    let (_, cmd, state) = step_forward(&mut env);
    assert_eq!(state.zone, Zone::Warning);
    assert_eq!((cmd.v, cmd.w), (0.0, 0.0), "the oracle's brake wins");
}

#[test]
fn separation_without_a_lidar_is_rejected_naming_the_field() {
    let text = r#"(
        name: "no_lidar",
        floor: (size: (10.0, 6.0)),
        gates: [(name: "g", posts: ((8.0, 3.8), (8.0, 2.2)), colour: (0.1, 0.75, 0.2))],
        robot: (start: Pose(position: (2.0, 3.0), heading_deg: 0.0)),
        safety: (separation: Some(())),
    )"#;
    let err = Scenario::from_ron_str(text, "no_lidar")
        .expect_err("must be rejected")
        .to_string();
    assert!(
        err.contains("safety.separation") && err.contains("sensors.lidar"),
        "{err}"
    );
    let text = text.replace("Some(())", "Some((min_speed_scale: 1.5))");
    let err = Scenario::from_ron_str(&text, "no_lidar")
        .expect_err("must be rejected")
        .to_string();
    assert!(err.contains("safety.separation.min_speed_scale"), "{err}");
}
