//! People through the Env API: the built-in `random_walk` and `worker` models and the
//! `social_force` plugin keep people in free space, workers dwell beside their stations,
//! social-force walkers pass around each other, bad parameters are build errors, and the safety
//! and social metrics count what happened between the robot and people.

use shopfloor::core::geometry::Vec2;
use shopfloor::core::people::{Person, Walk};
use shopfloor::core::prelude::*;
use shopfloor::core::scenario::{ActionSpec, Start};
use shopfloor_social_force::SocialForcePlugin;

/// An env with ground-truth observations and the social-force plugin (no camera cost).
fn env_for(s: Scenario) -> Env {
    let mut b = SimBuilder::new(s);
    b.add_plugin(TruthObservationPlugin)
        .add_plugin(SocialForcePlugin::default());
    b.build().unwrap()
}

/// `factory_people` with a robot that stands still and a long episode limit.
fn factory_with(model: &str, count: u32) -> Scenario {
    let mut s = Scenario::bundled("factory_people").unwrap();
    s.actions = vec![ActionSpec {
        name: "stop".into(),
        v: 0.0,
        w: 0.0,
    }];
    s.timing.max_steps = 20_000.into();
    s.people.count = count;
    s.people.model = model.into();
    s
}

/// People's index, pose and velocity, in index order.
fn people(env: &mut Env) -> Vec<(usize, Pose2, PlanarVelocity)> {
    let world = env.world_mut();
    let mut q = world.query::<(&Person, &Pose2, &PlanarVelocity)>();
    let mut v: Vec<_> = q.iter(world).map(|(p, x, v)| (p.index, *x, *v)).collect();
    v.sort_by_key(|t| t.0);
    v
}

/// Puts person `index` at `at`, standing, with a path to follow at `speed`.
fn place(env: &mut Env, index: usize, at: (f64, f64), path: &[(f64, f64)], speed: f64) {
    let world = env.world_mut();
    let mut q = world.query::<(&Person, &mut Pose2, &mut PlanarVelocity, &mut Walk)>();
    for (p, mut pose, mut vel, mut walk) in q.iter_mut(world) {
        if p.index == index {
            pose.x = at.0;
            pose.y = at.1;
            *vel = PlanarVelocity::default();
            walk.path = path.iter().map(|&(x, y)| Vec2::new(x, y)).collect();
            walk.speed = speed;
            walk.pause_left = if path.is_empty() { 1e9 } else { 0.0 };
        }
    }
}

/// Steps `ticks` times (resetting when an episode ends), calling `check` after every step and
/// reset; returns the number of resets.
fn run(env: &mut Env, ticks: usize, mut check: impl FnMut(&mut Env, usize)) -> usize {
    let mut resets = 0;
    for t in 0..ticks {
        let s = env.step(0).unwrap();
        let done = s.terminated || s.truncated;
        check(env, t);
        if done {
            env.reset(None);
            resets += 1;
            check(env, t);
        }
    }
    resets
}

/// Asserts that every person is on the floor and overlaps no solid; returns the distance walked.
fn free_space_run(model: &str, count: u32, ticks: usize, seed: u64) -> f64 {
    let mut env = env_for(factory_with(model, count));
    let map = env.floor_map().clone();
    let r = env.scenario().people.radius;
    env.reset(Some(seed));
    let mut last: Vec<Vec2> = people(&mut env).iter().map(|p| p.1.position()).collect();
    let mut walked = 0.0;
    run(&mut env, ticks, |env, t| {
        for (k, (i, pose, _)) in people(env).into_iter().enumerate() {
            let p = pose.position();
            assert!(
                map.contains_disc(p, r),
                "{model}: tick {t}: person {i} at {p} leaves the floor"
            );
            if let Some(solid) = map.first_overlap(p, r) {
                panic!(
                    "{model}: tick {t}: person {i} at {p} overlaps {:?}",
                    solid.kind
                );
            }
            let step = (p - last[k]).norm();
            // A reset teleports people; count walking only.
            if step < 1.0 {
                walked += step;
            }
            last[k] = p;
        }
    });
    walked
}

#[test]
fn random_walkers_stay_in_free_space_for_10000_ticks() {
    let walked = free_space_run("random_walk", 3, 10_000, 1);
    // Three people for 1000 s at 0.4 to 1.2 m/s with pauses: they really walk.
    assert!(walked > 1000.0, "walked only {walked} m");
}

