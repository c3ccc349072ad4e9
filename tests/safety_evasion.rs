//! The evasive rule and its lidar people tracker through the Env API.
//!
//! - The tracker against ground truth on factory_people (three random walkers, the scripted
//!   follower driving, 6 episodes): of the tracks seen twice, half lie within 0.02 m of a real
//!   person's centre, 95% within 0.2 m and all within 0.35 m (a person partly hidden or beside
//!   a mapped solid shows only a sliver); the velocity of tracks seen five times is within
//!   0.3 m/s of the person's for 90% of them. Measured when written: median 0.000 m, p95 0.168
//!   m, max 0.279 m, velocity p90 0.243 m/s (tracks and truth both after the step; the first
//!   release compared the tracks of the scan before: 0.164, 0.282, 0.217).
//! - A person walking straight at the robot while the oracle's brake holds it: without the rule
//!   the person walks into it; with it the robot gets out of the way, its evasive request
//!   outranking the brake's stop.

use bevy_ecs::prelude::With;
use shopfloor::core::geometry::Vec2;
use shopfloor::core::people::Person;
use shopfloor::core::physics::Physics;
use shopfloor::core::policy::{Policy, PolicyContext, ScriptedPolicy};
use shopfloor::core::prelude::*;
use shopfloor::core::scenario::EvasionConfig;
use shopfloor_safety::EvasionState;
use shopfloor_safety::tracking::PerceivedPeople;
use shopfloor_sensors::camera::{RgbdCamera, SceneColours};
use shopfloor_sensors::lidar::LidarSensor;
use shopfloor_sensors::{CameraFrame, LidarScan};

fn percentile(mut v: Vec<f64>, q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

#[test]
fn lidar_tracks_match_the_people_within_the_stated_bounds() {
    // The tracker runs whenever the robot has a lidar, with or without the evasive rule.
    let mut scenario = Scenario::bundled("factory_people").unwrap();
    scenario.sensors.lidar = Some(Default::default());
    let mut env = shopfloor::standard_plugins().build(scenario).unwrap();
    let mut policy = ScriptedPolicy::default();
    let (mut position_errors, mut velocity_errors) = (Vec::new(), Vec::new());
    for episode in 0..6 {
        env.reset_episode(7, episode);
        policy.reset(&PolicyContext::from_env(&env));
        for _ in 0..250 {
            let action = policy.act(env.observation(), &PolicyContext::from_env(&env));
            let done = env
                .step(action)
                .map(|s| s.terminated || s.truncated)
                .unwrap();
            // The tracks after a step come from the scan taken at its end, with the observation.
            let truth = env.people();
            let world = env.world_mut();
            let mut q = world.query_filtered::<&PerceivedPeople, With<Robot>>();
            for track in &q.single(world).unwrap().tracks {
                if track.seen < 2 {
                    continue;
                }
                let nearest = truth
                    .iter()
                    .min_by(|a, b| {
                        (a.position - track.position)
                            .norm()
                            .total_cmp(&(b.position - track.position).norm())
                    })
                    .unwrap();
                position_errors.push((nearest.position - track.position).norm());
                if track.seen >= 5 {
                    velocity_errors.push((nearest.velocity - track.velocity).norm());
                }
            }
            if done {
                break;
            }
        }
    }
    assert!(
        position_errors.len() > 500,
        "{} tracks",
        position_errors.len()
    );
    assert!(
        velocity_errors.len() > 200,
        "{} tracks",
        velocity_errors.len()
    );
    let median = percentile(position_errors.clone(), 0.5);
    let p95 = percentile(position_errors.clone(), 0.95);
    let worst = percentile(position_errors, 1.0);
    let v90 = percentile(velocity_errors, 0.9);
    eprintln!(
        "position error: median {median:.3} m, p95 {p95:.3} m, max {worst:.3} m; velocity error \
         p90 {v90:.3} m/s"
    );
    assert!(median <= 0.02, "median position error {median} m");
    assert!(p95 <= 0.2, "95th percentile position error {p95} m");
    assert!(worst <= 0.35, "a track {worst} m from every person");
    assert!(v90 <= 0.3, "90th percentile velocity error {v90} m/s");
}

/// A 10 x 6 m hall, the robot at (2, 3) facing +x, one person placed by the test.
fn hall(evasion: Option<EvasionConfig>) -> Scenario {
    let text = r#"(
        name: "evasion_test",
        floor: (size: (10.0, 6.0), perimeter: Some((thickness: 0.2, height: 2.5))),
        gates: [(name: "g", posts: ((8.5, 5.0), (8.5, 3.6)), colour: (0.1, 0.75, 0.2))],
        robot: (start: Pose(position: (2.0, 3.0), heading_deg: 0.0)),
        people: (count: 1, speed: (0.0, 0.0), start_clearance: 0.5),
        sensors: (lidar: Some(())),
        safety: (mode: Oracle),
        timing: (control_period: 0.1, physics_substeps: 2, max_steps: 200),
    )"#;
    let mut s = Scenario::from_ron_str(text, "evasion_test").unwrap();
    s.safety.evasion = evasion;
    s
}

