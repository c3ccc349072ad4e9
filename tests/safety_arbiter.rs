//! The safety arbiter through the Env API: with the oracle detector it brakes for a person 1 m
//! in front of the robot, not for one behind a wall, and not when nobody is near; its metrics
//! count the intervention and the braking time, and the `detector:` mode refuses a missing or
//! mismatched checkpoint at build time; the range and lidar checks veto what they cannot confirm. Several rules at once (the arbiter and plugin rules in
//! `SafetySystems::Decide`) give the most restrictive command, whatever order they were added in.

use bevy_ecs::prelude::With;
use shopfloor::core::components::SafetyRequests;
use shopfloor::core::geometry::Vec2;
use shopfloor::core::people::Person;
use shopfloor::core::physics::Physics;
use shopfloor::core::prelude::*;
use shopfloor::core::scenario::SafetyMode;
use shopfloor_safety::SafetyState;
use shopfloor_sensors::camera::{RgbdCamera, SceneColours};
use shopfloor_sensors::{CameraFrame, SensorsPlugin};

/// A 10 x 6 m hall, the robot at (2, 3) facing +x, one person, optionally a wall at x = 2.6.
fn scenario(wall: bool, mode: SafetyMode) -> Scenario {
    let walls = if wall {
        "walls: [(from: (2.6, 1.0), to: (2.6, 5.0), thickness: 0.1, height: 2.5)],"
    } else {
        ""
    };
    let text = format!(
        r#"(
        name: "arbiter_test",
        floor: (size: (10.0, 6.0), perimeter: Some((thickness: 0.2, height: 2.5))),
        {walls}
        gates: [(name: "g", posts: ((8.0, 3.8), (8.0, 2.2)), colour: (0.1, 0.75, 0.2))],
        robot: (start: Pose(position: (2.0, 3.0), heading_deg: 0.0)),
        people: (count: 1, speed: (0.0, 0.0), start_clearance: 0.5),
        timing: (control_period: 0.1, physics_substeps: 2, max_steps: 100),
    )"#
    );
    let mut s = Scenario::from_ron_str(&text, "arbiter_test").unwrap();
    s.safety.mode = mode;
    s
}

fn env_for(s: Scenario) -> Env {
    let mut b = SimBuilder::new(s);
    b.add_plugin(SensorsPlugin)
        .add_plugin(shopfloor_safety::SafetyPlugin);
    b.build().unwrap()
}

/// Moves person 0 to `p` (pose and collider) and renders the robot's camera frame again, as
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
    let colours = world.resource::<SceneColours>().clone();
    let mut q = world.query_filtered::<(&Pose2, &RgbdCamera), With<Robot>>();
    let (pose, camera) = q.single(world).unwrap();
    let (pose, camera) = (*pose, camera.0.clone());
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

/// Steps forward once and returns (overridden, safety state).
fn step_forward(env: &mut Env) -> (bool, SafetyState) {
    env.step(0).unwrap();
    let world = env.world_mut();
    let mut q = world.query_filtered::<(&DriveCommand, &SafetyState), With<Robot>>();
    let (cmd, state) = q.single(world).unwrap();
    (cmd.overridden, *state)
}

#[test]
fn oracle_brakes_for_a_person_one_metre_in_front() {
    let mut env = env_for(scenario(false, SafetyMode::Oracle));
    env.reset(Some(0));
    place_person(&mut env, (3.0, 3.0));
    let (overridden, state) = step_forward(&mut env);
    assert!(overridden, "the arbiter must override the forward command");
    assert!(state.braking && state.person_near);
    assert_eq!(state.probability, 1.0);
    let world = env.world_mut();
    let mut q = world.query_filtered::<&DriveCommand, With<Robot>>();
    let cmd = q.single(world).unwrap();
    assert_eq!((cmd.v, cmd.w), (0.0, 0.0));
    let m = &env.info().metrics;
    assert_eq!(m["safety.interventions"], 1.0);
    assert_eq!(m["safety.false_brakes"], 0.0);
    assert!((m["safety.braking_time_s"] - 0.1).abs() < 1e-12);
    assert_eq!(m["safety.probability_max"], 1.0);
}

