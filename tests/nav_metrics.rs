//! The navigation metric suite on hand-built trajectories with known values (the accumulator
//! fed directly) and through real environments (a fixed-action corridor, the scripted
//! follower on the bundled scenarios, the switch and the scenario section).

use shopfloor::core::components::{EpisodeMetrics, Pose2};
use shopfloor::core::episode::run_episode;
use shopfloor::core::floor_map::FloorMap;
use shopfloor::core::geometry::Vec2;
use shopfloor::core::nav_metrics::{NavAccumulator, NavEnd, NavStep, PersonState, ReferenceRoute};
use shopfloor::core::policy::ScriptedPolicy;
use shopfloor::core::prelude::*;
use shopfloor::core::scenario::{MetricsConfig, overrides::apply_ron_overrides};

const DT: f64 = 0.1;
const R: f64 = 0.3;

fn pose(x: f64, y: f64, theta: f64) -> Pose2 {
    Pose2 { x, y, theta }
}

/// Feeds `poses` (the first is the start) with `people(k)` around the robot at step `k`, a
/// fixed clearance and route distances `route(k)`, and returns the metrics.
fn run(
    poses: &[Pose2],
    people: Option<&dyn Fn(usize) -> Vec<PersonState>>,
    route: &dyn Fn(usize) -> (usize, f64),
    end: NavEnd,
) -> EpisodeMetrics {
    let config = MetricsConfig::default();
    let n = people.map(|f| f(1).len());
    let mut acc = NavAccumulator::new(&config, poses[0], route(0).1, DT, R, n);
    for k in 1..poses.len() {
        let crowd = people.map(|f| f(k)).unwrap_or_default();
        let (due_gate, route_distance) = route(k);
        let velocity = (poses[k].position() - poses[k - 1].position()) / DT;
        acc.step(&NavStep {
            pose: poses[k],
            velocity,
            clearance: 1.0 + k as f64,
            due_gate,
            route_distance,
            people: &crowd,
        });
    }
    let mut m = EpisodeMetrics::default();
    acc.write(&end, &mut m);
    m
}