#[test]
fn social_force_walkers_stay_in_free_space() {
    let walked = free_space_run("social_force", 30, 2_000, 2);
    assert!(walked > 3000.0, "walked only {walked} m");
}

#[test]
fn workers_dwell_beside_stations_outside_the_openings() {
    let mut s = factory_with("worker", 6);
    s.people.params.insert("dwell_s_min".into(), 5.0);
    s.people.params.insert("dwell_s_max".into(), 8.0);
    let mut env = env_for(s);
    let map = env.floor_map().clone();
    env.reset(Some(3));
    let dt = env.scenario().timing.control_period;
    let mut still = [0usize; 6];
    let mut dwells = [0usize; 6];
    run(&mut env, 3_000, |env, _| {
        for (i, pose, vel) in people(env) {
            if vel.x == 0.0 && vel.y == 0.0 {
                still[i] += 1;
            } else {
                still[i] = 0;
            }
            // Standing for 4 s is a dwell (a blocked worker replans within 1 s).
            if still[i] as f64 * dt >= 4.0 && (still[i] as f64 * dt - 4.0).abs() < 1e-9 {
                dwells[i] += 1;
                let p = pose.position();
                let (g, gate) = map
                    .gates
                    .iter()
                    .enumerate()
                    .min_by(|a, b| (a.1.left - p).norm().total_cmp(&(b.1.left - p).norm()))
                    .unwrap();
                let d = (gate.left - p).norm();
                assert!(d < 1.5, "worker {i} dwells {d} m from station {g}'s post");
                // Beside the left post, on the side away from the right one: not in the opening.
                let across = (p - gate.left).dot(&gate.across());
                assert!(across <= 0.0, "worker {i} dwells in gate {g}'s opening");
            }
        }
    });
    for (i, n) in dwells.iter().enumerate() {
        assert!(*n >= 3, "worker {i} dwelt {n} times in 300 s");
    }
}

