//! The ORCA solver on the standard cases (through its pure API, `shopfloor_crowd::orca`), and
//! the `orca` pedestrian model through the Env.

use shopfloor_core::geometry::{Footprint, Vec2};
use shopfloor_core::prelude::*;
use shopfloor_crowd::orca::{Agent, Obstacles, OrcaParams, OrcaSolver};
use shopfloor_orca::OrcaPlugin;

const DT: f64 = 0.1;
const R: f64 = 0.25;

fn agent(position: Vec2) -> Agent {
    Agent {
        position,
        velocity: Vec2::zeros(),
        preferred: Vec2::zeros(),
        radius: R,
        max_speed: 1.0,
        responsive: true,
    }
}

/// Preferred velocities toward the goals (unit speed, slowing within 1 m), with the tiny
/// perturbation RVO2's examples add every step against perfect symmetry (1e-4 m/s;
/// deterministic here: golden-angle steps by agent and step).
fn steer(agents: &mut [Agent], goals: &[Vec2], step: usize) {
    for (i, (a, g)) in agents.iter_mut().zip(goals).enumerate() {
        if !a.responsive {
            continue;
        }
        let d = g - a.position;
        let pref = if d.norm() > 1.0 { d.normalize() } else { d };
        let angle = (i * 7 + step * 13) as f64 * 2.399_963;
        a.preferred = pref * a.max_speed.min(1.0) + Vec2::new(angle.cos(), angle.sin()) * 1e-4;
    }
}

/// Steps the crowd `steps` times (positions advance by `v dt`); returns the smallest
/// centre distance minus the radii over all pairs and steps.
fn simulate(
    solver: &mut OrcaSolver,
    agents: &mut [Agent],
    goals: &[Vec2],
    obstacles: &Obstacles,
    steps: usize,
    dt: f64,
) -> f64 {
    let mut out = Vec::new();
    let mut min_gap = f64::INFINITY;
    for step in 0..steps {
        steer(agents, goals, step);
        solver.step(agents, obstacles, dt, &mut out);
        for (a, v) in agents.iter_mut().zip(&out) {
            assert!(v.norm() <= a.max_speed + 1e-9 || !a.responsive, "{v}");
            a.velocity = *v;
            a.position += v * dt;
        }
        for i in 0..agents.len() {
            for j in i + 1..agents.len() {
                let gap = (agents[i].position - agents[j].position).norm()
                    - agents[i].radius
                    - agents[j].radius;
                min_gap = min_gap.min(gap);
            }
        }
    }
    min_gap
}

#[test]
fn two_agents_head_on_pass_without_contact() {
    let mut agents = vec![agent(Vec2::new(-5.0, 0.0)), agent(Vec2::new(5.0, 0.0))];
    let goals = [Vec2::new(5.0, 0.0), Vec2::new(-5.0, 0.0)];
    let mut solver = OrcaSolver::new(OrcaParams::default());
    let gap = simulate(&mut solver, &mut agents, &goals, &Obstacles::new(), 200, DT);
    assert!(gap >= 0.0, "they touched: gap {gap}");
    for (a, g) in agents.iter().zip(goals) {
        assert!((a.position - g).norm() < 0.05, "{} vs {g}", a.position);
    }
}

/// RVO2's "Circle" example with 20 agents: on a 25 m ring, each walks to the antipodal
/// point at 1 m/s (top speed 2 m/s, horizon 15 s, as the example's 10 s at its 1.5 m radius),
/// stepped at 20 Hz. Compact rings (under about 12 m for 20 agents of 0.25 m) jam in the
/// middle, as ORCA's perfectly symmetric crowds do; at 10 Hz the dense middle leaves
/// overlaps of up to 3 cm (the 3-D program's least violation). See docs/people.md.
#[test]
fn antipodal_circle_of_twenty_reach_their_goals_without_overlap() {
    let n = 20;
    let ring = 25.0;
    let mut agents = Vec::new();
    let mut goals = Vec::new();
    for i in 0..n {
        let a = i as f64 / n as f64 * std::f64::consts::TAU;
        let p = Vec2::new(a.cos(), a.sin()) * ring;
        let mut walker = agent(p);
        walker.max_speed = 2.0;
        agents.push(walker);
        goals.push(-p);
    }
    let mut solver = OrcaSolver::new(OrcaParams {
        neighbor_dist: 15.0,
        time_horizon: 15.0,
        ..OrcaParams::default()
    });
    let gap = simulate(
        &mut solver,
        &mut agents,
        &goals,
        &Obstacles::new(),
        2000,
        0.05,
    );
    assert!(gap >= -1e-9, "a pair overlapped: gap {gap}");
    for (i, (a, g)) in agents.iter().zip(&goals).enumerate() {
        let all: Vec<_> = agents
            .iter()
            .map(|a| (a.position.x, a.position.y))
            .collect();
        assert!(
            (a.position - g).norm() < 0.1,
            "agent {i} not at {g}: {all:?}"
        );
    }
}

