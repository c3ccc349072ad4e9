//! The route shield (`plugins: {"shield": ()}`) through the Env API: in a 10 x 6 m hall with
//! the robot at (2, 3) facing +x, forward into a short wall just ahead is replaced by a turn
//! (and counted), forward on an open floor is left alone, a world without the section has no
//! shield; a random walker in the factory hall that hits walls, machines and posts in most
//! episodes hits none with the shield (vetting from the true pose); with speed-and-separation
//! monitoring beside it, the monitor judges the shielded turn (the robot turns away from the
//! wall rather than standing at it), and the shield builds beside every other rule; a bad section names its field and the allowed range, or
//! where the typo is.

use shopfloor::core::policy::{Policy, PolicyContext, RandomPolicy};
use shopfloor::core::prelude::*;
use shopfloor::core::scenario::{
    EvasionConfig, LidarCheckConfig, LidarConfig, PluginSection, SafetyMode, SeparationConfig,
    SeparationTarget,
};
use shopfloor_safety::shield::INTERVENTIONS;

/// The hall, optionally with a 2 m wall across the robot's path at `x = wall`, and the shield
/// section `shield` (RON) when given.
fn hall(wall: Option<f64>, shield: Option<&str>) -> Scenario {
    let walls = match wall {
        Some(x) => {
            format!("walls: [(from: ({x}, 2.0), to: ({x}, 4.0), thickness: 0.1, height: 2.5)],")
        }
        None => String::new(),
    };
    let text = format!(
        r#"(
        name: "shield_test",
        floor: (size: (10.0, 6.0), perimeter: Some((thickness: 0.2, height: 2.5))),
        {walls}
        gates: [(name: "g", posts: ((8.0, 3.8), (8.0, 2.2)), colour: (0.1, 0.75, 0.2))],
        robot: (start: Pose(position: (2.0, 3.0), heading_deg: 0.0)),
        sensors: (camera: (enabled: false)),
        observation: (image: false, vector: [Position, Heading], pose_source: Truth),
        timing: (control_period: 0.1, physics_substeps: 2, max_steps: 100),
    )"#
    );
    let mut s = Scenario::from_ron_str(&text, "shield_test").unwrap();
    if let Some(section) = shield {
        s.plugins
            .insert("shield".into(), PluginSection::from_ron(section).unwrap());
    }
    s
}

fn drive(env: &Env) -> DriveCommand {
    let world = env.world();
    let mut q = world
        .try_query_filtered::<&DriveCommand, bevy_ecs::query::With<Robot>>()
        .unwrap();
    *q.single(world).unwrap()
}

const FORWARD: usize = 0;

#[test]
fn forward_into_a_wall_becomes_a_turn_and_is_counted() {
    let mut env = shopfloor::standard_plugins()
        .build(hall(Some(2.6), Some("()")))
        .unwrap();
    env.reset(Some(1));
    env.step(FORWARD).unwrap();
    // The shield amends the proposal (no safety rule overrode it).
    let cmd = drive(&env);
    assert!(!cmd.overridden, "{cmd:?}");
    let turn = cmd_action(&env, cmd);
    assert_ne!(turn, FORWARD);
    assert!(
        env.scenario().actions[turn].w.abs() > 0.5,
        "the shield turns: {cmd:?}"
    );
    assert_eq!(env.info().metrics[INTERVENTIONS], 1.0);

    // The same world without the section: forward stands and no metric is kept.
    let mut plain = shopfloor::standard_plugins()
        .build(hall(Some(2.6), None))
        .unwrap();
    plain.reset(Some(1));
    plain.step(FORWARD).unwrap();
    assert_eq!(cmd_action(&plain, drive(&plain)), FORWARD);
    assert!(!plain.info().metrics.contains_key(INTERVENTIONS));
}

#[test]
fn the_separation_monitor_judges_the_shielded_turn() {
    // The wall 0.35 m ahead lies in the protective field, which stops translation; had the
    // shield's turn joined the monitor's (0, 0) as a request, the stop would win and the robot
    // would stand at the wall. The shield amends the proposal first, so the monitor lets the
    // turn through.
    let with_monitor = |shield: Option<&str>| {
        let mut s = hall(Some(2.6), shield);
        s.sensors.lidar = Some(LidarConfig::default());
        s.safety.separation = Some(SeparationConfig {
            react_to: SeparationTarget::Anything,
            ..SeparationConfig::default()
        });
        let mut env = shopfloor::standard_plugins().build(s).unwrap();
        env.reset(Some(1));
        env.step(FORWARD).unwrap();
        drive(&env)
    };
    let alone = with_monitor(None);
    assert_eq!(
        (alone.v, alone.w),
        (0.0, 0.0),
        "the monitor stops forward: {alone:?}"
    );
    let shielded = with_monitor(Some("()"));
    assert!(shielded.w.abs() > 0.5, "the robot turns away: {shielded:?}");
}