fn get(m: &EpisodeMetrics, name: &str) -> f64 {
    *m.values
        .get(name)
        .unwrap_or_else(|| panic!("{name} missing from {:?}", m.values.keys()))
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

fn failure(time_s: f64, path_length: f64) -> NavEnd {
    NavEnd {
        success: false,
        time_s,
        path_length,
        route_length: None,
    }
}

#[test]
fn a_straight_line_at_constant_speed_has_no_acceleration_or_jerk() {
    // 0.5 m/s along +x for 40 steps; the route is 16 m and the path 20 m (p = 40 * 0.05 = 2 m
    // of driving here, the lengths are what the episode end reports).
    let poses: Vec<Pose2> = (0..=40)
        .map(|k| pose(1.0 + 0.05 * k as f64, 2.0, 0.0))
        .collect();
    let end = NavEnd {
        success: true,
        time_s: 4.0,
        path_length: 20.0,
        route_length: Some(16.0),
    };
    let m = run(&poses, None, &|k| (0, 10.0 - 0.05 * k as f64), end);
    assert!(close(get(&m, "nav.linear_velocity_mean"), 0.5));
    assert!(close(get(&m, "nav.linear_velocity_max"), 0.5));
    for q in [
        "linear_accel",
        "linear_jerk",
        "angular_velocity",
        "angular_accel",
        "angular_jerk",
    ] {
        assert!(get(&m, &format!("nav.{q}_max")).abs() < 1e-9, "{q}");
        assert!(get(&m, &format!("nav.{q}_mean")).abs() < 1e-9, "{q}");
    }
    assert_eq!(get(&m, "nav.spl"), 0.8, "SPL = l / p");
    assert_eq!(get(&m, "nav.route_length"), 16.0);
    assert_eq!(get(&m, "nav.time_to_goal_s"), 4.0);
    assert_eq!(get(&m, "nav.stalled_time_s"), 0.0);
    assert_eq!(get(&m, "nav.failure_to_progress"), 0.0);
    // Clearances 2, 3, ..., 41 at steps 1..40.
    assert_eq!(get(&m, "nav.min_clearance"), 2.0);
    assert!(close(get(&m, "nav.mean_clearance"), 21.5));
    assert!(
        !m.values.keys().any(|k| k.starts_with("people.")),
        "no people, no people metrics"
    );
}

#[test]
fn constant_acceleration_has_constant_accel_and_no_jerk_and_turning_is_angular() {
    // x = a t^2 / 2 with a = 0.4 m/s^2 along the heading.
    let a = 0.4;
    let poses: Vec<Pose2> = (0..=20)
        .map(|k| {
            let t = k as f64 * DT;
            pose(0.5 * a * t * t, 0.0, 0.0)
        })
        .collect();
    let m = run(&poses, None, &|_| (0, 1.0), failure(2.0, 0.8));
    assert!(close(get(&m, "nav.linear_accel_mean"), a));
    assert!(close(get(&m, "nav.linear_accel_max"), a));
    assert!(get(&m, "nav.linear_jerk_max") < 1e-9);
    // v_k = a (t_k + t_{k-1}) / 2: the largest is at the last step.
    assert!(close(
        get(&m, "nav.linear_velocity_max"),
        a * (2.0 + 1.9) / 2.0
    ));
    assert_eq!(get(&m, "nav.spl"), 0.0, "a failure has SPL 0");
    assert!(!m.values.contains_key("nav.time_to_goal_s"));

    // Turning in place at 0.5 rad/s for 30 steps: angular velocity 0.5, stalled throughout.
    let poses: Vec<Pose2> = (0..=30)
        .map(|k| {
            pose(
                2.0,
                2.0,
                shopfloor::core::geometry::wrap_angle(0.05 * k as f64),
            )
        })
        .collect();
    let m = run(&poses, None, &|_| (0, 1.0), failure(3.0, 0.0));
    assert!(close(get(&m, "nav.angular_velocity_mean"), 0.5));
    assert!(get(&m, "nav.angular_accel_max") < 1e-9);
    assert!(close(get(&m, "nav.stalled_time_s"), 3.0));
}

#[test]
fn a_three_second_stop_is_three_seconds_stalled_and_five_fail_to_progress() {
    // Drive 1 s, stop `stop` steps, drive 1 s; the route distance follows the robot.
    let trip = |stop: usize| -> Vec<Pose2> {
        let mut x = 0.0;
        let mut poses = vec![pose(x, 1.0, 0.0)];
        for k in 0..(20 + stop) {
            if !(10..10 + stop).contains(&k) {
                x += 0.05;
            }
            poses.push(pose(x, 1.0, 0.0));
        }
        poses
    };
    let poses = trip(30);
    let xs: Vec<f64> = poses.iter().map(|p| p.x).collect();
    let m = run(&poses, None, &|k| (0, 10.0 - xs[k]), failure(5.0, 1.0));
    assert!(close(get(&m, "nav.stalled_time_s"), 3.0));
    assert_eq!(get(&m, "nav.failure_to_progress"), 0.0, "3 s < 5 s");
    // Decelerating from 0.5 m/s to 0 in one step: 5 m/s^2, and back.
    assert!(close(get(&m, "nav.linear_accel_max"), 5.0));

    let poses = trip(60);
    let xs: Vec<f64> = poses.iter().map(|p| p.x).collect();
    let m = run(&poses, None, &|k| (0, 10.0 - xs[k]), failure(8.0, 1.0));
    assert!(close(get(&m, "nav.stalled_time_s"), 6.0));
    assert_eq!(get(&m, "nav.failure_to_progress"), 1.0, "6 s > 5 s");
}

fn person(index: usize, x: f64, y: f64, vx: f64) -> PersonState {
    PersonState {
        index,
        position: Vec2::new(x, y),
        velocity: Vec2::new(vx, 0.0),
        radius: 0.25,
    }
}

#[test]
fn proxemic_shares_count_the_nearest_persons_zone() {
    // A standing robot at the origin for N = 20 steps; a person's centre at gap + 0.55 (radii
    // 0.3 + 0.25): gap 0.4 m for steps 1..=5, 1.0 m for 6..=12, 2.0 m for 13..=16, 5 m after.
    let poses = vec![pose(0.0, 0.0, 0.0); 21];
    let gap = |k: usize| match k {
        1..=5 => 0.4,
        6..=12 => 1.0,
        13..=16 => 2.0,
        _ => 5.0,
    };
    let crowd = move |k: usize| {
        vec![
            person(0, gap(k) + 0.55, 0.0, 0.0),
            person(1, 20.0, 0.0, 0.0),
        ]
    };
    let m = run(&poses, Some(&crowd), &|_| (0, 1.0), failure(2.0, 0.0));
    assert!(close(get(&m, "people.intimate_share"), 5.0 / 20.0));
    assert!(close(get(&m, "people.personal_share"), 7.0 / 20.0));
    assert!(close(get(&m, "people.social_share"), 4.0 / 20.0));
    assert!(close(get(&m, "people.space_compliance"), 5.0 / 20.0));
    // Entered both zones at step 1, standing and standing: ties go to the person.
    assert_eq!(get(&m, "people.intimate_intrusions.person_into_robot"), 1.0);
    assert_eq!(get(&m, "people.personal_intrusions.person_into_robot"), 1.0);
    assert_eq!(get(&m, "people.intimate_intrusions.robot_into_person"), 0.0);
}

#[test]
fn intrusions_are_split_by_who_moved_in() {
    // The robot drives 2.8 m at 0.5 m/s toward a standing person with a 3 m gap, through
    // personal space into intimate space (gap 0.2 m at the end): two robot intrusions.
    let poses: Vec<Pose2> = (0..=56).map(|k| pose(0.05 * k as f64, 0.0, 0.0)).collect();
    let standing = |_: usize| vec![person(0, 3.0 + 0.55, 0.0, 0.0)];
    let m = run(&poses, Some(&standing), &|_| (0, 1.0), failure(5.0, 2.5));
    assert_eq!(get(&m, "people.personal_intrusions.robot_into_person"), 1.0);
    assert_eq!(get(&m, "people.intimate_intrusions.robot_into_person"), 1.0);
    assert_eq!(get(&m, "people.personal_intrusions.person_into_robot"), 0.0);

    // A person walking at 1 m/s into a robot creeping at 0.1 m/s: the person intrudes into
    // both zones. The robot backs off out of personal space while the person stands, then
    // drives back in at 0.5 m/s: the robot intrudes into both.
    let mut poses = vec![pose(0.0, 0.0, 0.0)];
    let mut crowd = vec![vec![]];
    let mut px = 4.0;
    for k in 1..=60 {
        let last = poses[k - 1].x;
        let (rx, vx) = match k {
            1..=30 => (last + 0.01, -1.0),
            31..=37 => (last - 0.2, 0.0),
            _ => (last + 0.05, 0.0),
        };
        px += vx * DT;
        poses.push(pose(rx, 0.0, 0.0));
        crowd.push(vec![person(0, px, 0.0, vx)]);
    }
    let crowd_at = move |k: usize| crowd[k].clone();
    let m = run(&poses, Some(&crowd_at), &|_| (0, 1.0), failure(6.0, 4.0));
    for zone in ["intimate", "personal"] {
        for who in ["robot_into_person", "person_into_robot"] {
            assert_eq!(
                get(&m, &format!("people.{zone}_intrusions.{who}")),
                1.0,
                "{zone} {who}"
            );
        }
    }
}

/// An open 10 x 4 m hall with a perimeter, the robot at (3, 2) heading +x, and `gates` posts.
fn hall(gates: &str, extra: &str) -> Scenario {
    Scenario::from_ron_str(
        &format!(
            r#"(floor: (size: (10.0, 4.0), perimeter: Some((thickness: 0.3))),
                gates: [{gates}],
                robot: (start: Pose(position: (3.0, 2.0), heading_deg: 0.0)),
                {extra})"#
        ),
        "test",
    )
    .unwrap()
}

