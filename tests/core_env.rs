//! The simulation core through the Env API: determinism, exact kinematics, gate rules,
//! collisions, and the env checker over every bundled scenario.

use shopfloor::core::checker::check_env;
use shopfloor::core::mission::{MissReason, Outcome};
use shopfloor::core::prelude::*;

fn env_from(text: &str) -> Env {
    let s = Scenario::from_ron_str(text, "test").unwrap();
    shopfloor::default_plugins().build(s).unwrap()
}

fn truth_env(text: &str) -> Env {
    let s = Scenario::from_ron_str(text, "test").unwrap();
    let mut b = SimBuilder::new(s);
    b.add_plugin(TruthObservationPlugin);
    b.build().unwrap()
}

/// A 10 x 6 hall with walls, two gates at x = 3 and x = 6, the robot at `start`.
fn two_gates(start: (f64, f64), heading_deg: f64) -> String {
    format!(
        r#"(
            floor: (size: (10.0, 6.0), perimeter: Some(())),
            gates: [
                (posts: ((3.0, 4.0), (3.0, 2.0)), colour: (0.0, 1.0, 0.0)),
                (posts: ((6.0, 4.0), (6.0, 2.0)), colour: (1.0, 1.0, 1.0)),
            ],
            mission: (miss_margin: 1.0),
            robot: (start: Pose(position: ({}, {}), heading_deg: {heading_deg})),
            sensors: (camera: (enabled: false)),
            observation: (image: false),
        )"#,
        start.0, start.1
    )
}

fn drive(env: &mut Env, action: usize, max: usize) -> (f64, Vec<f64>) {
    let mut total = 0.0;
    let mut rewards = Vec::new();
    for _ in 0..max {
        let s = env.step(action).unwrap();
        total += s.reward;
        rewards.push(s.reward);
        if s.terminated || s.truncated {
            break;
        }
    }
    (total, rewards)
}

#[test]
fn passing_gates_in_order_succeeds() {
    let mut env = truth_env(&two_gates((1.0, 3.0), 0.0));
    env.reset(Some(0));
    let (total, _) = drive(&mut env, 0, 500);
    let info = env.info();
    assert_eq!(info.outcome, Some(Outcome::Success));
    assert_eq!(info.gates_passed, 2);
    // Progress 2 m to gate 0 and 3 m to gate 1, +1 per gate.
    assert!((total - 7.0).abs() < 1e-9, "total reward {total}");
}

#[test]
fn crossing_beside_the_posts_is_a_miss() {
    let mut env = truth_env(&two_gates((1.0, 4.6), 0.0));
    env.reset(Some(0));
    let (_, rewards) = drive(&mut env, 0, 500);
    assert_eq!(
        env.info().outcome,
        Some(Outcome::MissedGate {
            gate: 0,
            reason: MissReason::Outside
        })
    );
    let last = *rewards.last().unwrap();
    assert!(last < -0.9, "the miss penalty applies: {last}");
}

#[test]
fn passing_a_later_gate_first_is_out_of_order() {
    let text = r#"(
        floor: (size: (10.0, 8.0), perimeter: Some(())),
        gates: [
            (posts: ((3.0, 7.0), (3.0, 6.0)), colour: (0.0, 1.0, 0.0)),
            (posts: ((3.0, 3.0), (3.0, 1.5)), colour: (1.0, 1.0, 1.0)),
        ],
        mission: (miss_margin: 1.0),
        robot: (start: Pose(position: (1.0, 2.2), heading_deg: 0.0)),
        observation: (image: false),
        sensors: (camera: (enabled: false)),
    )"#;
    let mut env = truth_env(text);
    env.reset(Some(0));
    drive(&mut env, 0, 500);
    assert_eq!(
        env.info().outcome,
        Some(Outcome::MissedGate {
            gate: 0,
            reason: MissReason::OutOfOrder
        })
    );
}

#[test]
fn wall_collision_ends_with_minus_one() {
    let mut env = truth_env(&two_gates((1.0, 3.0), 180.0));
    env.reset(Some(0));
    let (_, rewards) = drive(&mut env, 0, 500);
    let info = env.info();
    assert_eq!(info.outcome, Some(Outcome::Collision(CollisionKind::Wall)));
    let c = info.collision.unwrap();
    assert_eq!(c.side, ContactSide::Front);
    // The last step: -1 plus a small negative progress term (moving away from the gate).
    let last = *rewards.last().unwrap();
    assert!((-1.1..-0.99).contains(&last), "{last}");
    // The robot stopped where its footprint first touched the wall face (x = 0).
    let x = env.truth().pose.x;
    let r = env.scenario().robot.footprint_radius;
    assert!(x >= r - 0.06 && x <= r + 1e-3, "robot centre at x = {x}");
    assert!(env.step(0).is_err(), "stepping after the end is an error");
}

