//! People on the floor: upright cylinders moved kinematically through rapier (the physics step
//! never moves one into a wall or obstacle), spawned in free space from their own seeded
//! streams, and two built-in motion models selected by `people.model`:
//!
//! - `random_walk` (the paper's): random waypoints in free space reached along planned paths,
//!   a speed drawn per leg from `people.speed`, a pause from `people.pause_s` at each waypoint,
//!   and re-planning when blocked for `replan_after_s` (param, default 1 s).
//! - `worker`: walks between workstations and dwells beside a station's left post for a time
//!   drawn from `dwell_s_min`..`dwell_s_max` (params, defaults 5 and 20 s), as operators do.
//!
//! Outside plugins add more models by registering a name with
//! [`SimBuilder::register_pedestrian_model`] and setting `PlanarVelocity` in `SimSystems::Move`
//! for people whose scenario model is theirs (see `shopfloor_social_force`).

use std::sync::Arc;

use bevy_ecs::prelude::*;
use rand::RngExt;

use crate::components::{PlanarVelocity, Pose2, Robot, ScenarioConfig, SimClock};
use crate::floor_map::FloorMap;
use crate::geometry::Vec2;
use crate::planning::ClearanceGrid;
use crate::rng::{RngStreams, SimRng};
use crate::scenario::PeopleConfig;
use crate::schedule::{Plugin, ResetSystems, SimBuilder, SimSystems};

pub use crate::components::Person;

/// The per-person random stream (`people.<index>`), reseeded every episode.
#[derive(Component)]
pub struct PersonRng(pub SimRng);

/// Walking state shared by the built-in models.
#[derive(Debug, Clone, Default, Component)]
pub struct Walk {
    /// Remaining waypoints of the current leg.
    pub path: Vec<Vec2>,
    /// Speed of the current leg, m/s.
    pub speed: f64,
    /// Seconds left to stand still.
    pub pause_left: f64,
    /// Seconds without progress (blocked).
    pub stuck_for: f64,
    /// Station the worker is heading to or dwelling at.
    pub station: Option<usize>,
}

/// The clearance grid people plan on (shared, computed once per environment).
#[derive(Resource, Clone)]
pub struct PeopleGrid(pub Arc<ClearanceGrid>);

/// Spawns people and runs the built-in `random_walk` and `worker` models.
#[derive(Debug, Clone, Copy, Default)]
pub struct PeoplePlugin;

impl Plugin for PeoplePlugin {
    fn build(&self, sim: &mut SimBuilder) {
        sim.register_pedestrian_model("random_walk")
            .register_pedestrian_model("worker");
        let cfg = sim.scenario().people.clone();
        if cfg.count == 0 {
            return;
        }
        let map = sim.world().resource::<FloorMap>().clone();
        sim.insert_resource(PeopleGrid(Arc::new(ClearanceGrid::new(&map, 0.1))));
        for index in 0..cfg.count as usize {
            sim.world_mut().spawn((
                Person {
                    index,
                    radius: cfg.radius,
                    height: cfg.height,
                },
                Pose2::default(),
                PlanarVelocity::default(),
                PersonRng(crate::rng::derive_rng(0, 0, "unseeded")),
                Walk::default(),
            ));
        }
        sim.add_reset_systems(ResetSystems::Populate, place_people);
        match cfg.model.as_str() {
            "random_walk" => {
                sim.add_systems(SimSystems::Move, random_walk);
            }
            "worker" => {
                sim.add_systems(SimSystems::Move, worker);
            }
            _ => {}
        }
    }
}

/// A model parameter, or its default.
pub fn param(cfg: &PeopleConfig, name: &str, default: f64) -> f64 {
    cfg.params.get(name).copied().unwrap_or(default)
}

fn draw(rng: &mut SimRng, range: (f64, f64)) -> f64 {
    if range.1 > range.0 {
        rng.random_range(range.0..range.1)
    } else {
        range.0
    }
}