/// `safety.range_check`: a detector that fires on every frame (threshold 0) brakes when what it
/// looked at is near (a wall 0.5 m ahead) and is vetoed when everything in view lies beyond
/// `near_distance` (a person 3.5 m ahead, the far wall), counted in `safety.range_vetoes`.
#[test]
fn the_range_check_vetoes_a_detection_of_something_far() {
    let asset =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/detector.safetensors");
    let detector = SafetyMode::Detector(asset.display().to_string());
    let run = |wall: bool, range_check: bool| {
        let mut s = scenario(wall, detector.clone());
        s.safety.threshold = 0.0;
        s.safety.range_check = range_check;
        let mut env = env_for(s);
        env.reset(Some(0));
        place_person(&mut env, (5.5, 3.0));
        let (overridden, state) = step_forward(&mut env);
        let vetoes = env.info().metrics.get("safety.range_vetoes").copied();
        (overridden, state, vetoes)
    };
    let (braked, _, vetoes) = run(false, false);
    assert!(
        braked && vetoes.is_none(),
        "without the check a firing detector brakes"
    );
    let (braked, state, vetoes) = run(false, true);
    assert!(!braked, "nothing within 2 m: vetoed ({state:?})");
    assert!(state.depth.is_some_and(|d| d > 2.0), "{state:?}");
    assert_eq!(vetoes, Some(1.0));
    let (braked, state, vetoes) = run(true, true);
    assert!(braked, "the wall 0.5 m ahead is near ({state:?})");
    assert!(state.depth.is_some_and(|d| d < 1.0), "{state:?}");
    assert_eq!(vetoes, Some(0.0));
}

/// An env of `s` with the arbiter and the people tracker, person 0 at `person`, stepped once:
/// that step scans and tracks the person where it now stands, so the next one decides on a
/// frame and tracks that agree.
fn tracked_with_person(s: Scenario, person: (f64, f64)) -> Env {
    let mut b = SimBuilder::new(s);
    b.add_plugin(SensorsPlugin)
        .add_plugin(shopfloor_safety::SafetyPlugin)
        .add_plugin(shopfloor_safety::PeopleTrackingPlugin);
    let mut env = b.build().unwrap();
    env.reset(Some(0));
    place_person(&mut env, person);
    step_forward(&mut env);
    env
}

/// `safety.lidar_check`: the oracle's brake for a person 1.2 m ahead is confirmed by the lidar's
/// track (its near surface within 2 m); a person the camera sees 1.6 m ahead and 22 degrees to
/// the left, in a blind spot of a lidar that looks only 10 degrees wide, is not confirmed and
/// the brake is vetoed (`safety.lidar_vetoes`). Without a lidar the field is a validation error.
#[test]
fn the_lidar_check_confirms_tracked_people_and_vetoes_what_it_cannot_see() {
    let run = |person: (f64, f64), lidar_fov_deg: f64| {
        let mut s = scenario(false, SafetyMode::Oracle);
        s.sensors.lidar = Some(shopfloor::core::scenario::LidarConfig {
            fov_deg: lidar_fov_deg,
            ..Default::default()
        });
        s.safety.lidar_check = Some(shopfloor::core::scenario::LidarCheckConfig::default());
        let mut env = tracked_with_person(s, person);
        let (overridden, state) = step_forward(&mut env);
        let vetoes = env.info().metrics["safety.lidar_vetoes"];
        (overridden, state, vetoes)
    };
    let (braked, state, _) = run((3.2, 3.0), 360.0);
    assert!(braked && state.person_near, "{state:?}");
    assert!(
        state.track_depth.is_some_and(|d| d < 1.2),
        "the track's near surface: {state:?}"
    );
    let (braked, state, vetoes) = run((3.6, 3.65), 10.0);
    assert!(
        state.person_near,
        "the camera sees the person near: {state:?}"
    );
    assert!(!braked, "the lidar cannot confirm: {state:?}");
    assert_eq!(state.track_depth, None);
    assert!(vetoes >= 1.0, "{vetoes}");

    let mut s = scenario(false, SafetyMode::Oracle);
    s.safety.lidar_check = Some(shopfloor::core::scenario::LidarCheckConfig::default());
    let issues = shopfloor::core::scenario::validate(&s);
    assert!(
        issues
            .iter()
            .any(|i| i.field == "safety.lidar_check" && i.message.contains("sensors.lidar")),
        "{issues:?}"
    );
}

