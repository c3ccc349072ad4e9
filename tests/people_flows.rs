//! Flows (`people.flows`) through the Env API: people enter in the source region at the flow's
//! rate, walk to the sink and leave the floor there, never more than `cap` at once, under
//! every pedestrian model; flows are deterministic per (scenario, seed), a reset takes
//! everyone off, adding a flow leaves the other people's streams alone, parked people are
//! invisible to the Env's truth and the camera, and bad flows are validation errors naming
//! the field.

#[path = "support/people_floor.rs"]
mod people_floor;

use std::collections::BTreeSet;

use shopfloor::core::people::flows::{FlowMember, Parked};
use shopfloor::core::people::{Person, Walk};
use shopfloor::core::prelude::*;
use shopfloor::core::scenario::{PersonFlow, Region, Waypoint};

/// The shared open floor, walkers at 1.0-1.2 m/s, with a source on the west side and a sink
/// on the east.
fn open_floor(model: &str) -> Scenario {
    let mut s = people_floor::open_floor("flows", model, (1.0, 1.2));
    s.people
        .regions
        .insert("west".into(), region((2.0, 5.0), (4.0, 8.0)));
    s.people
        .regions
        .insert("east".into(), region((16.0, 4.0), (18.0, 7.0)));
    s.people.flows = vec![flow(30.0, 4)];
    s
}

fn region(min: (f64, f64), max: (f64, f64)) -> Region {
    Region { min, max }
}

fn flow(per_minute: f64, cap: u32) -> PersonFlow {
    PersonFlow {
        from: "west".into(),
        to: "east".into(),
        via: vec![Waypoint::At(10.0, 9.0)],
        per_minute,
        cap,
        start_s: 0.0,
        limit: None,
        speed: None,
        pause_s: (0.0, 0.0),
        group: 1,
        initial: 0,
    }
}

fn env_for(s: Scenario) -> Env {
    shopfloor::default_plugins().build(s).unwrap()
}

/// Who is on the floor: a person's index and, for a flow's person, its arrival's number.
type Who = (usize, Option<u32>);

/// Everyone on the floor, in person-index order, and where.
fn on_floor(env: &mut Env) -> Vec<(Who, (f64, f64))> {
    let world = env.world_mut();
    let mut q = world.query::<(&Person, &Pose2, &Walk)>();
    let mut v: Vec<_> = q
        .iter(world)
        .map(|(p, x, w)| {
            let arrival = w.route.as_ref().and_then(|r| r.flow).map(|f| f.1);
            ((p.index, arrival), (x.x, x.y))
        })
        .collect();
    v.sort_by_key(|t| t.0.0);
    v
}

/// How many of the flows' pooled people are on the floor, and how many are parked.
fn pool(env: &mut Env) -> (usize, usize) {
    let world = env.world_mut();
    let present = world
        .query_filtered::<(), (
            bevy_ecs::query::With<FlowMember>,
            bevy_ecs::query::With<Person>,
        )>()
        .iter(world)
        .count();
    let parked = world
        .query_filtered::<(), bevy_ecs::query::With<Parked>>()
        .iter(world)
        .count();
    (present, parked)
}

/// Each step's people on the floor over `ticks` steps from `reset(seed)`.
fn run(s: &Scenario, seed: u64, ticks: usize) -> Vec<Vec<(Who, (f64, f64))>> {
    let mut env = env_for(s.clone());
    env.reset(Some(seed));
    let mut out = vec![on_floor(&mut env)];
    for _ in 0..ticks {
        env.step(0).unwrap();
        out.push(on_floor(&mut env));
    }
    out
}

/// A visit to the floor that ended (a flow's person left): who, first and last position.
type Visit = (Who, (f64, f64), (f64, f64));

/// The visits that ended, in order of leaving.
fn visits(steps: &[Vec<(Who, (f64, f64))>]) -> Vec<Visit> {
    let mut done = Vec::new();
    let mut open: Vec<Visit> = Vec::new();
    for step in steps {
        let here: BTreeSet<Who> = step.iter().map(|t| t.0).collect();
        open.retain(|v| {
            let stays = here.contains(&v.0);
            if !stays {
                done.push(*v);
            }
            stays
        });
        for &(who, p) in step {
            match open.iter_mut().find(|v| v.0 == who) {
                Some(v) => v.2 = p,
                None => open.push((who, p, p)),
            }
        }
    }
    done
}