/// A 14 x 6 hall split by a wall at y = 2.6: people walk in the 2.5 m corridor below it, the
/// robot stands still in the room above.
fn corridor_scenario(params: &[(&str, f64)]) -> Scenario {
    let mut text = String::from(
        r#"(
        floor: (size: (14.0, 6.0), perimeter: Some(())),
        walls: [(from: (0.0, 2.6), to: (14.0, 2.6), thickness: 0.2)],
        gates: [(posts: ((12.0, 5.5), (12.0, 3.5)), colour: (0.0, 1.0, 0.0))],
        robot: (start: Pose(position: (1.0, 4.5), heading_deg: 0.0)),
        actions: [(v: 0.0, w: 0.0)],
        timing: (max_steps: 10000),
        sensors: (camera: (enabled: false)),
        observation: (image: false),
        people: (count: 2, model: "social_force", pause_s: (1000.0, 1000.0),
                 spawn_regions: [(min: (0.5, 0.5), max: (13.5, 2.0))], start_clearance: 0.5,
                 params: {"#,
    );
    for (k, v) in params {
        text.push_str(&format!("\"{k}\": {v:?}, "));
    }
    text.push_str("}))");
    Scenario::from_ron_str(&text, "corridor test").unwrap()
}

/// Two people walking toward each other's start along the corridor: the minimum distance
/// between their centres and where they end after 30 s.
fn head_on(params: &[(&str, f64)], offset: f64, speeds: (f64, f64)) -> (f64, Pose2, Pose2) {
    let mut env = env_for(corridor_scenario(params));
    env.reset(Some(0));
    let y = 1.25;
    place(&mut env, 0, (2.0, y), &[(13.0, y)], speeds.0);
    place(
        &mut env,
        1,
        (12.0, y + offset),
        &[(1.0, y + offset)],
        speeds.1,
    );
    let mut min_gap = f64::INFINITY;
    for _ in 0..300 {
        let s = env.step(0).unwrap();
        assert!(!s.terminated, "nobody reaches the robot");
        let p = people(&mut env);
        min_gap = min_gap.min((p[0].1.position() - p[1].1.position()).norm());
    }
    let p = people(&mut env);
    (min_gap, p[0].1, p[1].1)
}

#[test]
fn social_force_people_facing_each_other_pass_around() {
    let r = corridor_scenario(&[]).people.radius;
    for (offset, speeds) in [
        (0.0, (1.2, 1.2)),
        (0.0, (0.6, 1.3)),
        (0.0, (0.4, 0.4)),
        (0.05, (1.56, 1.56)),
        (0.15, (1.0, 1.0)),
        (-0.3, (1.3, 0.8)),
    ] {
        let (min_gap, a, b) = head_on(&[], offset, speeds);
        let case = format!("offset {offset}, speeds {speeds:?}");
        assert!(
            min_gap > 2.0 * r,
            "{case}: bodies overlapped (centres {min_gap} m apart)"
        );
        assert!(a.x > 12.0, "{case}: person 0 ends at {a:?}");
        assert!(b.x < 2.0, "{case}: person 1 ends at {b:?}");
    }
    // The original model (no sidestep) leaves an exactly head-on pair facing each other: the
    // reason for `side_bias`.
    let (_, a, b) = head_on(&[("side_bias", 0.0)], 0.0, (1.2, 1.2));
    assert!(a.x < 12.0 && b.x > 2.0, "they passed: {a:?} {b:?}");
}

#[test]
fn unknown_and_invalid_params_are_build_errors() {
    let cases = [
        (
            "social_force",
            "speeed",
            1.0,
            "people.params.speeed: unknown parameter",
        ),
        (
            "social_force",
            "tau",
            -1.0,
            "people.params.tau: -1 is out of range",
        ),
        (
            "random_walk",
            "dwell_s_min",
            1.0,
            "people.params.dwell_s_min: unknown parameter",
        ),
        (
            "worker",
            "dwell_s_max",
            1.0,
            "people.params.dwell_s_max: 1 is below",
        ),
        (
            "random_walk",
            "give_way_m",
            -0.5,
            "people.params.give_way_m: -0.5 is out of range",
        ),
        (
            "worker",
            "give_way_fov_deg",
            400.0,
            "people.params.give_way_fov_deg: 400 is out of range",
        ),
    ];
    for (model, name, value, expected) in cases {
        let mut s = factory_with(model, 2);
        s.people.params.insert(name.into(), value);
        let mut b = SimBuilder::new(s);
        b.add_plugin(TruthObservationPlugin)
            .add_plugin(SocialForcePlugin::default());
        let err = b.build().err().expect("the build fails").to_string();
        assert!(err.contains(expected), "{model}/{name}: {err}");
        if err.contains("unknown") {
            assert!(
                err.contains("(known: "),
                "the known names are listed: {err}"
            );
        }
    }
    // Without the plugin, the model itself is unknown.
    let mut b = SimBuilder::new(factory_with("social_force", 2));
    b.add_plugin(TruthObservationPlugin);
    let err = b.build().err().expect("the build fails").to_string();
    assert!(
        err.contains("unknown pedestrian model `social_force`"),
        "{err}"
    );
}

fn trajectory(seed: u64) -> Vec<(f64, f64, f64, f64)> {
    let mut env = env_for(factory_with("social_force", 12));
    env.reset(Some(seed));
    let mut out = Vec::new();
    run(&mut env, 400, |env, _| {
        for (_, p, v) in people(env) {
            out.push((p.x, p.y, v.x, v.y));
        }
    });
    out
}

#[test]
fn social_force_is_deterministic() {
    let a = trajectory(5);
    assert_eq!(a, trajectory(5), "same seed, same walk, bit for bit");
    assert_ne!(a, trajectory(6), "another seed, another walk");
}

#[test]
fn the_standard_plugin_set_has_social_force() {
    let s = factory_with("social_force", 3);
    let mut env = shopfloor::default_plugins().build(s).unwrap();
    env.reset(Some(0));
    for _ in 0..20 {
        env.step(0).unwrap();
    }
    let moved = people(&mut env)
        .iter()
        .any(|(_, _, v)| v.x != 0.0 || v.y != 0.0);
    assert!(moved, "social-force people walk");
}

/// An open 10 x 6 floor with the robot standing at (5, 3) facing +x and one person.
fn open_floor(robot_action: (f64, f64), robot_at: (f64, f64)) -> Env {
    open_floor_with(robot_action, robot_at, &[])
}

/// [`open_floor`] with `people.params`.
fn open_floor_with(robot_action: (f64, f64), robot_at: (f64, f64), params: &[(&str, f64)]) -> Env {
    let mut s = Scenario::from_ron_str(
        r#"(
        floor: (size: (10.0, 6.0), perimeter: Some(())),
        gates: [(posts: ((9.0, 5.5), (9.0, 4.5)), colour: (0.0, 1.0, 0.0))],
        robot: (start: Pose(position: (5.0, 3.0), heading_deg: 0.0)),
        timing: (max_steps: 10000),
        sensors: (camera: (enabled: false)),
        observation: (image: false),
        people: (count: 1, pause_s: (1000.0, 1000.0), start_clearance: 0.0),
    )"#,
        "open floor",
    )
    .unwrap();
    for (name, value) in params {
        s.people.params.insert((*name).into(), *value);
    }
    s.actions = vec![ActionSpec {
        name: "test".into(),
        v: robot_action.0,
        w: robot_action.1,
    }];
    s.robot.start = Start::Pose {
        position: robot_at,
        heading_deg: 0.0,
    };
    env_for(s)
}

fn metric(env: &Env, name: &str) -> f64 {
    *env.info()
        .metrics
        .get(name)
        .unwrap_or_else(|| panic!("no metric {name}: {:?}", env.info().metrics))
}

#[test]
fn a_person_walking_into_the_robots_side_is_at_fault() {
    let mut env = open_floor((0.0, 0.0), (5.0, 3.0));
    env.reset(Some(0));
    place(&mut env, 0, (5.0, 5.0), &[(5.0, 3.0)], 1.0);
    let mut ended = false;
    for _ in 0..60 {
        if env.step(0).unwrap().terminated {
            ended = true;
            break;
        }
    }
    assert!(ended, "the person reaches the robot");
    let c = env.info().collision.expect("a collision");
    assert_eq!(c.kind, CollisionKind::Person);
    assert_eq!(c.side, ContactSide::Side);
    assert_eq!(metric(&env, "collision.person"), 1.0);
    assert_eq!(metric(&env, "collision.wall"), 0.0);
    assert_eq!(metric(&env, "collision.side.side"), 1.0);
    assert_eq!(metric(&env, "collision.person.person_at_fault"), 1.0);
    assert_eq!(metric(&env, "collision.person.robot_at_fault"), 0.0);
    assert_eq!(metric(&env, "people.min_distance"), 0.0);
    assert_eq!(metric(&env, "people.min_ttc_s"), 0.0);
    assert_eq!(metric(&env, "people.intimate_intrusions"), 1.0);
    assert_eq!(metric(&env, "people.personal_intrusions"), 1.0);
    // The gap shrinks at 1 m/s from 1.49 m: about 1.2 s in personal space, 0.45 s intimate.
    let personal = metric(&env, "people.personal_time_s");
    let intimate = metric(&env, "people.intimate_time_s");
    assert!((1.0..=1.4).contains(&personal), "personal time {personal}");
    assert!((0.3..=0.6).contains(&intimate), "intimate time {intimate}");
}

#[test]
fn a_walker_that_gives_way_stops_short_of_the_robot_and_walks_elsewhere() {
    let mut env = open_floor_with((0.0, 0.0), (5.0, 3.0), &[("give_way_m", 0.5)]);
    env.reset(Some(0));
    // The same walk as `a_person_walking_into_the_robots_side_is_at_fault`, which collides.
    place(&mut env, 0, (5.0, 5.0), &[(5.0, 3.0)], 1.0);
    let mut stood = 0;
    let mut left = false;
    for _ in 0..200 {
        assert!(!env.step(0).unwrap().terminated, "no collision");
        let (_, pose, vel) = people(&mut env)[0];
        let gap = (pose.position() - Vec2::new(5.0, 3.0)).norm() - 0.26 - 0.25;
        if vel.x == 0.0 && vel.y == 0.0 && gap < 0.6 {
            stood += 1;
        }
        left |= stood > 0 && gap > 1.0;
    }
    assert!(
        stood > 5,
        "the walker waits in front of the robot ({stood} ticks)"
    );
    assert!(left, "after waiting it walks to another waypoint");
    let closest = metric(&env, "people.min_distance");
    assert!(
        (0.4..0.5).contains(&closest),
        "stops within give_way_m: {closest}"
    );
    assert_eq!(metric(&env, "collision.person"), 0.0);
}

#[test]
fn a_walker_that_gives_way_still_does_not_see_the_robot_behind_it() {
    // The walker walks away along +x ahead of a faster robot: the robot is behind it.
    let mut env = open_floor_with((0.5, 0.0), (2.0, 3.0), &[("give_way_m", 0.5)]);
    env.reset(Some(0));
    place(&mut env, 0, (3.5, 3.0), &[(9.0, 3.0)], 0.2);
    let mut ended = false;
    for _ in 0..200 {
        if env.step(0).unwrap().terminated {
            ended = true;
            break;
        }
    }
    assert!(ended, "the robot catches up with the walker");
    assert_eq!(metric(&env, "collision.person.robot_at_fault"), 1.0);
}

#[test]
fn the_robot_driving_into_a_standing_person_is_at_fault() {
    let mut env = open_floor((0.5, 0.0), (2.0, 3.0));
    env.reset(Some(0));
    place(&mut env, 0, (5.0, 3.0), &[], 0.0);
    let mut ttc_seen = Vec::new();
    for _ in 0..100 {
        let done = env.step(0).unwrap().terminated;
        ttc_seen.push(metric(&env, "people.min_ttc_s"));
        if done {
            break;
        }
    }
    let c = env.info().collision.expect("a collision");
    assert_eq!(
        (c.kind, c.side),
        (CollisionKind::Person, ContactSide::Front)
    );
    assert_eq!(metric(&env, "collision.person.robot_at_fault"), 1.0);
    assert_eq!(metric(&env, "collision.person.person_at_fault"), 0.0);
    assert_eq!(metric(&env, "collision.side.front"), 1.0);
    // After the first step (the robot ramps up to 0.5 m/s), TTC = gap / 0.5 m/s, well below 10 s.
    assert!(ttc_seen[5] < 5.0, "{:?}", &ttc_seen[..6]);
    assert_eq!(*ttc_seen.last().unwrap(), 0.0);
}

#[test]
fn a_person_passing_close_is_an_intrusion_and_never_a_collision_course() {
    let mut env = open_floor((0.0, 0.0), (5.0, 3.0));
    env.reset(Some(0));
    // Centres 0.81 m apart at the closest: a 0.3 m gap (radii 0.26 and 0.25).
    place(&mut env, 0, (1.0, 3.81), &[(9.0, 3.81)], 1.0);
    for _ in 0..100 {
        assert!(!env.step(0).unwrap().terminated);
    }
    let min = metric(&env, "people.min_distance");
    assert!((min - 0.3).abs() < 0.01, "min distance {min}");
    assert_eq!(metric(&env, "people.intimate_intrusions"), 1.0);
    assert_eq!(metric(&env, "people.personal_intrusions"), 1.0);
    // Personal space while |dx| < sqrt(1.71^2 - 0.81^2) = 1.506 m: about 3 s at 1 m/s.
    let personal = metric(&env, "people.personal_time_s");
    assert!((personal - 3.0).abs() <= 0.25, "personal time {personal}");
    // Moving parallel with a 0.81 m offset (> 0.51 m reach): never on a collision course.
    assert_eq!(metric(&env, "people.min_ttc_s"), 10.0);
    assert_eq!(metric(&env, "collision.person"), 0.0);
}

#[test]
fn without_people_only_the_collision_counters_exist() {
    let mut s = Scenario::bundled("factory").unwrap();
    s.actions = vec![ActionSpec {
        name: "stop".into(),
        v: 0.0,
        w: 0.0,
    }];
    let mut env = env_for(s);
    env.reset(Some(0));
    env.step(0).unwrap();
    let m = &env.info().metrics;
    assert_eq!(m.get("collision.obstacle"), Some(&0.0));
    assert!(m.keys().all(|k| !k.starts_with("people.")), "{m:?}");
}

/// A 6 x 4 hall with the robot at (1, 2) and `count` random walkers anywhere, built without
/// validation (a struct edit), so counts validation would refuse reach the spawner too.
fn crowded_hall(count: u32) -> Env {
    let mut s = Scenario::from_ron_str(
        r#"(
        floor: (size: (6.0, 4.0), perimeter: Some(())),
        obstacles: [(shape: Box(center: (3.5, 2.0), size: (0.6, 1.2)), height: 1.0)],
        gates: [(posts: ((5.5, 3.0), (5.5, 1.0)), colour: (0.0, 1.0, 0.0))],
        robot: (start: Pose(position: (1.0, 2.0), heading_deg: 0.0)),
        sensors: (camera: (enabled: false)),
        observation: (image: false),
        people: (count: 1, start_clearance: 0.0),
    )"#,
        "crowded hall",
    )
    .unwrap();
    s.people.count = count;
    env_for(s)
}