/// `safety.lidar_check.way_horizon_s`: a person standing on the robot's path 1.3 m ahead holds
/// it with or without the way check; one standing 1.8 m ahead and 0.8 m to the side, near and
/// in view but clear of where the forward command takes the robot, holds it only without.
/// Out-of-range settings name their field.
#[test]
fn the_way_check_holds_the_robot_only_for_a_person_in_its_way() {
    use shopfloor::core::scenario::{LidarCheckConfig, LidarConfig};
    let check = |way_horizon_s| LidarCheckConfig {
        way_horizon_s,
        way_clearance_m: 0.2,
        ..LidarCheckConfig::default()
    };
    let run = |person: (f64, f64), way_horizon_s: Option<f64>| {
        let mut s = scenario(false, SafetyMode::Oracle);
        s.sensors.lidar = Some(LidarConfig::default());
        s.safety.lidar_check = Some(check(way_horizon_s));
        let mut env = tracked_with_person(s, person);
        step_forward(&mut env).1
    };
    for way in [None, Some(1.5)] {
        let state = run((3.3, 3.0), way);
        assert!(state.braking, "in the way ({way:?}): {state:?}");
    }
    let state = run((3.8, 3.8), None);
    assert!(state.braking && state.person_near, "{state:?}");
    let state = run((3.8, 3.8), Some(1.5));
    assert!(state.person_near, "{state:?}");
    assert!(!state.braking, "beside the way: {state:?}");

    let mut s = scenario(false, SafetyMode::Oracle);
    s.sensors.lidar = Some(LidarConfig::default());
    s.safety.lidar_check = Some(LidarCheckConfig {
        way_clearance_m: 5.0,
        ..check(Some(0.0))
    });
    let fields: Vec<String> = shopfloor::core::scenario::validate(&s)
        .into_iter()
        .map(|i| i.field)
        .collect();
    for field in [
        "safety.lidar_check.way_horizon_s",
        "safety.lidar_check.way_clearance_m",
    ] {
        assert!(fields.iter().any(|f| f == field), "{field}: {fields:?}");
    }
}

#[test]
fn oracle_does_not_brake_for_a_person_behind_a_wall() {
    let mut env = env_for(scenario(true, SafetyMode::Oracle));
    env.reset(Some(0));
    place_person(&mut env, (3.0, 3.0));
    let (overridden, state) = step_forward(&mut env);
    assert!(!overridden, "the wall hides the person");
    assert!(!state.braking && !state.person_near);
    assert_eq!(env.info().metrics["safety.interventions"], 0.0);
}

#[test]
fn oracle_does_not_brake_for_a_person_far_ahead_and_releases_when_they_leave() {
    let mut env = env_for(scenario(false, SafetyMode::Oracle));
    env.reset(Some(0));
    place_person(&mut env, (6.0, 3.0));
    assert!(!step_forward(&mut env).0, "a person 4 m away is not near");
    place_person(&mut env, (3.0, 3.0));
    assert!(step_forward(&mut env).0);
    place_person(&mut env, (3.0, 5.2));
    assert!(!step_forward(&mut env).0, "out of view: released");
    assert_eq!(env.info().metrics["safety.interventions"], 1.0);
}

#[test]
fn without_the_arbiter_nothing_is_overridden_or_recorded() {
    let mut env = env_for(scenario(false, SafetyMode::Off));
    env.reset(Some(0));
    place_person(&mut env, (3.0, 3.0));
    env.step(0).unwrap();
    assert!(!env.info().metrics.contains_key("safety.interventions"));
}

