//! Authored people (`people.routes`, `people.regions`) through the Env API: every pedestrian
//! model walks a route's waypoints in order (once, in a loop, back and forth), groups walk
//! abreast and standing groups stand in a ring, routes are deterministic and leave the random
//! walkers' streams alone, and bad routes are validation errors naming the field.

#[path = "support/people_floor.rs"]
mod people_floor;

use shopfloor::core::people::Person;
use shopfloor::core::prelude::*;
use shopfloor::core::scenario::{PersonRoute, Region, RouteMode, Waypoint};

fn env_for(s: Scenario) -> Env {
    shopfloor::default_plugins().build(s).unwrap()
}

/// The shared open floor, walkers at 1 m/s.
fn open_floor(model: &str) -> Scenario {
    people_floor::open_floor("routes", model, (1.0, 1.0))
}

fn route(points: &[(f64, f64)], mode: RouteMode, group: u32) -> PersonRoute {
    PersonRoute {
        waypoints: points.iter().map(|&(x, y)| Waypoint::At(x, y)).collect(),
        mode,
        group,
        speed: None,
        pause_s: None,
        start_s: (0.0, 0.0),
        jitter_m: 0.0,
    }
}

/// Everyone's position, in person-index order.
fn positions(env: &mut Env) -> Vec<(f64, f64)> {
    let world = env.world_mut();
    let mut q = world.query::<(&Person, &Pose2)>();
    let mut v: Vec<_> = q.iter(world).map(|(p, x)| (p.index, (x.x, x.y))).collect();
    v.sort_by_key(|t| t.0);
    v.into_iter().map(|t| t.1).collect()
}

fn dist(a: (f64, f64), b: (f64, f64)) -> f64 {
    (a.0 - b.0).hypot(a.1 - b.1)
}

/// The waypoints person 0 comes within 0.4 m of, in order, over `ticks` (repeats collapsed).
fn visits(env: &mut Env, points: &[(f64, f64)], ticks: usize) -> Vec<usize> {
    let mut seen: Vec<usize> = Vec::new();
    for _ in 0..ticks {
        env.step(0).unwrap();
        let at = positions(env)[0];
        if let Some(k) = points.iter().position(|&p| dist(p, at) < 0.4)
            && seen.last() != Some(&k)
        {
            seen.push(k);
        }
    }
    seen
}

const TRIANGLE: [(f64, f64); 3] = [(5.0, 3.0), (14.0, 3.0), (10.0, 9.0)];

#[test]
fn every_model_walks_a_route_in_order_and_stands_at_the_end_of_a_once_route() {
    for model in ["random_walk", "worker", "social_force", "orca"] {
        let mut s = open_floor(model);
        s.people.routes = vec![route(&TRIANGLE, RouteMode::Once, 1)];
        let mut env = env_for(s);
        env.reset(Some(3));
        assert!(
            dist(positions(&mut env)[0], TRIANGLE[0]) < 1e-9,
            "{model} starts at waypoint 0"
        );
        assert_eq!(visits(&mut env, &TRIANGLE, 600), vec![0, 1, 2], "{model}");
        let end = positions(&mut env)[0];
        assert!(
            dist(end, TRIANGLE[2]) < 0.4,
            "{model} stands at the last waypoint: {end:?}"
        );
    }
}

#[test]
fn loop_and_back_and_forth_revisit_the_waypoints_in_their_orders() {
    for model in ["random_walk", "orca"] {
        let mut s = open_floor(model);
        s.people.routes = vec![route(&TRIANGLE, RouteMode::Loop, 1)];
        let mut env = env_for(s);
        env.reset(Some(1));
        let v = visits(&mut env, &TRIANGLE, 1500);
        assert!(v.len() >= 7, "{model}: {v:?}");
        assert!(
            v.windows(2).all(|w| w[1] == (w[0] + 1) % 3),
            "{model} loop: {v:?}"
        );

        let mut s = open_floor(model);
        s.people.routes = vec![route(&TRIANGLE, RouteMode::BackAndForth, 1)];
        let mut env = env_for(s);
        env.reset(Some(1));
        let v = visits(&mut env, &TRIANGLE, 1500);
        assert!(v.len() >= 7, "{model}: {v:?}");
        assert_eq!(&v[..7], &[0, 1, 2, 1, 0, 1, 2], "{model} back and forth");
    }
}