fn walled() -> (Obstacles, Footprint, Footprint) {
    let wall = Footprint::Rect {
        center: Vec2::new(3.0, 0.0),
        half: Vec2::new(0.1, 4.0),
        yaw: 0.0,
    };
    let post = Footprint::Circle {
        center: Vec2::new(0.0, 3.0),
        radius: 0.3,
    };
    let mut o = Obstacles::new();
    o.add_footprint(&wall);
    o.add_footprint(&post);
    o.build_index(10.0);
    (o, wall, post)
}

#[test]
fn agents_aimed_at_solids_stop_or_slide_but_never_penetrate() {
    let (obstacles, wall, post) = walled();
    let mut solver = OrcaSolver::new(OrcaParams::default());
    // Straight at the wall, obliquely at it, and straight at the post.
    let starts = [
        Vec2::new(0.0, 0.0),
        Vec2::new(0.0, -2.0),
        Vec2::new(0.0, 0.8),
    ];
    let goals = [
        Vec2::new(6.0, 0.0),
        Vec2::new(6.0, 1.0),
        Vec2::new(0.0, 6.0),
    ];
    for (start, goal) in starts.into_iter().zip(goals) {
        let mut a = vec![agent(start)];
        let mut out = Vec::new();
        let mut worst = f64::INFINITY;
        for step in 0..300 {
            steer(&mut a, &[goal], step);
            solver.step(&a, &obstacles, DT, &mut out);
            a[0].velocity = out[0];
            a[0].position += out[0] * DT;
            let p = a[0].position;
            worst = worst.min(wall.distance(p).min(post.distance(p)) - R);
        }
        assert!(
            worst > -1e-3,
            "from {start} toward {goal}: penetrated by {}",
            -worst
        );
        assert!(wall.distance(a[0].position) >= R - 1e-3);
        if start.y == -2.0 {
            // Sliding: it made its way along the wall toward the goal's height.
            assert!(a[0].position.y > 0.5, "stuck at {}", a[0].position);
        }
    }
}

#[test]
fn the_preferred_velocity_is_kept_when_it_is_safe() {
    let (obstacles, _, _) = walled();
    let mut agents = vec![agent(Vec2::new(-3.0, -3.0)), agent(Vec2::new(-3.0, 6.0))];
    agents[0].preferred = Vec2::new(-0.6, 0.3);
    agents[0].velocity = agents[0].preferred;
    agents[1].preferred = Vec2::new(0.2, 0.9);
    let mut solver = OrcaSolver::new(OrcaParams::default());
    let mut out = Vec::new();
    solver.step(&agents, &obstacles, DT, &mut out);
    assert_eq!(out, vec![agents[0].preferred, agents[1].preferred]);
    // Faster than allowed: clipped to the speed limit, direction kept.
    agents[0].preferred = Vec2::new(-3.0, 0.0);
    solver.step(&agents, &obstacles, DT, &mut out);
    assert!((out[0] - Vec2::new(-1.0, 0.0)).norm() < 1e-12, "{}", out[0]);
}