#[test]
fn kinematics_match_the_analytic_arc() {
    let text = r#"(
        floor: (size: (20.0, 20.0)),
        gates: [(posts: ((19.0, 19.5), (19.0, 18.5)), colour: (0.0, 1.0, 0.0))],
        robot: (start: Pose(position: (10.0, 10.0), heading_deg: 30.0)),
        actions: [(v: 0.4, w: 0.5)],
        timing: (control_period: 0.1, physics_substeps: 3, max_steps: 100),
        observation: (image: false),
        sensors: (camera: (enabled: false)),
    )"#;
    let mut env = truth_env(text);
    env.reset(Some(0));
    let (x0, y0, th0) = (10.0f64, 10.0f64, 30f64.to_radians());
    let (v, w) = (0.4f64, 0.5f64);
    for k in 1..=60 {
        env.step(0).unwrap();
        let t = k as f64 * 0.1;
        let x = x0 + v / w * ((th0 + w * t).sin() - th0.sin());
        let y = y0 - v / w * ((th0 + w * t).cos() - th0.cos());
        let p = env.truth().pose;
        assert!(
            (p.x - x).abs() < 1e-6 && (p.y - y).abs() < 1e-6,
            "step {k}: ({}, {}) vs ({x}, {y})",
            p.x,
            p.y
        );
    }
}

fn trajectory(env: &mut Env, seed: u64, steps: usize) -> Vec<(Pose2, f64, Vec<f32>)> {
    env.reset(Some(seed));
    let mut out = Vec::new();
    for k in 0..steps {
        let a = [0, 0, 1, 0, 2][k % 5];
        match env.step(a) {
            Ok(s) => {
                let (r, obs) = (s.reward, s.observation.vector.clone());
                out.push((env.truth().pose, r, obs));
            }
            Err(_) => break,
        }
        if env.is_done() {
            break;
        }
    }
    out
}

#[test]
fn same_seed_same_trajectory_different_seed_differs() {
    let s = Scenario::bundled("factory").unwrap();
    let mut a = shopfloor::default_plugins().build(s.clone()).unwrap();
    let mut b = shopfloor::default_plugins().build(s).unwrap();
    let ta = trajectory(&mut a, 11, 200);
    let tb = trajectory(&mut b, 11, 200);
    assert_eq!(ta, tb);
    // The factory's start region randomises the pose by seed.
    let tc = trajectory(&mut b, 12, 200);
    assert_ne!(ta[0].0, tc[0].0);
}

#[test]
fn env_checker_passes_on_every_bundled_scenario() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    files.sort();
    assert!(files.len() >= 3);
    for f in files {
        let s = Scenario::from_path(&f).unwrap();
        let make = || shopfloor::default_plugins().build(s.clone()).unwrap();
        check_env(&make, 3, 300).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
    }
}

#[test]
fn gymnasium_step_semantics() {
    let mut env = env_from(&two_gates((1.0, 3.0), 0.0));
    assert!(matches!(env.step(0), Err(EnvError::NotReset)));
    env.reset(Some(1));
    assert!(matches!(
        env.step(7),
        Err(EnvError::InvalidAction { action: 7, n: 3 })
    ));
    let s = env.step(0).unwrap();
    assert!(!s.terminated && !s.truncated);
    assert_eq!(s.info.step, 1);
}

/// A policy that chooses an action outside the table ends `run_episode` with an error naming
/// the action and the table size (it does not panic).
#[test]
fn an_out_of_range_action_is_an_error_naming_it() {
    use shopfloor::core::episode::{EpisodeError, run_episode};
    use shopfloor::core::policy::{Policy, PolicyContext};

    struct Overreach;
    impl Policy for Overreach {
        fn name(&self) -> String {
            "overreach".into()
        }
        fn act(&mut self, _observation: &Observation, ctx: &PolicyContext) -> usize {
            ctx.scenario.actions.len() + 2
        }
    }
    let mut env = env_from(&two_gates((1.0, 3.0), 0.0));
    let n = env.scenario().actions.len();
    let err = run_episode(&mut env, &mut Overreach, 0, 0, false, &mut ()).unwrap_err();
    assert_eq!(
        err,
        EpisodeError::Env(EnvError::InvalidAction { action: n + 2, n })
    );
    let message = err.to_string();
    assert!(
        message.contains(&format!("action {}", n + 2))
            && message.contains(&format!("Discrete({n})")),
        "{message}"
    );
}