#[test]
fn a_group_walks_abreast_and_a_standing_group_stands_in_a_ring() {
    let mut s = open_floor("orca");
    s.people.routes = vec![
        route(&[(3.0, 6.0), (16.0, 6.0)], RouteMode::Once, 3),
        route(&[(10.0, 10.0)], RouteMode::Once, 4),
    ];
    let mut env = env_for(s);
    env.reset(Some(0));
    let start = positions(&mut env);
    assert_eq!(start.len(), 7);
    let spacing = 0.25 * 2.0 + 0.3;
    // Three lanes across the walking direction (+x), centred on the route.
    let mut ys: Vec<f64> = start[..3].iter().map(|p| p.1).collect();
    ys.sort_by(f64::total_cmp);
    for (y, want) in ys.iter().zip([6.0 - spacing, 6.0, 6.0 + spacing]) {
        assert!((y - want).abs() < 1e-9, "lanes {ys:?}");
    }
    for _ in 0..60 {
        env.step(0).unwrap();
    }
    let mid = positions(&mut env);
    let xs: Vec<f64> = mid[..3].iter().map(|p| p.0).collect();
    let spread =
        xs.iter().cloned().fold(f64::MIN, f64::max) - xs.iter().cloned().fold(f64::MAX, f64::min);
    assert!(xs.iter().all(|x| *x > 6.0), "the group walks on: {xs:?}");
    assert!(spread < 0.3, "members keep abreast: {xs:?}");
    // The standing group never moves and stands one spacing from its neighbours.
    for (a, b) in start[3..].iter().zip(&mid[3..]) {
        assert!(
            dist(*a, *b) < 1e-9,
            "a standing member moved: {a:?} -> {b:?}"
        );
    }
    let ring: Vec<_> = start[3..].to_vec();
    for k in 0..4 {
        let d = dist(ring[k], ring[(k + 1) % 4]);
        assert!((d - spacing).abs() < 1e-9, "neighbours {d} apart");
    }
}

fn trajectory(s: &Scenario, seed: u64, ticks: usize) -> Vec<Vec<(f64, f64)>> {
    let mut env = env_for(s.clone());
    env.reset(Some(seed));
    (0..ticks)
        .map(|_| {
            env.step(0).unwrap();
            positions(&mut env)
        })
        .collect()
}

#[test]
fn routes_are_deterministic_and_leave_the_random_walkers_alone() {
    let mut s = open_floor("random_walk");
    s.people.count = 2;
    s.people.spawn_regions = vec![Region {
        min: (1.0, 5.0),
        max: (8.0, 11.0),
    }];
    let plain = s.clone();
    s.people.regions.insert(
        "east".into(),
        Region {
            min: (12.0, 1.0),
            max: (18.0, 9.0),
        },
    );
    let mut walk = route(&[(13.0, 2.0)], RouteMode::Loop, 2);
    walk.waypoints.push(Waypoint::In("east".into()));
    walk.jitter_m = 0.4;
    walk.speed = Some((0.6, 1.4));
    walk.pause_s = Some((0.0, 1.5));
    s.people.routes = vec![walk];
    let a = trajectory(&s, 11, 400);
    assert_eq!(a, trajectory(&s, 11, 400), "same seed, same walk");
    assert_ne!(a, trajectory(&s, 12, 400), "another seed, another walk");
    // The random walkers (indices 0 and 1) walk as they do without the route.
    let without = trajectory(&plain, 11, 400);
    for (with, without) in a.iter().zip(&without) {
        assert_eq!(
            &with[..2],
            &without[..],
            "a random walker moved differently"
        );
    }
    // The route's people stay in their half and keep apart.
    for tick in &a {
        assert!(tick[2].0 > 11.5 && tick[3].0 > 11.5, "{tick:?}");
        assert!(dist(tick[2], tick[3]) > 0.45, "{tick:?}");
    }
}

fn issues(s: &Scenario) -> Vec<(String, String)> {
    shopfloor::core::scenario::validate(s)
        .into_iter()
        .map(|i| (i.field, i.message))
        .collect()
}

fn has(issues: &[(String, String)], field: &str, text: &str) -> bool {
    issues.iter().any(|(f, m)| f == field && m.contains(text))
}