/// Within `m` metres of the rectangle on each axis.
fn near(p: (f64, f64), r: &Region, m: f64) -> bool {
    p.0 >= r.min.0 - m && p.0 <= r.max.0 + m && p.1 >= r.min.1 - m && p.1 <= r.max.1 + m
}

#[test]
fn people_enter_at_the_source_walk_to_the_sink_and_leave_under_every_model() {
    for model in ["random_walk", "worker", "social_force", "orca"] {
        let s = open_floor(model);
        let steps = run(&s, 5, 1200);
        let (west, east) = (&s.people.regions["west"], &s.people.regions["east"]);
        let done = visits(&steps);
        // 30 a minute for 120 s, at most 4 at once, each walk about 20 m: people come and go.
        assert!(
            done.len() >= 10,
            "{model}: only {} people came and left",
            done.len()
        );
        for (i, from, to) in &done {
            // First seen after the step it entered in (one step of walking at most).
            assert!(
                near(*from, west, 0.15),
                "{model}: {i:?} entered at {from:?}"
            );
            // It leaves once within arrival reach of its point in the sink.
            assert!(near(*to, east, 0.5), "{model}: {i:?} left at {to:?}");
        }
        let most = steps.iter().map(Vec::len).max().unwrap();
        assert!(most <= 4, "{model}: {most} people on the floor with cap 4");
        // Indices are the pool's: no random walkers, four slots.
        assert!(steps.iter().flatten().all(|t| t.0.0 < 4), "{model}");
    }
}

#[test]
fn flows_are_deterministic_and_the_seed_matters() {
    let s = open_floor("social_force");
    let a = run(&s, 9, 600);
    assert_eq!(a, run(&s, 9, 600));
    assert_ne!(a, run(&s, 10, 600));
}

#[test]
fn a_reset_takes_every_flow_person_off_the_floor() {
    let mut s = open_floor("random_walk");
    s.people.count = 2;
    let mut env = env_for(s);
    env.reset(Some(1));
    assert_eq!(pool(&mut env), (0, 4));
    assert_eq!(
        env.people().len(),
        2,
        "only the random walkers are in the truth"
    );
    for _ in 0..300 {
        env.step(0).unwrap();
    }
    let (present, parked) = pool(&mut env);
    assert!(present > 0 && present + parked == 4, "{present} {parked}");
    assert_eq!(env.people().len(), 2 + present);
    env.reset(Some(1));
    assert_eq!(pool(&mut env), (0, 4));
}

#[test]
fn the_cap_and_the_limit_hold_and_arrivals_wait_rather_than_vanish() {
    // 600 a minute into a cap of 2: the flow stays full, and entries follow departures.
    let mut s = open_floor("random_walk");
    s.people.flows = vec![flow(600.0, 2)];
    let steps = run(&s, 3, 900);
    assert!(steps.iter().all(|t| t.len() <= 2));
    assert!(steps[100..].iter().filter(|t| t.len() == 2).count() > 600);
    // A limit of 3 brings three people in all.
    s.people.flows[0].limit = Some(3);
    let done = visits(&run(&s, 3, 1500));
    assert_eq!(done.len(), 3, "{done:?}");
    // Nobody before start_s.
    s.people.flows[0].start_s = 20.0;
    let steps = run(&s, 3, 250);
    assert!(steps[..200].iter().all(Vec::is_empty));
    assert!(!steps[201..].iter().all(Vec::is_empty));
}

#[test]
fn adding_a_flow_leaves_the_random_walkers_streams_alone() {
    let mut plain = open_floor("random_walk");
    plain.people.count = 3;
    plain.people.flows.clear();
    let mut with = plain.clone();
    with.people.flows = vec![flow(30.0, 4)];
    // Groups and people on the floor at the start leave them alone too.
    let mut grouped = with.clone();
    grouped.people.flows[0].group = 2;
    grouped.people.flows[0].initial = 2;
    let a = run(&plain, 4, 500);
    for with in [with, grouped] {
        let b = run(&with, 4, 500);
        for (a, b) in a.iter().zip(&b) {
            let walkers: Vec<_> = b.iter().filter(|t| t.0.0 < 3).copied().collect();
            assert_eq!(a, &walkers);
        }
        assert!(b.iter().any(|t| t.len() > 3), "the flow brought nobody");
    }
}