#[test]
fn a_missing_detector_checkpoint_is_a_build_error() {
    let s = scenario(
        false,
        SafetyMode::Detector("no/such/detector.safetensors".into()),
    );
    let mut b = SimBuilder::new(s);
    b.add_plugin(SensorsPlugin)
        .add_plugin(shopfloor_safety::SafetyPlugin);
    let err = b.build().err().expect("the build must fail").to_string();
    assert!(
        err.contains("safety.mode") && err.contains("does not exist"),
        "{err}"
    );
}

#[test]
fn the_arbiter_needs_the_camera() {
    let mut s = scenario(false, SafetyMode::Oracle);
    s.sensors.camera.enabled = false;
    s.observation.image = false;
    let mut b = SimBuilder::new(s);
    b.add_plugin(SensorsPlugin)
        .add_plugin(shopfloor_safety::SafetyPlugin);
    let err = b.build().err().expect("the build must fail").to_string();
    assert!(err.contains("sensors.camera.enabled"), "{err}");
}

/// A plugin rule that always requests `(v, w)`.
struct FixedRule {
    name: &'static str,
    v: f64,
    w: f64,
}

impl Plugin for FixedRule {
    fn build(&self, sim: &mut SimBuilder) {
        let (name, v, w) = (self.name, self.v, self.w);
        sim.add_safety_systems(
            SafetySystems::Decide,
            move |mut q: bevy_ecs::prelude::Query<&mut SafetyRequests, With<Robot>>| {
                for mut r in &mut q {
                    r.push(name, v, w);
                }
            },
        );
    }
}

fn drive_command(env: &mut Env) -> DriveCommand {
    let world = env.world_mut();
    let mut q = world.query_filtered::<&DriveCommand, With<Robot>>();
    *q.single(world).unwrap()
}

fn env_with_rules(mode: SafetyMode, rules: Vec<FixedRule>) -> Env {
    let mut b = SimBuilder::new(scenario(false, mode));
    b.add_plugin(SensorsPlugin)
        .add_plugin(shopfloor_safety::SafetyPlugin);
    for r in rules {
        b.add_plugin(r);
    }
    b.build()
        .expect("rules in SafetySystems::Decide build beside the arbiter without ambiguity")
}

#[test]
fn several_rules_give_the_most_restrictive_command_in_any_order() {
    let slow = || FixedRule {
        name: "slow",
        v: 0.1,
        w: 0.2,
    };
    let turn = || FixedRule {
        name: "turn",
        v: -0.3,
        w: 0.0,
    };
    for rules in [vec![slow(), turn()], vec![turn(), slow()]] {
        let mut env = env_with_rules(SafetyMode::Off, rules);
        env.reset(Some(0));
        env.step(0).unwrap();
        let cmd = drive_command(&mut env);
        assert!(cmd.overridden);
        assert_eq!((cmd.v, cmd.w), (0.1, 0.2), "the slowest request wins");
    }
}

#[test]
fn the_arbiters_stop_wins_over_a_plugin_rules_slow_down() {
    let slow = FixedRule {
        name: "slow",
        v: 0.1,
        w: 0.2,
    };
    let mut env = env_with_rules(SafetyMode::Oracle, vec![slow]);
    env.reset(Some(0));
    place_person(&mut env, (6.0, 3.0));
    env.step(0).unwrap();
    let cmd = drive_command(&mut env);
    assert_eq!(
        (cmd.v, cmd.w),
        (0.1, 0.2),
        "nobody near: only the plugin rule asks"
    );
    place_person(&mut env, (3.0, 3.0));
    env.step(0).unwrap();
    let cmd = drive_command(&mut env);
    assert_eq!(
        (cmd.v, cmd.w),
        (0.0, 0.0),
        "the arbiter's stop is more restrictive"
    );
    let world = env.world_mut();
    let mut q = world.query_filtered::<&SafetyRequests, With<Robot>>();
    assert!(
        q.single(world).unwrap().0.is_empty(),
        "requests are cleared once combined"
    );
}