#[test]
fn the_shield_builds_beside_every_other_rule() {
    // Every rule resets its metrics at reset; the schedule refuses an ambiguous order, so a
    // missing ordering shows here as a build error.
    let mut s = hall(Some(2.6), Some("()"));
    s.sensors.camera.enabled = true;
    s.sensors.lidar = Some(LidarConfig::default());
    s.safety.mode = SafetyMode::Oracle;
    s.safety.lidar_check = Some(LidarCheckConfig::default());
    s.safety.separation = Some(SeparationConfig::default());
    s.safety.evasion = Some(EvasionConfig::default());
    let mut env = shopfloor::standard_plugins().build(s).unwrap();
    env.reset(Some(1));
    env.step(FORWARD).unwrap();
    assert_eq!(env.info().metrics[INTERVENTIONS], 1.0);
}

/// The action of the table the final command is.
fn cmd_action(env: &Env, cmd: DriveCommand) -> usize {
    env.scenario()
        .actions
        .iter()
        .position(|a| a.v == cmd.v && a.w == cmd.w)
        .expect("the shield requests an action of the table")
}

#[test]
fn forward_on_an_open_floor_is_left_alone() {
    let mut env = shopfloor::standard_plugins()
        .build(hall(None, Some("(horizon_s: 0.8)")))
        .unwrap();
    env.reset(Some(1));
    for _ in 0..5 {
        env.step(FORWARD).unwrap();
        assert_eq!(cmd_action(&env, drive(&env)), FORWARD);
    }
    assert_eq!(env.info().metrics[INTERVENTIONS], 0.0);
}

/// Solid collisions of a random walker over `episodes` factory episodes of 300 steps.
fn random_walk_collisions(shield: bool, episodes: u64) -> usize {
    let mut s = Scenario::bundled("factory").unwrap();
    s.sensors.camera.enabled = false;
    s.observation.image = false;
    s.timing.max_steps = shopfloor::core::scenario::StepLimit::Steps(300);
    if shield {
        s.plugins.insert(
            "shield".into(),
            PluginSection::from_ron("(pose: Truth)").unwrap(),
        );
    }
    let mut env = shopfloor::standard_plugins().build(s).unwrap();
    let mut collisions = 0;
    for seed in 0..episodes {
        let mut obs = env.reset(Some(seed)).0.clone();
        let mut policy = RandomPolicy::default();
        policy.reset(&PolicyContext::from_env(&env));
        loop {
            let a = policy.act(&obs, &PolicyContext::from_env(&env));
            let step = env.step(a).unwrap();
            let done = step.terminated || step.truncated;
            obs = step.observation.clone();
            if done {
                let info = env.info();
                collisions += ["wall", "obstacle", "post"]
                    .iter()
                    .filter(|k| info.metrics[&format!("collision.{k}")] > 0.0)
                    .count();
                break;
            }
        }
    }
    collisions
}

#[test]
fn a_random_walker_with_the_shield_stays_off_the_solids() {
    let without = random_walk_collisions(false, 12);
    let with = random_walk_collisions(true, 12);
    assert!(
        without >= 6,
        "the random walker hits solids: {without} of 12"
    );
    assert_eq!(with, 0, "with the shield: {with} of 12");
}

#[test]
fn a_bad_section_names_its_field_and_range_or_its_place() {
    let e = shopfloor::standard_plugins()
        .build(hall(None, Some("(horizon_s: 0.0)")))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("plugins.shield.horizon_s"), "{e}");
    assert!(e.contains("out of range"), "{e}");
    let e = shopfloor::standard_plugins()
        .build(hall(None, Some("(horizon: 0.8)")))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("plugins.shield"), "{e}");
    assert!(e.contains("horizon"), "{e}");
    assert!(e.contains("1:2"), "the place of the typo: {e}");
}