/// Moves person 0 to `p`, then scans the lidar and renders the camera again as
/// `SimSystems::Perceive` would have.
fn place_person(env: &mut Env, p: Vec2) {
    let world = env.world_mut();
    let mut q = world.query_filtered::<&mut Pose2, With<Person>>();
    for mut pose in q.iter_mut(world) {
        pose.x = p.x;
        pose.y = p.y;
    }
    let mut physics = world.resource_mut::<Physics>();
    physics.set_person_position(0, p);
    physics.refresh();
    let time = world.resource::<SimClock>().time;
    let mut q = world.query_filtered::<(&Pose2, &LidarSensor, &RgbdCamera), With<Robot>>();
    let (pose, sensor, camera) = q.single(world).unwrap();
    let (pose, lidar, camera) = (*pose, sensor.0.lidar().clone(), camera.0.clone());
    let mut scan = LidarScan::empty(&lidar);
    lidar.scan(world.resource::<Physics>(), pose, &mut scan);
    scan.time = time;
    scan.fresh = true;
    let colours = world.resource::<SceneColours>().clone();
    let mut frame = camera.new_frame();
    camera.render(
        world.resource::<Physics>(),
        &|k| colours.colour(k),
        pose,
        &mut frame,
    );
    let mut q = world.query_filtered::<(&mut LidarScan, &mut CameraFrame), With<Robot>>();
    let (mut s, mut f) = q.single_mut(world).unwrap();
    *s = scan;
    *f = frame;
}

/// A person (placed by the test, so the walkers' own collision checks do not see them) walks
/// from (6, 3) towards -x at `speed` m/s, straight at the robot, until they would have walked
/// 5.5 m; the policy keeps proposing forward. Returns the smallest gap between the robot's and
/// the person's bodies (negative: they overlap) and whether the rule evaded at a tick where the
/// brake also held.
fn walk_at_the_robot(evasion: Option<EvasionConfig>, speed: f64) -> (f64, bool) {
    let mut env = shopfloor::standard_plugins().build(hall(evasion)).unwrap();
    env.reset(Some(0));
    let mut evaded_over_the_brake = false;
    let mut gap = f64::INFINITY;
    let step = 0.1 * speed;
    for k in 0..(5.5 / step).round() as u32 {
        let person = Vec2::new(6.0 - step * f64::from(k), 3.0);
        place_person(&mut env, person);
        env.step(0).unwrap();
        let world = env.world_mut();
        let mut q = world.query_filtered::<(
            &Pose2,
            &DriveCommand,
            Option<&EvasionState>,
            &shopfloor_safety::SafetyState,
        ), With<Robot>>();
        let (pose, cmd, state, safety) = q.single(world).unwrap();
        if state.is_some_and(|s| s.evading) && safety.braking && (cmd.v, cmd.w) != (0.0, 0.0) {
            evaded_over_the_brake = true;
        }
        let next = Vec2::new(person.x - step, person.y);
        if std::env::var("DBG").is_ok() {
            eprintln!(
                "k {k} person {:.2} robot ({:.2}, {:.2}, {:.2}) cmd ({:.2}, {:.2}) evading {:?} braking {}",
                person.x,
                pose.x,
                pose.y,
                pose.theta,
                cmd.v,
                cmd.w,
                state.map(|s| s.evading),
                safety.braking
            );
        }
        gap = gap.min((pose.position() - next).norm() - 0.26 - 0.25);
    }
    (gap, evaded_over_the_brake)
}

#[test]
fn the_robot_gets_out_of_the_way_of_a_person_walking_at_it() {
    let (gap, _) = walk_at_the_robot(None, 1.0);
    assert!(
        gap < 0.0,
        "braked and standing, the robot is walked into (gap {gap})"
    );
    let (gap, evaded_over_the_brake) = walk_at_the_robot(Some(EvasionConfig::default()), 1.0);
    assert!(
        gap > 0.0,
        "the evasive rule must get the robot out of the way (gap {gap})"
    );
    assert!(
        evaded_over_the_brake,
        "the escape must outrank the brake's stop"
    );
}

