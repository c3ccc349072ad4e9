//! The `social_force` model as an ECS system in `SimSystems::Move`: each person walks to random
//! free-space goals along planned paths (like `random_walk`), and its velocity follows the
//! social forces, integrated by semi-implicit Euler at the control period (the physics step
//! then moves the person with the new velocity and stops it before any solid).
//!
//! One tick, for people in index order:
//!
//! 1. Goals: count down a pause; give up a goal after `replan_after_s` without progress; pass
//!    waypoints within `waypoint_radius` or as soon as the next one is in sight; at the goal,
//!    pause for a time from `people.pause_s`; without a goal, draw one from the person's stream
//!    (`people::sample_free_position`), plan a path to it on the [`PeopleGrid`] and a desired
//!    speed from `people.speed`.
//! 2. Neighbours: bucket everybody's potential (the centre of its ellipse) in a
//!    [`NeighbourGrid`] whose cell covers the interaction range.
//! 3. Forces and integration from the positions and velocities at the start of the tick, so the
//!    result does not depend on the order people are visited in. A person who stands (pausing,
//!    or without a reachable goal) only slows to a stop and stays there; the others still
//!    feel it.

use bevy_ecs::prelude::*;
use shopfloor_core::components::{
    BodyVelocity, PlanarVelocity, Pose2, Robot, ScenarioConfig, SimClock,
};
use shopfloor_core::floor_map::FloorMap;
use shopfloor_core::geometry::Vec2;
use shopfloor_core::people::{
    GiveWay, PeopleGrid, Person, PersonRng, Walk, arrival_pause, plan_next_leg,
};

use crate::force::{self, Walker};
use crate::grid::NeighbourGrid;
use crate::params::SocialForceParams;
use crate::walls::WallIndex;

/// Progress needed to count as not stuck, metres.
const PROGRESS_STEP: f64 = 0.1;
/// Extra clearance over the body radius that planned paths keep, metres (as `random_walk`).
const PLAN_MARGIN: f64 = 0.05;
/// Cost-free clearance beyond the margin that the planner prefers, metres (as `random_walk`).
const PLAN_COMFORT: f64 = 0.3;

/// Per-person state of the model, beside the core's [`Walk`] (path, leg speed, pause).
#[derive(Debug, Clone, Copy, Default, PartialEq, Component)]
pub struct SocialWalker {
    /// The waypoint progress is measured toward.
    pub target: Option<Vec2>,
    /// Closest distance to `target` so far, metres.
    pub best: f64,
    /// Seconds since the distance to `target` last shrank by 0.1 m.
    pub since_progress: f64,
}

/// The model's parameters and the static solids indexed for the wall force.
#[derive(Resource)]
pub struct SocialForceModel {
    /// Parameters from `people.params`.
    pub params: SocialForceParams,
    /// Solids near each cell.
    pub walls: WallIndex,
    /// Whether the floor's edges repel (when no perimeter wall stands there already).
    pub edges_repel: bool,
}

impl SocialForceModel {
    /// The model for a floor.
    pub fn new(params: SocialForceParams, map: &FloorMap, edges_repel: bool) -> Self {
        Self {
            params,
            walls: WallIndex::new(map, 1.0, params.cutoff),
            edges_repel,
        }
    }
}

/// Buffers reused from tick to tick.
#[derive(Resource, Default)]
pub struct SocialForceScratch {
    walkers: Vec<Walker>,
    vel: Vec<Vec2>,
    desired: Vec<Vec2>,
    standing: Vec<bool>,
    v_max: Vec<f64>,
    centres: Vec<Vec2>,
    grid: NeighbourGrid,
}

/// `ResetSystems::Clear`: forgets the last episode's progress.
pub fn reset_walkers(mut walkers: Query<&mut SocialWalker>) {
    for mut w in &mut walkers {
        *w = SocialWalker::default();
    }
}

/// What step 1 decided for one person.
struct Intent {
    desired: Vec2,
    dir: Vec2,
    /// Standing (pausing or without a goal): slow down and stay, feeling no one.
    standing: bool,
}

/// What every person's planning step reads this tick.
struct PlanContext<'a> {
    p: &'a SocialForceParams,
    cfg: &'a shopfloor_core::scenario::PeopleConfig,
    map: &'a FloorMap,
    grid: &'a PeopleGrid,
    dt: f64,
}

/// The person-owned state one planning step updates.
struct PlanState<'a> {
    rng: &'a mut PersonRng,
    walk: &'a mut Walk,
    sw: &'a mut SocialWalker,
}

/// Step 1 for one person: pause, progress, waypoints, a new goal when needed.
fn plan_step(ctx: &PlanContext, person: &Person, pose: &Pose2, state: PlanState) -> Intent {
    let PlanContext {
        p,
        cfg,
        map,
        grid,
        dt,
    } = *ctx;
    let PlanState { rng, walk, sw } = state;
    let pos = pose.position();
    let heading = Vec2::new(pose.theta.cos(), pose.theta.sin());
    let stand = Intent {
        desired: Vec2::zeros(),
        dir: heading,
        standing: true,
    };
    if walk.pause_left > 0.0 {
        walk.pause_left -= dt;
        return stand;
    }
    if let Some(&next) = walk.path.first() {
        let d = (next - pos).norm();
        if sw.target != Some(next) {
            *sw = SocialWalker {
                target: Some(next),
                best: d,
                since_progress: 0.0,
            };
        } else if d < sw.best - PROGRESS_STEP {
            sw.best = d;
            sw.since_progress = 0.0;
        } else {
            sw.since_progress += dt;
            if sw.since_progress >= p.replan_after_s {
                walk.path.clear();
                *sw = SocialWalker::default();
            }
        }
    }
    let clearance = person.radius + PLAN_MARGIN;
    let had_path = !walk.path.is_empty();
    while let Some(&next) = walk.path.first() {
        let reached = (next - pos).norm() < p.waypoint_radius;
        let skip = walk.path.len() >= 2 && grid.0.segment_free(pos, walk.path[1], clearance);
        if reached || skip {
            walk.path.remove(0);
        } else {
            break;
        }
    }
    if had_path && walk.path.is_empty() {
        walk.pause_left = arrival_pause(cfg, pos, p.waypoint_radius, &mut rng.0, walk);
        *sw = SocialWalker::default();
        return stand;
    }
    if walk.path.is_empty() {
        plan_next_leg(
            cfg,
            map,
            grid,
            pos,
            clearance,
            PLAN_COMFORT,
            &mut rng.0,
            walk,
        );
    }
    match walk.path.first() {
        Some(&next) => match (next - pos).try_normalize(1e-9) {
            Some(dir) => Intent {
                desired: dir * walk.speed,
                dir,
                standing: false,
            },
            None => stand,
        },
        None => stand,
    }
}