/// Draws a free position for a person from the spawn regions (or the whole floor).
pub fn sample_free_position(
    cfg: &PeopleConfig,
    map: &FloorMap,
    rng: &mut SimRng,
    avoid: &[(Vec2, f64)],
) -> Vec2 {
    let regions: Vec<(Vec2, Vec2)> = if cfg.spawn_regions.is_empty() {
        vec![(Vec2::zeros(), map.size)]
    } else {
        cfg.spawn_regions
            .iter()
            .map(|r| (Vec2::new(r.min.0, r.min.1), Vec2::new(r.max.0, r.max.1)))
            .collect()
    };
    let margin = cfg.radius + 0.05;
    let mut fallback = None;
    for attempt in 0..20_000 {
        let (lo, hi) = regions[rng.random_range(0..regions.len())];
        let p = Vec2::new(draw(rng, (lo.x, hi.x)), draw(rng, (lo.y, hi.y)));
        if !map.is_free(p, margin) {
            continue;
        }
        if fallback.is_none() {
            fallback = Some(p);
        }
        // Relax the spacing only after many tries, so crowded floors still fill.
        let relax = if attempt > 10_000 { 0.0 } else { 1.0 };
        if avoid.iter().all(|(q, d)| (p - q).norm() >= d * relax) {
            return p;
        }
    }
    fallback.unwrap_or(map.size * 0.5)
}

/// `ResetSystems::Populate`: reseeds each person's stream and places them in free space, apart
/// from each other and `start_clearance` away from the robot.
pub fn place_people(
    scenario: Res<ScenarioConfig>,
    map: Res<FloorMap>,
    streams: Res<RngStreams>,
    robot: Query<&Pose2, With<Robot>>,
    mut people: Query<
        (
            &Person,
            &mut Pose2,
            &mut PlanarVelocity,
            &mut PersonRng,
            &mut Walk,
        ),
        Without<Robot>,
    >,
) {
    let cfg = &scenario.0.people;
    let mut avoid: Vec<(Vec2, f64)> = robot
        .iter()
        .map(|p| (p.position(), cfg.start_clearance.max(cfg.radius * 2.0)))
        .collect();
    let mut sorted: Vec<_> = people.iter_mut().collect();
    sorted.sort_by_key(|(p, ..)| p.index);
    for (person, pose, vel, rng, walk) in sorted.iter_mut() {
        rng.0 = streams.stream(&format!("people.{}", person.index));
        let p = sample_free_position(cfg, &map, &mut rng.0, &avoid);
        avoid.push((p, cfg.radius * 2.0 + 0.1));
        **pose = Pose2 {
            x: p.x,
            y: p.y,
            theta: rng
                .0
                .random_range(-std::f64::consts::PI..std::f64::consts::PI),
        };
        **vel = PlanarVelocity::default();
        **walk = Walk::default();
    }
}

/// Follows the current path; returns true when its end is reached.
fn follow(walk: &mut Walk, pose: &mut Pose2, vel: &mut PlanarVelocity, dt: f64) -> bool {
    while let Some(&next) = walk.path.first() {
        let d = next - pose.position();
        let dist = d.norm();
        if dist < 0.05 {
            walk.path.remove(0);
            continue;
        }
        // Arrive exactly instead of overshooting the waypoint.
        let speed = walk.speed.min(dist / dt);
        vel.x = d.x / dist * speed;
        vel.y = d.y / dist * speed;
        pose.theta = d.y.atan2(d.x);
        return false;
    }
    vel.x = 0.0;
    vel.y = 0.0;
    true
}

/// Tracks whether the person is stuck (the physics step zeroes the velocity of a blocked
/// person); after `limit` seconds the caller replans.
fn stuck(walk: &mut Walk, vel: &PlanarVelocity, moving: bool, dt: f64, limit: f64) -> bool {
    if moving && vel.x == 0.0 && vel.y == 0.0 {
        walk.stuck_for += dt;
    } else {
        walk.stuck_for = 0.0;
    }
    walk.stuck_for >= limit
}

