//! The bundled crowd-navigation suite (`scenarios/benchmark/`, docs/benchmark.md): every
//! scenario is valid, the scripted follower solves its empty version, and its people do what
//! its docs say (a geometric check per scenario); `experiments/benchmark.ron` covers every
//! scenario with the same eleven arms.

use std::path::{Path, PathBuf};

use shopfloor::core::episode::run_episode;
use shopfloor::core::policy::ScriptedPolicy;
use shopfloor::core::prelude::*;
use shopfloor::core::scenario::{PersonRoute, RouteMode, Waypoint};
use shopfloor_eval::{BuiltinPolicies, load_experiment};

const SUITE: [&str; 14] = [
    "bottleneck",
    "circle_crossing",
    "doorway",
    "group_crossing",
    "head_on_corridor",
    "merging_flows",
    "overtaking",
    "parallel_traffic",
    "perpendicular_traffic",
    "rack_aisle",
    "shift_change",
    "square_crossing",
    "station_workers",
    "t_intersection",
];

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/benchmark")
}

fn load(name: &str) -> Scenario {
    let path = dir().join(format!("{name}.ron"));
    Scenario::from_path(&path).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn at(w: &Waypoint) -> (f64, f64) {
    match w {
        Waypoint::At(x, y) => (*x, *y),
        Waypoint::In(r) => panic!("region waypoint {r} where a point was expected"),
    }
}

fn ends(r: &PersonRoute) -> ((f64, f64), (f64, f64)) {
    (at(&r.waypoints[0]), at(r.waypoints.last().unwrap()))
}

#[test]
fn the_suite_folder_holds_exactly_the_documented_scenarios() {
    let mut found: Vec<String> = std::fs::read_dir(dir())
        .unwrap()
        .filter_map(|e| {
            let n = e.unwrap().file_name().to_string_lossy().into_owned();
            n.strip_suffix(".ron").map(str::to_string)
        })
        .collect();
    found.sort();
    assert_eq!(found, SUITE);
    let docs =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/benchmark.md"))
            .unwrap();
    for name in SUITE {
        assert!(
            docs.contains(&format!("### `{name}`")),
            "docs/benchmark.md lacks {name}"
        );
    }
}

#[test]
fn every_suite_scenario_is_valid_and_the_follower_solves_it_without_people() {
    for name in SUITE {
        let s = load(name);
        let issues = shopfloor::core::scenario::validate(&s);
        assert!(issues.is_empty(), "{name}: {issues:?}");
        assert!(s.people.total() >= 2, "{name} has people");
        let mut empty = s.clone();
        empty.people.routes.clear();
        empty.people.count = 0;
        empty.sensors.camera.enabled = false;
        let mut env = shopfloor::default_plugins().build(empty).unwrap();
        for seed in 0..3 {
            let r = run_episode(
                &mut env,
                &mut ScriptedPolicy::default(),
                seed,
                0,
                false,
                &mut (),
            )
            .unwrap();
            assert!(r.success(), "{name} seed {seed}: {:?}", r.outcome);
        }
    }
}

#[test]
fn circle_crossing_goals_are_antipodal_on_a_4_m_circle() {
    let s = load("circle_crossing");
    assert_eq!(s.people.routes.len(), 5);
    for r in &s.people.routes {
        let (a, b) = ends(r);
        assert!(((a.0 + b.0) / 2.0 - 6.0).abs() < 1e-3 && ((a.1 + b.1) / 2.0 - 6.0).abs() < 1e-3);
        assert!(((a.0 - 6.0).hypot(a.1 - 6.0) - 4.0).abs() < 1e-3);
    }
}

#[test]
fn square_crossing_people_cross_between_the_two_sides() {
    let s = load("square_crossing");
    let sides: Vec<(String, String)> = s
        .people
        .routes
        .iter()
        .map(|r| match (&r.waypoints[0], &r.waypoints[1]) {
            (Waypoint::In(a), Waypoint::In(b)) => (a.clone(), b.clone()),
            w => panic!("{w:?}"),
        })
        .collect();
    assert_eq!(
        sides
            .iter()
            .filter(|(a, b)| a == "west" && b == "east")
            .count(),
        3
    );
    assert_eq!(
        sides
            .iter()
            .filter(|(a, b)| a == "east" && b == "west")
            .count(),
        3
    );
    let (west, east) = (&s.people.regions["west"], &s.people.regions["east"]);
    assert!(
        west.max.0 < 6.0 && east.min.0 > 6.0,
        "the regions lie on either side of x = 6"
    );
}

#[test]
fn traffic_runs_parallel_and_perpendicular_to_the_robot() {
    // Parallel: the robot drives along +x; people walk along x, back and forth, some against it.
    let s = load("parallel_traffic");
    for r in &s.people.routes {
        let (a, b) = ends(r);
        assert!(
            (a.1 - b.1).abs() < 1e-9 && (a.0 - b.0).abs() > 10.0,
            "{a:?} {b:?}"
        );
        assert_eq!(r.mode, RouteMode::BackAndForth);
    }
    // Perpendicular: people walk along y, across the robot's line y = 6.
    let s = load("perpendicular_traffic");
    for r in &s.people.routes {
        let (a, b) = ends(r);
        assert!(
            (a.0 - b.0).abs() < 1e-9 && (a.1 - 6.0) * (b.1 - 6.0) < 0.0,
            "{a:?} {b:?}"
        );
    }
}

#[test]
fn corridor_people_come_head_on_or_walk_ahead_slower_than_the_robot() {
    let s = load("head_on_corridor");
    for r in &s.people.routes {
        let (a, b) = ends(r);
        assert!(
            a.0 > 12.0 && b.0 < 2.0,
            "walks toward the robot's start: {a:?} -> {b:?}"
        );
    }
    let s = load("overtaking");
    let robot_speed = s.actions.iter().map(|a| a.v).fold(0.0, f64::max);
    for r in &s.people.routes {
        let (a, b) = ends(r);
        assert!(
            a.0 > 3.0 && b.0 > 17.0,
            "ahead of the robot, past the gate: {a:?} -> {b:?}"
        );
        assert!(r.speed.unwrap().1 < robot_speed, "slower than the robot");
    }
}

/// Whether the route's polyline passes within `r` of `p`.
fn passes(route: &PersonRoute, p: (f64, f64), r: f64) -> bool {
    route.waypoints.windows(2).any(|w| {
        let (a, b) = (at(&w[0]), at(&w[1]));
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let t = (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
        (a.0 + t * dx - p.0).hypot(a.1 + t * dy - p.1) <= r
    })
}

#[test]
fn doorway_bottleneck_and_shift_change_people_pass_the_opening() {
    for (name, opening) in [
        ("doorway", (6.0, 6.0)),
        ("bottleneck", (8.0, 3.5)),
        ("shift_change", (10.0, 9.0)),
    ] {
        let s = load(name);
        for (i, r) in s.people.routes.iter().enumerate() {
            assert!(
                passes(r, opening, 0.05),
                "{name} route {i} misses the opening"
            );
        }
        // One after another: start delays differ.
        let mut starts: Vec<f64> = s.people.routes.iter().map(|r| r.start_s.0).collect();
        starts.dedup();
        assert!(starts.len() == s.people.routes.len(), "{name}: {starts:?}");
    }
}

#[test]
fn t_intersection_group_crossing_and_merging_are_what_they_say() {
    let s = load("t_intersection");
    // One person turns from the main corridor (y > 5) into the stem (x 7..10, y < 5).
    assert!(s.people.routes.iter().any(|r| {
        let (a, b) = ends(r);
        a.1 > 5.0 && b.1 < 5.0 && (7.0..10.0).contains(&b.0)
    }));
    let s = load("group_crossing");
    let groups: Vec<(u32, usize)> = s
        .people
        .routes
        .iter()
        .map(|r| (r.group, r.waypoints.len()))
        .collect();
    assert_eq!(
        groups,
        vec![(3, 2), (2, 2), (3, 1)],
        "two walking groups and a standing one"
    );
    for r in &s.people.routes[..2] {
        let (a, b) = ends(r);
        assert!(
            (a.1 - 5.0) * (b.1 - 5.0) < 0.0,
            "crosses the robot's line y = 5"
        );
    }
    let s = load("merging_flows");
    let (mut north, mut south) = (0, 0);
    for r in &s.people.routes {
        assert!(
            passes(r, (10.0, 5.0), 0.05),
            "every flow meets at the merge"
        );
        if at(&r.waypoints[0]).1 > 5.0 {
            north += 1;
        } else {
            south += 1;
        }
    }
    assert!(north >= 3 && south >= 3, "{north} {south}");
}

#[test]
fn rack_aisle_pickers_pause_in_the_aisle_and_station_workers_walk_between_stations() {
    let s = load("rack_aisle");
    for r in &s.people.routes[..2] {
        assert!(r.waypoints.iter().all(|w| {
            let (x, y) = at(w);
            (2.0..16.0).contains(&x) && (1.7..4.3).contains(&y)
        }));
        assert!(r.pause_s.unwrap().0 >= 2.0);
    }
    let s = load("station_workers");
    let map = shopfloor::core::floor_map::FloorMap::from_scenario(&s);
    for r in &s.people.routes {
        assert!(r.mode != RouteMode::Once && r.pause_s.unwrap().1 > 0.0);
    }
    // The first two workers walk from station 1's side to station 2's.
    for r in &s.people.routes[..2] {
        let (a, b) = ends(r);
        let near = |p: (f64, f64), g: usize| {
            let m = map.gates[g].mid;
            (p.0 - m.x).hypot(p.1 - m.y) < 2.0
        };
        assert!(near(a, 0) && near(b, 1), "{a:?} -> {b:?}");
    }
}

#[test]
fn the_benchmark_experiment_runs_every_scenario_with_the_same_eleven_arms() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/benchmark.ron");
    let prepared = load_experiment(&path, &shopfloor::default_plugins(), &BuiltinPolicies).unwrap();
    let plan = &prepared.plan;
    assert_eq!(plan.group_baseline.as_deref(), Some("orca_perceived"));
    assert_eq!(plan.arms.len(), SUITE.len() * 11);
    for name in SUITE {
        let labels: Vec<&str> = plan
            .arms
            .iter()
            .filter_map(|a| a.name.strip_prefix(&format!("{name}.")))
            .collect();
        assert_eq!(
            labels,
            [
                "goal",
                "scripted",
                "orca",
                "orca_perceived",
                "dwa",
                "dwa_perceived",
                "social_force",
                "general",
                "general_brake",
                "general_full",
                "people_policy"
            ],
            "{name}"
        );
    }
    assert!(plan.arms.iter().all(|a| a.seeds.len() == 30));
}