/// A social-force walker's components.
type WalkerState<'a> = (
    &'a Person,
    &'a mut Pose2,
    &'a mut PlanarVelocity,
    &'a mut PersonRng,
    &'a mut Walk,
    &'a mut SocialWalker,
);

/// `SimSystems::Move`: the social-force model for every person.
#[expect(
    clippy::too_many_arguments,
    reason = "a bevy system: each parameter is one resource or query it uses"
)]
pub fn social_force_step(
    scenario: Res<ScenarioConfig>,
    map: Res<FloorMap>,
    grid: Res<PeopleGrid>,
    clock: Res<SimClock>,
    model: Res<SocialForceModel>,
    mut scratch: ResMut<SocialForceScratch>,
    robot: Query<(&Pose2, &BodyVelocity), With<Robot>>,
    mut people: Query<WalkerState, Without<Robot>>,
) {
    let p = &model.params;
    let cfg = &scenario.0.people;
    let dt = clock.control_period;
    let mut list: Vec<_> = people.iter_mut().collect();
    list.sort_by_key(|t| t.0.index);
    let s = &mut *scratch;
    s.walkers.clear();
    s.vel.clear();
    s.desired.clear();
    s.standing.clear();
    s.v_max.clear();
    s.centres.clear();

    // 1. Goals.
    let mut fastest: f64 = 0.0;
    for (person, pose, vel, rng, walk, sw) in list.iter_mut() {
        let ctx = PlanContext {
            p,
            cfg,
            map: &map,
            grid: &grid,
            dt,
        };
        let intent = plan_step(&ctx, person, pose, PlanState { rng, walk, sw });
        let v = Vec2::new(vel.x, vel.y);
        fastest = fastest.max(v.norm());
        s.walkers.push(Walker {
            pos: pose.position(),
            dir: intent.dir,
        });
        s.vel.push(v);
        s.desired.push(intent.desired);
        s.standing.push(intent.standing);
        s.v_max.push(p.max_speed_factor * walk.speed);
        s.centres.push(pose.position() + v * (0.5 * p.step_time));
    }

    // 2. Neighbours: a person's potential reaches at most `cell` from its ellipse's centre.
    let half_step = 0.5 * fastest * p.step_time;
    let cell = (p.cutoff * p.cutoff + half_step * half_step).sqrt();
    if (s.grid.cell_size() - cell).abs() > 1e-9 {
        s.grid = NeighbourGrid::new(map.origin, map.size, cell);
    }
    s.grid.rebuild(&s.centres);

    // 3. Forces and integration.
    let robot = robot.single().ok().map(|(pose, v)| {
        (
            pose.position(),
            Vec2::new(pose.theta.cos(), pose.theta.sin()) * v.v,
        )
    });
    let robot_radius = scenario.0.robot.footprint_radius;
    let give_way = GiveWay {
        distance: p.give_way_m,
        half_fov: p.give_way_fov_deg.to_radians() / 2.0,
    };
    for (i, (person, pose, vel, _, _, _)) in list.iter_mut().enumerate() {
        let me = s.walkers[i];
        let mut f = force::driving(p, s.vel[i], s.desired[i]);
        if s.standing[i] {
            let v = force::integrate(s.vel[i], f, dt, s.v_max[i]);
            vel.x = v.x;
            vel.y = v.y;
            continue;
        }
        s.grid.for_each_near(me.pos, |j| {
            if j != i {
                f += force::repulsion(p, &me, s.walkers[j].pos, s.vel[j], 0.0, 1.0);
            }
        });
        for k in model.walls.near(me.pos) {
            let q = map.solids[k].footprint.closest_point(me.pos);
            f += force::wall(p, me.pos, q);
        }
        if model.edges_repel {
            let (lo, hi) = (map.origin, map.upper());
            for q in [
                Vec2::new(lo.x, me.pos.y),
                Vec2::new(hi.x, me.pos.y),
                Vec2::new(me.pos.x, lo.y),
                Vec2::new(me.pos.x, hi.y),
            ] {
                f += force::wall(p, me.pos, q);
            }
        }
        if let Some((rp, rv)) = robot
            && p.robot_avoidance > 0.0
        {
            let shift = (robot_radius - person.radius).max(0.0);
            f += force::repulsion(p, &me, rp, rv, shift, p.robot_avoidance);
        }
        let mut v = force::integrate(s.vel[i], f, dt, s.v_max[i]);
        if let Some((rp, _)) = robot
            && give_way.must_stop(me.pos, person.radius, v, rp, robot_radius)
        {
            v = Vec2::zeros();
        }
        vel.x = v.x;
        vel.y = v.y;
        if v.norm() > 0.05 {
            pose.theta = v.y.atan2(v.x);
        }
    }
}