#[test]
fn a_non_reciprocating_agent_is_avoided_alone() {
    // A "robot" driving at 0.5 m/s straight at a person who stands in its way.
    let mut robot = agent(Vec2::new(-4.0, 0.0));
    robot.radius = 0.3;
    robot.velocity = Vec2::new(0.5, 0.0);
    robot.responsive = false;
    let mut agents = vec![agent(Vec2::new(0.0, 0.02)), robot];
    let goals = [Vec2::new(0.0, 0.02), Vec2::new(99.0, 0.0)];
    let mut solver = OrcaSolver::new(OrcaParams::default());
    let gap = simulate(&mut solver, &mut agents, &goals, &Obstacles::new(), 200, DT);
    assert!(gap >= 0.0, "the robot touched the person: gap {gap}");
    assert!(
        (agents[1].position.x - 6.0).abs() < 1e-9,
        "the robot kept its velocity"
    );
}

#[test]
fn results_are_deterministic_and_the_grid_matches_a_full_scan() {
    let run = || {
        let mut agents = Vec::new();
        let mut goals = Vec::new();
        for i in 0..60 {
            let a = i as f64 * 0.7;
            agents.push(agent(Vec2::new((i % 8) as f64 * 1.3, (i / 8) as f64 * 1.1)));
            goals.push(Vec2::new(5.0 + 4.0 * a.cos(), 4.0 + 4.0 * a.sin()));
        }
        let (obstacles, _, _) = walled();
        let mut solver = OrcaSolver::new(OrcaParams {
            neighbor_dist: 3.0,
            max_neighbors: 6,
            ..OrcaParams::default()
        });
        simulate(&mut solver, &mut agents, &goals, &obstacles, 40, DT);
        // Every agent's velocity from the grid equals the one from a linear scan.
        steer(&mut agents, &goals, 0);
        let mut out = Vec::new();
        solver.step(&agents, &obstacles, DT, &mut out);
        for (i, v) in out.iter().enumerate() {
            assert_eq!(
                *v,
                solver.velocity_of(i, &agents, &obstacles, DT),
                "agent {i}"
            );
        }
        agents.iter().map(|a| a.position).collect::<Vec<_>>()
    };
    let a = run();
    let b = run();
    assert_eq!(a, b);
}

fn orca_env(count: u32, params: &[(&str, f64)]) -> Env {
    let mut s = Scenario::bundled("factory_people").unwrap();
    s.people.model = "orca".into();
    s.people.count = count;
    s.people.start_clearance = 1.0;
    for (k, v) in params {
        s.people.params.insert(k.to_string(), *v);
    }
    let mut sim = SimBuilder::new(s);
    sim.add_plugin(TruthObservationPlugin)
        .add_plugin(OrcaPlugin);
    sim.build().unwrap()
}

#[test]
fn orca_people_in_the_factory_never_overlap_each_other() {
    let mut env = orca_env(12, &[]);
    let mut min_gap = f64::INFINITY;
    let mut moved = 0.0;
    let mut episode = 0;
    env.reset_episode(0, episode);
    let mut last = env.people();
    for _ in 0..600 {
        if env.step(0).unwrap().terminated || env.is_done() {
            episode += 1;
            env.reset_episode(0, episode);
            last = env.people();
            continue;
        }
        let people = env.people();
        for (a, b) in people.iter().zip(&last) {
            moved += (a.position - b.position).norm();
        }
        for i in 0..people.len() {
            for j in i + 1..people.len() {
                let gap = (people[i].position - people[j].position).norm()
                    - people[i].radius
                    - people[j].radius;
                min_gap = min_gap.min(gap);
            }
        }
        last = people;
    }
    assert!(moved > 100.0, "people walked only {moved} m");
    assert!(min_gap > -0.01, "two people overlapped by {} m", -min_gap);
}

#[test]
fn a_bad_parameter_is_a_build_error_naming_it() {
    let mut s = Scenario::bundled("factory_people").unwrap();
    s.people.model = "orca".into();
    s.people.params.insert("time_horizon".into(), -1.0);
    let mut sim = SimBuilder::new(s);
    sim.add_plugin(TruthObservationPlugin)
        .add_plugin(OrcaPlugin);
    let err = sim
        .build()
        .err()
        .expect("a bad parameter fails the build")
        .to_string();
    assert!(
        err.contains("people.params.time_horizon: -1 is out of range"),
        "{err}"
    );
}