#[test]
fn parked_people_are_not_seen_by_the_camera() {
    // The robot looks straight at the source; the picture with the flow not yet started
    // equals the picture without any flow.
    let mut s = open_floor("random_walk");
    s.robot.start = shopfloor::core::scenario::Start::Pose {
        position: (1.0, 6.5),
        heading_deg: 0.0,
    };
    s.sensors.camera.enabled = true;
    s.observation.image = true;
    s.people.appearance.body = shopfloor::core::scenario::BodyShape::Human;
    s.people.flows[0].start_s = 1000.0;
    let mut without = s.clone();
    without.people.flows.clear();
    let mut a = env_for(s.clone());
    let mut b = env_for(without);
    assert_eq!(
        a.reset(Some(2)).0.image.clone(),
        b.reset(Some(2)).0.image.clone(),
        "a parked person shows in the image"
    );
    // Once people come, the camera sees them.
    s.people.flows[0].start_s = 0.0;
    s.people.flows[0].per_minute = 600.0;
    let mut c = env_for(s);
    let first = c.reset(Some(2)).0.image.clone();
    let mut changed = false;
    for _ in 0..30 {
        changed |= c.step(0).unwrap().observation.image != first;
    }
    assert!(changed, "people entering in view never showed");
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
fn bad_flows_are_errors_that_name_the_field() {
    let s = open_floor("random_walk");
    assert!(issues(&s).is_empty(), "{:?}", issues(&s));

    let mut s = open_floor("random_walk");
    s.people.flows[0].from = "nowhere".into();
    s.people.flows[0].per_minute = 0.0;
    s.people.flows[0].cap = 0;
    s.people.flows[0].limit = Some(0);
    s.people.flows[0].speed = Some((2.0, 1.0));
    s.people.flows[0].via = vec![Waypoint::In("nor_here".into())];
    let i = issues(&s);
    for (field, text) in [
        ("people.flows[0].from", "no region named `nowhere`"),
        ("people.flows[0].per_minute", "out of range"),
        ("people.flows[0].cap", "allowed [1, 256]"),
        ("people.flows[0].limit", "at least 1"),
        ("people.flows[0].speed", "reversed"),
        ("people.flows[0].via[0]", "no region named `nor_here`"),
    ] {
        assert!(has(&i, field, text), "{field}: {i:?}");
    }

    // A source under a machine has no room; a sink walled in cannot be reached.
    let mut s = open_floor("random_walk");
    s.obstacles = vec![shopfloor::core::scenario::Obstacle {
        name: "crate".into(),
        shape: shopfloor::core::scenario::Shape::Box {
            center: (3.0, 6.5),
            size: (3.0, 4.0),
            yaw_deg: 0.0,
        },
        height: 1.0,
        colour: shopfloor::core::scenario::Rgb(0.5, 0.5, 0.5),
    }];
    let i = issues(&s);
    assert!(
        has(&i, "people.flows[0].from", "no free space for a person"),
        "{i:?}"
    );
    let mut s = open_floor("random_walk");
    let corners = [(15.0, 3.0), (19.0, 3.0), (19.0, 8.0), (15.0, 8.0)];
    s.walls = (0..4)
        .map(|k| shopfloor::core::scenario::Wall {
            from: corners[k],
            to: corners[(k + 1) % 4],
            thickness: 0.2,
            height: 2.0,
            colour: shopfloor::core::scenario::Rgb(0.5, 0.5, 0.5),
        })
        .collect();
    let i = issues(&s);
    assert!(
        has(
            &i,
            "people.flows[0].to",
            "no walkable way from people.flows[0].via[0]"
        ),
        "{i:?}"
    );
    let mut s = open_floor("random_walk");
    s.people.flows[0].via = vec![Waypoint::At(30.0, 5.0)];
    let i = issues(&s);
    assert!(has(&i, "people.flows[0].via[0]", "not free"), "{i:?}");
}

#[test]
fn flows_read_from_a_file_and_a_typo_names_the_line() {
    let s = Scenario::from_path(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/shift_change_flows.ron"),
    )
    .unwrap();
    assert_eq!(s.people.flows.len(), 2);
    assert_eq!(s.people.total(), 10);
    let text = r#"(
    name: "t",
    floor: (size: (10.0, 10.0)),
    gates: [(name: "g", posts: ((9.0, 6.0), (9.0, 4.0)), colour: (0.1, 0.7, 0.2))],
    people: (regions: {"a": (min: (1.0, 1.0), max: (2.0, 2.0))},
             flows: [(from: "a", to: "a", per_minit: 3.0)]),
)"#;
    let e = Scenario::from_ron_str(text, "typo.ron")
        .unwrap_err()
        .to_string();
    assert!(e.contains("typo.ron:6:"), "{e}");
    assert!(e.contains("per_minit"), "{e}");
}