/// `random_walk`: random reachable waypoints, planned paths, pauses, replanning when blocked.
pub fn random_walk(
    scenario: Res<ScenarioConfig>,
    map: Res<FloorMap>,
    grid: Res<PeopleGrid>,
    clock: Res<SimClock>,
    mut people: Query<(
        &Person,
        &mut Pose2,
        &mut PlanarVelocity,
        &mut PersonRng,
        &mut Walk,
    )>,
) {
    let cfg = &scenario.0.people;
    let dt = clock.control_period;
    let replan_after = param(cfg, "replan_after_s", 1.0);
    for (person, mut pose, mut vel, mut rng, mut walk) in &mut people {
        let was_moving = !walk.path.is_empty();
        if stuck(&mut walk, &vel, was_moving, dt, replan_after) {
            walk.path.clear();
            walk.stuck_for = 0.0;
        }
        if walk.pause_left > 0.0 {
            walk.pause_left -= dt;
            vel.x = 0.0;
            vel.y = 0.0;
            continue;
        }
        if walk.path.is_empty() {
            for _ in 0..20 {
                let goal = sample_free_position(cfg, &map, &mut rng.0, &[]);
                if let Some(path) = grid
                    .0
                    .plan(pose.position(), goal, person.radius + 0.05, 0.3)
                {
                    walk.path = path;
                    walk.speed = draw(&mut rng.0, cfg.speed);
                    break;
                }
            }
        }
        if follow(&mut walk, &mut pose, &mut vel, dt) && was_moving {
            walk.pause_left = draw(&mut rng.0, cfg.pause_s);
        }
    }
}

/// A free spot beside gate `g`'s left post, where an operator works.
pub fn work_spot(map: &FloorMap, g: usize, radius: f64) -> Vec2 {
    let gate = &map.gates[g];
    let out = -gate.across();
    let base = gate.left + out * (gate.post_radius + radius + 0.35);
    // Step outward until the spot is free.
    (0..20)
        .map(|k| base + out * (0.1 * k as f64))
        .find(|p| map.is_free(*p, radius + 0.05))
        .unwrap_or(base)
}

/// `worker`: walks to a random workstation's work spot, dwells there, moves on.
pub fn worker(
    scenario: Res<ScenarioConfig>,
    map: Res<FloorMap>,
    grid: Res<PeopleGrid>,
    clock: Res<SimClock>,
    mut people: Query<(
        &Person,
        &mut Pose2,
        &mut PlanarVelocity,
        &mut PersonRng,
        &mut Walk,
    )>,
) {
    let cfg = &scenario.0.people;
    let dt = clock.control_period;
    let dwell = (
        param(cfg, "dwell_s_min", 5.0),
        param(cfg, "dwell_s_max", 20.0),
    );
    let replan_after = param(cfg, "replan_after_s", 1.0);
    for (person, mut pose, mut vel, mut rng, mut walk) in &mut people {
        let was_moving = !walk.path.is_empty();
        if stuck(&mut walk, &vel, was_moving, dt, replan_after) {
            walk.path.clear();
            walk.station = None;
            walk.stuck_for = 0.0;
        }
        if walk.pause_left > 0.0 {
            walk.pause_left -= dt;
            vel.x = 0.0;
            vel.y = 0.0;
            continue;
        }
        if walk.path.is_empty() {
            let n = map.gates.len();
            let choice = rng.0.random_range(0..n);
            // Never pick the station just worked at twice in a row when there is another.
            let station = match walk.station {
                Some(s) if s == choice && n > 1 => (choice + 1) % n,
                _ => choice,
            };
            let goal = work_spot(&map, station, person.radius);
            if let Some(path) = grid
                .0
                .plan(pose.position(), goal, person.radius + 0.05, 0.3)
            {
                walk.path = path;
                walk.speed = draw(&mut rng.0, cfg.speed);
                walk.station = Some(station);
            }
        }
        if follow(&mut walk, &mut pose, &mut vel, dt) && was_moving {
            walk.pause_left = draw(&mut rng.0, dwell);
        }
    }
}