/// `safety.evasion.escape_speed`: a person running at the robot at 2.5 m/s runs into it when the
/// rule has only its slow escapes (at 1.6 m/s the slow ones keep 0.20 m, the fast 0.28 m), and
/// misses it when the fast ones may be tried. A speed outside [0.4, 1] names the field.
#[test]
fn fast_escapes_get_out_of_the_way_of_a_person_the_slow_ones_cannot() {
    let slow = EvasionConfig::default();
    let (slow_gap, _) = walk_at_the_robot(Some(slow.clone()), 2.5);
    let fast = EvasionConfig {
        escape_speed: 0.75,
        ..slow
    };
    let (fast_gap, _) = walk_at_the_robot(Some(fast), 2.5);
    assert!(
        slow_gap < 0.0 && fast_gap > 0.0,
        "slow escapes: gap {slow_gap}; fast: {fast_gap}"
    );
    for bad in [0.2, 1.5, f64::NAN] {
        let rule = EvasionConfig {
            escape_speed: bad,
            ..EvasionConfig::default()
        };
        assert_names_field(rule, "safety.evasion.escape_speed", "[0.4, 1]");
    }
}

/// Validation of the hall with evasive rule `rule` names `field` with the allowed `range`.
fn assert_names_field(rule: EvasionConfig, field: &str, range: &str) {
    let issues = shopfloor::core::scenario::validate(&hall(Some(rule)));
    assert!(
        issues
            .iter()
            .any(|i| i.field == field && i.message.contains(range)),
        "{field}: {issues:?}"
    );
}

/// `safety.turn_while_braking`: a person stands 1.2 m ahead, so the oracle's brake holds the
/// robot, and the policy keeps proposing `left` (0.15 m/s, 1 rad/s). With the paper's brake the
/// robot does not move; with the flag it turns in place, and does not translate, until the
/// person is out of view and the brake lets go.
#[test]
fn turning_while_braking_turns_in_place_and_never_drives() {
    let turn = |flag: bool| {
        let mut s = hall(None);
        s.safety.turn_while_braking = flag;
        let mut env = shopfloor::standard_plugins().build(s).unwrap();
        env.reset(Some(0));
        let start = env.truth().pose;
        let (mut braked_turning, mut free) = (0, 0);
        for _ in 0..10 {
            place_person(&mut env, Vec2::new(3.2, 3.0));
            env.step(1).unwrap();
            let world = env.world_mut();
            let mut q = world
                .query_filtered::<(&DriveCommand, &shopfloor_safety::SafetyState), With<Robot>>();
            let (cmd, safety) = q.single(world).unwrap();
            if safety.braking {
                assert_eq!(cmd.v, 0.0, "a braked robot never drives");
                braked_turning += usize::from(cmd.w != 0.0);
            } else {
                free += 1;
            }
        }
        let end = env.truth().pose;
        (start, end, braked_turning, free)
    };
    let (start, end, turning, free) = turn(false);
    assert_eq!((turning, free), (0, 0), "held for good");
    assert!(
        (end.theta - start.theta).abs() < 1e-3,
        "held: {start:?} -> {end:?}"
    );
    let (start, end, turning, free) = turn(true);
    assert!(turning >= 3, "{turning} braked ticks turning");
    assert!(
        end.theta - start.theta > 0.3,
        "turned left: {start:?} -> {end:?}"
    );
    // Only the ticks after the brake let go drive (0.15 m/s for 0.1 s each).
    let driven = (end.position() - start.position()).norm();
    assert!(
        driven <= 0.015 * free as f64 + 0.01,
        "turned in place: {driven} m in {free} free ticks"
    );
}

/// `safety.evasion.enough_clearance_m` outside [0, 2] names its field and range.
#[test]
fn enough_clearance_out_of_range_names_the_field() {
    for bad in [-0.1, 2.5, f64::NAN] {
        let rule = EvasionConfig {
            enough_clearance_m: Some(bad),
            ..EvasionConfig::default()
        };
        assert_names_field(rule, "safety.evasion.enough_clearance_m", "[0, 2]");
    }
    let s = hall(Some(EvasionConfig {
        enough_clearance_m: Some(0.3),
        ..EvasionConfig::default()
    }));
    let issues = shopfloor::core::scenario::validate(&s);
    assert!(
        !issues.iter().any(|i| i.field.starts_with("safety.evasion")),
        "{issues:?}"
    );
}