/// No two bodies overlap: people apart from each other by the spawn gap, from the robot, and
/// clear of every solid (or waiting off the floor after a failed reset).
fn assert_apart(env: &mut Env) {
    let map = env.floor_map().clone();
    let robot = env.truth().pose.position();
    let r_robot = env.scenario().robot.footprint_radius;
    let ps = people(env);
    for (i, p, _) in &ps {
        let r = env.scenario().people.radius;
        let at = p.position();
        if map.contains_disc(at, r) {
            assert!(map.is_free(at, r), "person {i} at {at} overlaps a solid");
            assert!(
                (at - robot).norm() >= r_robot + r,
                "person {i} overlaps the robot"
            );
        }
        for (j, q, _) in &ps {
            if i < j {
                let d = (at - q.position()).norm();
                assert!(
                    d >= 2.0 * r + 0.1 - 1e-12,
                    "people {i} and {j} are {d} m apart"
                );
            }
        }
    }
}

#[test]
fn crowded_floors_spawn_people_apart_on_every_seed() {
    // 30 people on about 22 m^2: crowded (padded discs cover ~0.39 of it) but placeable.
    let mut env = crowded_hall(30);
    for seed in 0..20 {
        env.try_reset(Some(seed))
            .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        assert_eq!(people(&mut env).len(), 30);
        assert_apart(&mut env);
    }
}