#[test]
fn the_reference_route_is_the_shortest_through_the_gates() {
    let s = hall(
        "(posts: ((4.0, 3.0), (4.0, 1.0)), colour: (0.0, 1.0, 0.0)),
         (posts: ((8.0, 3.0), (8.0, 1.0)), colour: (1.0, 1.0, 1.0))",
        "",
    );
    let map = FloorMap::from_scenario(&s);
    let route = ReferenceRoute::new(&map, &s);
    // 3 m to the first midpoint, then 4 m from it to the second (straight segments).
    let l = route.length_from(Vec2::new(1.0, 2.0)).unwrap();
    assert!(close(l, 7.0), "{l}");
    // From 0.5 m off the axis the route crosses the gates off-centre: shorter than through the
    // midpoints (3.041 + 4 m), not shorter than the straight 7 m.
    let l = route.length_from(Vec2::new(1.0, 2.5)).unwrap();
    assert!((7.0..7.03).contains(&l), "{l}");
    // Route distances on the 0.1 m grid: within a cell diagonal of the straight distances.
    let d = route.distance_to_gate(0, Vec2::new(1.0, 2.0));
    assert!((d - 3.0).abs() < 0.15, "{d}");
    let d = route.distance_to_gate(1, Vec2::new(4.5, 2.0));
    assert!((d - 3.5).abs() < 0.15, "{d}");
    assert_eq!(
        route.distance_to_gate(2, Vec2::new(4.5, 2.0)),
        0.0,
        "past the last gate"
    );
}

fn forward_env(s: Scenario) -> Env {
    let mut b = SimBuilder::new(s);
    b.add_plugin(TruthObservationPlugin);
    b.build().unwrap()
}