#[test]
fn scenarios_without_flows_serialise_as_before() {
    let s = Scenario::bundled("factory_people").unwrap();
    assert!(!s.to_ron().contains("flows:"));
    let mut with = s.clone();
    with.people
        .regions
        .insert("a".into(), region((1.0, 1.0), (2.0, 2.0)));
    with.people.flows = vec![flow(3.0, 2)];
    with.people.flows[0].from = "a".into();
    with.people.flows[0].to = "a".into();
    assert_ne!(with.content_hash(), s.content_hash());
    let back = Scenario::from_ron_str(&with.to_ron(), "round trip").unwrap();
    assert_eq!(back.people.flows, with.people.flows);
}

/// What `--jobs`, shards and resumes rely on: an episode's flows depend on (seed, episode)
/// only, not on the episodes the environment ran before.
#[test]
fn an_episode_is_the_same_whether_or_not_others_ran_before() {
    let s = open_floor("orca");
    let episode = |env: &mut Env, e: u64| {
        env.reset_episode(7, e);
        let mut out = vec![on_floor(env)];
        for _ in 0..400 {
            env.step(0).unwrap();
            out.push(on_floor(env));
        }
        out
    };
    let mut warm = env_for(s.clone());
    episode(&mut warm, 0);
    episode(&mut warm, 1);
    let after_others = episode(&mut warm, 2);
    let fresh = episode(&mut env_for(s), 2);
    assert_eq!(after_others, fresh);
    assert!(after_others.iter().any(|t| !t.is_empty()));
}

/// Each arrival's people on the floor at each step, by (arrival, position), for one step.
fn by_arrival(step: &[(Who, (f64, f64))]) -> std::collections::BTreeMap<u32, Vec<(f64, f64)>> {
    let mut out = std::collections::BTreeMap::<u32, Vec<(f64, f64)>>::new();
    for &((_, arrival), p) in step {
        out.entry(arrival.expect("a flow's person"))
            .or_default()
            .push(p);
    }
    out
}

fn dist(a: (f64, f64), b: (f64, f64)) -> f64 {
    ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()
}

#[test]
fn a_group_enters_together_abreast_walks_to_the_sink_and_leaves() {
    let spacing = shopfloor::core::people::routes::lane_spacing(0.25);
    for model in ["random_walk", "social_force", "orca"] {
        let mut s = open_floor(model);
        s.people.flows = vec![flow(20.0, 6)];
        s.people.flows[0].group = 3;
        let steps = run(&s, 11, 1500);
        let mut seen = BTreeSet::new();
        let mut whole_groups = 0;
        for step in &steps {
            assert!(step.len() <= 6, "{model}: {} people with cap 6", step.len());
            for (arrival, members) in by_arrival(step) {
                if seen.insert(arrival) {
                    // The step it enters: all three at once, in lanes `spacing` apart.
                    assert_eq!(members.len(), 3, "{model}: arrival {arrival} {members:?}");
                    let mut gaps: Vec<f64> = (0..3)
                        .flat_map(|i| (i + 1..3).map(move |j| (i, j)))
                        .map(|(i, j)| dist(members[i], members[j]))
                        .collect();
                    gaps.sort_by(f64::total_cmp);
                    assert!(
                        (gaps[0] - spacing).abs() < 0.2 && (gaps[2] - 2.0 * spacing).abs() < 0.3,
                        "{model}: arrival {arrival} entered with gaps {gaps:?}"
                    );
                    whole_groups += 1;
                }
            }
        }
        assert!(
            whole_groups >= 4,
            "{model}: only {whole_groups} groups came"
        );
        let east = &s.people.regions["east"];
        let done = visits(&steps);
        assert!(done.len() >= 9, "{model}: {} people left", done.len());
        for (who, _, to) in &done {
            assert!(near(*to, east, 1.2), "{model}: {who:?} left at {to:?}");
        }
    }
}