#[test]
fn a_floor_too_crowded_to_spawn_fails_the_reset_naming_people_count() {
    let mut env = crowded_hall(200);
    let err = env.try_reset(Some(0)).map(|_| ()).unwrap_err();
    let EnvError::Reset(message) = &err else {
        panic!("expected a reset error, got {err:?}");
    };
    assert!(message.starts_with("people.count: only "), "{message}");
    assert!(message.contains("of 200 people fit"), "{message}");
    // The episode refuses to run, and the bodies that were placed do not overlap.
    assert_eq!(env.step(0).map(|_| ()).unwrap_err(), err);
    assert_apart(&mut env);
    // The plain reset reports it through `step` too, and a feasible count recovers.
    env.reset(Some(1));
    assert!(matches!(env.step(0).map(|_| ()), Err(EnvError::Reset(_))));
    let mut fine = crowded_hall(5);
    fine.try_reset(Some(0)).unwrap();
    fine.step(0).unwrap();
}

/// `reward.person_intrusion`: the same episode with and without the penalty differs by exactly
/// the penalty on the steps a person is within `reward.personal_space_m` of the robot's body
/// (surface to surface) and nowhere else; the people walk the same either way.
#[test]
fn the_personal_space_penalty_is_paid_exactly_while_a_person_is_close() {
    let mut base = factory_with("random_walk", 1);
    base.people.start_clearance = 0.0;
    base.robot.start = Start::Pose {
        position: (2.0, 2.0),
        heading_deg: 0.0,
    };
    base.people.spawn_regions = vec![shopfloor::core::scenario::Region {
        min: (1.0, 2.7),
        max: (3.5, 4.5),
    }];
    base.timing.max_steps = 300.into();
    let mut penalised = base.clone();
    penalised.reward.person_intrusion = -0.1;
    penalised.reward.personal_space_m = 1.0;
    let (mut a, mut b) = (env_for(base.clone()), env_for(penalised));
    a.reset(Some(4));
    b.reset(Some(4));
    let robot = base.robot.footprint_radius;
    let (mut close, mut far) = (0, 0);
    for _ in 0..300 {
        let (ra, done) = a
            .step(0)
            .map(|s| (s.reward, s.terminated || s.truncated))
            .unwrap();
        let rb = b.step(0).unwrap().reward;
        let person = people(&mut b)[0].1.position();
        assert_eq!(
            person,
            people(&mut a)[0].1.position(),
            "people walk the same"
        );
        let gap = (person - b.truth().pose.position()).norm() - base.people.radius - robot;
        let diff = rb - ra;
        if gap < 1.0 {
            assert!(
                (diff + 0.1).abs() < 1e-12,
                "gap {gap}: reward differs by {diff}"
            );
            close += 1;
        } else {
            assert_eq!(diff, 0.0, "gap {gap}: no penalty");
            far += 1;
        }
        if done {
            break;
        }
    }
    assert!(close > 5 && far > 5, "close {close}, far {far}");
}