#[test]
fn a_corridor_drive_has_its_wall_clearance_and_a_timeout_has_no_time_to_goal() {
    // 20 steps forward from (3, 2) along y = 2 in a 4 m wide hall, far from the gate at x = 9:
    // the nearest solids are the perimeter walls' inner faces at y = 0 and y = 4.
    let mut s = hall(
        "(posts: ((9.0, 3.0), (9.0, 1.0)), colour: (0.0, 1.0, 0.0))",
        "",
    );
    s.timing.max_steps = 20.into();
    let mut env = forward_env(s);
    env.reset(Some(1));
    while !env.is_done() {
        env.step(0).unwrap();
    }
    let m = &env.info().metrics;
    let r = env.scenario().robot.footprint_radius;
    assert!(close(m["nav.min_clearance"], 2.0 - r), "{m:?}");
    assert!(close(m["nav.mean_clearance"], 2.0 - r));
    assert_eq!(m["nav.spl"], 0.0);
    assert!(!m.contains_key("nav.time_to_goal_s"));
    assert!(m["nav.angular_velocity_max"] < 1e-9, "straight ahead");
    assert!(m["nav.linear_velocity_max"] <= env.scenario().robot.max_speed + 1e-9);
}

#[test]
fn scripted_successes_have_spl_and_split_intrusions_add_up() {
    for name in ["factory", "factory_people"] {
        let mut env = forward_env(Scenario::bundled(name).unwrap());
        let mut policy = ScriptedPolicy::default();
        for seed in 0..3 {
            let r = run_episode(&mut env, &mut policy, seed, 0, false, &mut ()).unwrap();
            let m = &r.metrics;
            if r.success() {
                let spl = m["nav.spl"];
                assert!(spl > 0.5 && spl <= 1.0, "{name} {seed}: {spl}");
                assert!(close(
                    spl,
                    m["nav.route_length"] / r.path_length.max(m["nav.route_length"])
                ));
                assert!(close(m["nav.time_to_goal_s"], r.steps as f64 * 0.1));
                assert_eq!(m["nav.failure_to_progress"], 0.0);
            }
            if name == "factory_people" {
                for zone in ["intimate", "personal"] {
                    let z = format!("people.{zone}_intrusions");
                    let split =
                        m[&format!("{z}.robot_into_person")] + m[&format!("{z}.person_into_robot")];
                    assert_eq!(split, m[&z], "{seed} {zone}");
                }
                let shares = m["people.intimate_share"] + m["people.personal_share"];
                assert!(close(
                    shares * r.steps as f64 * 0.1,
                    m["people.personal_time_s"]
                ));
            }
        }
    }
}

#[test]
fn the_switch_turns_the_suite_off_and_leaves_every_other_metric_alone() {
    let on = Scenario::bundled("factory_people").unwrap();
    let off = apply_ron_overrides(&on, &[("metrics.nav".into(), "false".into())]).unwrap();
    assert!(!off.metrics.nav);
    let run_one = |s: Scenario| {
        let mut env = forward_env(s);
        let mut policy = ScriptedPolicy::default();
        run_episode(&mut env, &mut policy, 4, 0, false, &mut ()).unwrap()
    };
    let (a, b) = (run_one(on), run_one(off));
    assert!(!b.metrics.keys().any(|k| k.starts_with("nav.")));
    assert!(a.metrics.keys().any(|k| k.starts_with("nav.")));
    for (k, v) in &b.metrics {
        assert_eq!(a.metrics.get(k), Some(v), "{k}");
    }
    assert_eq!(
        (a.steps, a.path_length, a.reward),
        (b.steps, b.path_length, b.reward)
    );
}

#[test]
fn the_section_keeps_hashes_and_checks_its_numbers() {
    let plain = hall(
        "(posts: ((9.0, 3.0), (9.0, 1.0)), colour: (0.0, 1.0, 0.0))",
        "",
    );
    let defaults = hall(
        "(posts: ((9.0, 3.0), (9.0, 1.0)), colour: (0.0, 1.0, 0.0))",
        "metrics: (nav: true, progress_window_s: 5.0)",
    );
    assert_eq!(plain.content_hash(), defaults.content_hash());
    assert!(!plain.to_ron().contains("metrics"));
    let off = hall(
        "(posts: ((9.0, 3.0), (9.0, 1.0)), colour: (0.0, 1.0, 0.0))",
        "metrics: (nav: false)",
    );
    assert_ne!(plain.content_hash(), off.content_hash());
    let bad = Scenario::from_ron_str(
        r#"(floor: (size: (10.0, 4.0)), gates: [(posts: ((9.0, 3.0), (9.0, 1.0)), colour: (0.0, 1.0, 0.0))],
            metrics: (stall_speed: -1.0, progress_window_s: 0.0))"#,
        "bad.ron",
    )
    .unwrap_err()
    .to_string();
    assert!(
        bad.contains("metrics.stall_speed: -1 is out of range: allowed [0, 100]"),
        "{bad}"
    );
    assert!(bad.contains("metrics.progress_window_s"), "{bad}");
}