#[test]
fn initial_people_start_along_the_route_and_walk_on_to_the_sink() {
    let mut s = open_floor("social_force");
    s.people.flows[0].initial = 3;
    s.people.flows[0].start_s = 1000.0;
    let steps = run(&s, 6, 700);
    let first = &steps[0];
    assert_eq!(first.len(), 3, "{first:?}");
    // On the route's polyline (west's centre, the via point, east's centre) within the
    // jitter, numbered 0, 1, 2.
    let path = [(3.0, 6.5), (10.0, 9.0), (17.0, 5.5)];
    let off_path = |p: (f64, f64)| {
        path.windows(2)
            .map(|w| {
                let (a, b) = (w[0], w[1]);
                let (dx, dy) = (b.0 - a.0, b.1 - a.1);
                let t =
                    (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
                dist(p, (a.0 + t * dx, a.1 + t * dy))
            })
            .fold(f64::INFINITY, f64::min)
    };
    for (i, &((_, arrival), p)) in first.iter().enumerate() {
        assert_eq!(arrival, Some(i as u32));
        assert!(
            off_path(p) <= 0.51,
            "{p:?} is {} m off the route",
            off_path(p)
        );
    }
    // They walk on to the sink and leave; nobody else comes before start_s.
    let done = visits(&steps);
    assert_eq!(done.len(), 3, "{done:?}");
    assert!(steps.last().unwrap().is_empty());
    let east = &s.people.regions["east"];
    assert!(
        done.iter().all(|(_, _, to)| near(*to, east, 0.5)),
        "{done:?}"
    );
    // Deterministic per seed; another seed puts them elsewhere.
    assert_eq!(run(&s, 6, 5)[0], *first);
    assert_ne!(run(&s, 7, 5)[0], *first);
    // Arrivals at the source are numbered after the initial people.
    s.people.flows[0].start_s = 0.0;
    let later: BTreeSet<u32> = run(&s, 6, 300)
        .iter()
        .flatten()
        .filter_map(|t| t.0.1)
        .collect();
    assert!(later.contains(&3), "{later:?}");
}

#[test]
fn groups_and_initial_people_are_validated() {
    let mut s = open_floor("random_walk");
    s.people.flows[0].group = 6;
    assert!(has(&issues(&s), "people.flows[0].group", "allowed [1, 5]"));
    s.people.flows[0].group = 3;
    s.people.flows[0].cap = 2;
    assert!(has(
        &issues(&s),
        "people.flows[0].group",
        "more than the flow's cap of 2"
    ));
    s.people.flows[0].cap = 8;
    s.people.flows[0].initial = 3;
    assert!(has(&issues(&s), "people.flows[0].initial", "are 9 people"));
    s.people.flows[0].initial = 2;
    assert!(issues(&s).is_empty(), "{:?}", issues(&s));
    // Five abreast (3.2 m across the walking direction, east) cannot stand in a corridor
    // 2 m wide between two walls.
    let mut s = open_floor("random_walk");
    s.people
        .regions
        .insert("west".into(), region((2.0, 5.5), (4.0, 6.5)));
    s.people.flows[0].via = vec![];
    s.people.flows[0].group = 5;
    s.people.flows[0].cap = 8;
    s.walls = [5.0, 7.0]
        .iter()
        .map(|&y| shopfloor::core::scenario::Wall {
            from: (0.3, y),
            to: (6.0, y),
            thickness: 0.2,
            height: 2.0,
            colour: shopfloor::core::scenario::Rgb(0.5, 0.5, 0.5),
        })
        .collect();
    assert!(has(
        &issues(&s),
        "people.flows[0].group",
        "fits nowhere in the source"
    ));
    s.people.flows[0].group = 2;
    assert!(issues(&s).is_empty(), "{:?}", issues(&s));
}