#[test]
fn bad_routes_are_errors_that_name_the_field() {
    let mut s = open_floor("random_walk");
    // A closed room the robot's way does not need.
    let corners = [(13.0, 4.0), (17.0, 4.0), (17.0, 8.0), (13.0, 8.0)];
    s.walls = (0..4)
        .map(|k| shopfloor::core::scenario::Wall {
            from: corners[k],
            to: corners[(k + 1) % 4],
            thickness: 0.2,
            height: 2.0,
            colour: shopfloor::core::scenario::Rgb(0.5, 0.5, 0.5),
        })
        .collect();
    s.people.routes = vec![route(&[(5.0, 6.0), (15.0, 6.0)], RouteMode::Once, 1)];
    let i = issues(&s);
    assert!(
        has(&i, "people.routes[0].waypoints[1]", "no walkable way"),
        "{i:?}"
    );

    let mut s = open_floor("random_walk");
    s.people.routes = vec![
        route(&[(5.0, 6.0), (15.0, 6.0)], RouteMode::Once, 6),
        route(&[(5.2, 6.0)], RouteMode::Once, 1),
        route(&[(1.7, 1.5)], RouteMode::Once, 1),
        route(&[(25.0, 1.0)], RouteMode::Once, 1),
    ];
    s.people.routes[1]
        .waypoints
        .push(Waypoint::In("nowhere".into()));
    let i = issues(&s);
    assert!(has(&i, "people.routes[0].group", "allowed [1, 5]"), "{i:?}");
    assert!(
        has(
            &i,
            "people.routes[1].waypoints[1]",
            "no region named `nowhere`"
        ),
        "{i:?}"
    );

    let mut s = open_floor("random_walk");
    s.people.routes = vec![
        route(&[(5.0, 6.0), (15.0, 6.0)], RouteMode::Once, 1),
        route(&[(5.2, 6.0)], RouteMode::Once, 1),
        route(&[(1.7, 1.5)], RouteMode::Once, 1),
        route(&[(25.0, 1.0)], RouteMode::Once, 1),
    ];
    let i = issues(&s);
    assert!(
        has(&i, "people.routes[3].waypoints[0]", "not free"),
        "{i:?}"
    );
    s.people.routes.pop();
    let i = issues(&s);
    assert!(
        has(&i, "people.routes[1]", "on person 0 of people.routes[0]"),
        "{i:?}"
    );
    assert!(
        has(&i, "people.routes[2]", "where the robot may start"),
        "{i:?}"
    );

    let mut s = open_floor("random_walk");
    let mut r = route(&[(5.0, 6.0), (15.0, 6.0)], RouteMode::Once, 1);
    r.speed = Some((2.0, 1.0));
    r.jitter_m = -1.0;
    s.people.routes = vec![r];
    let i = issues(&s);
    assert!(has(&i, "people.routes[0].speed", "reversed"), "{i:?}");
    assert!(
        has(&i, "people.routes[0].jitter_m", "out of range"),
        "{i:?}"
    );
}

#[test]
fn a_typo_in_a_route_names_the_file_line_and_column() {
    let text = r#"(
    name: "t",
    floor: (size: (10.0, 10.0)),
    gates: [(name: "g", posts: ((9.0, 6.0), (9.0, 4.0)), colour: (0.1, 0.7, 0.2))],
    people: (routes: [(waypionts: [At(1.0, 1.0)])]),
)"#;
    let e = Scenario::from_ron_str(text, "typo.ron")
        .unwrap_err()
        .to_string();
    assert!(e.contains("typo.ron:5:"), "{e}");
    assert!(e.contains("waypionts"), "{e}");
}

#[test]
fn scenarios_without_routes_serialise_as_before() {
    let s = Scenario::bundled("factory_people").unwrap();
    let ron = s.to_ron();
    assert!(
        !ron.contains("routes:") && !ron.contains(" regions:"),
        "{ron}"
    );
    let mut with = s.clone();
    with.people.routes = vec![route(&[(10.0, 7.0)], RouteMode::Once, 1)];
    assert_ne!(with.content_hash(), s.content_hash());
    let back = Scenario::from_ron_str(&with.to_ron(), "round trip").unwrap();
    assert_eq!(back.people.routes, with.people.routes);
}
