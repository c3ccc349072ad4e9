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
use shopfloor_core::neighbour_grid::NeighbourGrid;
use shopfloor_core::people::kit::{FollowContext, Heading, WaypointProgress, follow_waypoints};
use shopfloor_core::people::{GiveWay, PeopleGrid, Person, PersonRng, Walk};

use crate::force::{self, Walker};
use crate::params::SocialForceParams;
use crate::walls::WallIndex;

/// Per-person state of the model, beside the core's [`Walk`] (path, leg speed, pause): its
/// progress toward the next waypoint (the walker kit's).
pub type SocialWalker = WaypointProgress;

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

/// `ResetSystems::Clear`: forgets the last episode's progress (the walker kit's).
pub use shopfloor_core::people::kit::reset_progress as reset_walkers;

/// What step 1 decided for one person.
struct Intent {
    desired: Vec2,
    dir: Vec2,
    /// Standing (pausing or without a goal): slow down and stay, feeling no one.
    standing: bool,
}

/// The person-owned state one planning step updates.
struct PlanState<'a> {
    rng: &'a mut PersonRng,
    walk: &'a mut Walk,
    sw: &'a mut SocialWalker,
}

/// Step 1 for one person: the walker kit's waypoint step, then the direction and desired
/// velocity toward the next waypoint.
fn plan_step(ctx: &FollowContext, person: &Person, pose: &Pose2, state: PlanState) -> Intent {
    let PlanState { rng, walk, sw } = state;
    let pos = pose.position();
    let heading = Vec2::new(pose.theta.cos(), pose.theta.sin());
    let stand = Intent {
        desired: Vec2::zeros(),
        dir: heading,
        standing: true,
    };
    match follow_waypoints(ctx, person, pos, rng, walk, sw) {
        Heading::Stand => stand,
        Heading::Toward { next, .. } => match (next - pos).try_normalize(1e-9) {
            Some(dir) => Intent {
                desired: dir * walk.speed,
                dir,
                standing: false,
            },
            None => stand,
        },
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

/// What step 3 reads besides the scratch buffers: the model, the floor, the robot (position
/// and velocity) and how people give way to it.
struct ForceEnv<'a> {
    p: &'a SocialForceParams,
    model: &'a SocialForceModel,
    map: &'a FloorMap,
    robot: Option<(Vec2, Vec2)>,
    robot_radius: f64,
    give_way: GiveWay,
    dt: f64,
}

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
    s.clear();

    // 1. Goals.
    let mut fastest: f64 = 0.0;
    for (person, pose, vel, rng, walk, sw) in list.iter_mut() {
        let ctx = FollowContext {
            cfg,
            map: &map,
            grid: &grid,
            dt,
            replan_after_s: p.replan_after_s,
            waypoint_radius: p.waypoint_radius,
        };
        let intent = plan_step(&ctx, person, pose, PlanState { rng, walk, sw });
        fastest = fastest.max(s.record(p, pose, vel, walk.speed, intent));
    }

    // 2. Neighbours.
    s.rebuild_neighbours(p, &map, fastest);

    // 3. Forces and integration.
    let robot = robot.single().ok().map(|(pose, v)| {
        (
            pose.position(),
            Vec2::new(pose.theta.cos(), pose.theta.sin()) * v.v,
        )
    });
    let env = ForceEnv {
        p,
        model: &model,
        map: &map,
        robot,
        robot_radius: scenario.0.robot.footprint_radius,
        give_way: GiveWay {
            distance: p.give_way_m,
            half_fov: p.give_way_fov_deg.to_radians() / 2.0,
        },
        dt,
    };
    for (i, (person, pose, vel, _, _, _)) in list.iter_mut().enumerate() {
        let f = force::driving(p, s.vel[i], s.desired[i]);
        if s.standing[i] {
            let v = force::integrate(s.vel[i], f, dt, s.v_max[i]);
            vel.x = v.x;
            vel.y = v.y;
            continue;
        }
        let v = walking_velocity(&env, s, i, person.radius, f);
        vel.x = v.x;
        vel.y = v.y;
        if v.norm() > 0.05 {
            pose.theta = v.y.atan2(v.x);
        }
    }
}

impl SocialForceScratch {
    /// Empties the per-tick buffers (the neighbour grid is kept and rebuilt).
    fn clear(&mut self) {
        self.walkers.clear();
        self.vel.clear();
        self.desired.clear();
        self.standing.clear();
        self.v_max.clear();
        self.centres.clear();
    }

    /// Step 1's record of one person with `pose`, velocity `vel`, leg speed `speed` and
    /// `intent`: its walker, velocity, desired velocity, standing flag, speed cap and
    /// ellipse centre. Returns its speed.
    #[inline]
    fn record(
        &mut self,
        p: &SocialForceParams,
        pose: &Pose2,
        vel: &PlanarVelocity,
        speed: f64,
        intent: Intent,
    ) -> f64 {
        let v = Vec2::new(vel.x, vel.y);
        let norm = v.norm();
        self.walkers.push(Walker {
            pos: pose.position(),
            dir: intent.dir,
        });
        self.vel.push(v);
        self.desired.push(intent.desired);
        self.standing.push(intent.standing);
        self.v_max.push(p.max_speed_factor * speed);
        self.centres.push(pose.position() + v * (0.5 * p.step_time));
        norm
    }

    /// Step 2: buckets the ellipse centres in the neighbour grid, remade when the cell size
    /// changes; `fastest` is the highest speed this tick.
    fn rebuild_neighbours(&mut self, p: &SocialForceParams, map: &FloorMap, fastest: f64) {
        // A person's potential reaches at most `cell` from its ellipse's centre.
        let half_step = 0.5 * fastest * p.step_time;
        let cell = (p.cutoff * p.cutoff + half_step * half_step).sqrt();
        if (self.grid.cell_size() - cell).abs() > 1e-9 {
            self.grid = NeighbourGrid::new(map.origin, map.size, cell);
        }
        self.grid.rebuild(&self.centres);
    }
}

/// Step 3 for walking person `i` of radius `radius`: adds the neighbours', walls', floor
/// edges' and robot's forces to the driving force `f`, integrates, and stops to give way to
/// the robot. Returns the new velocity.
#[inline]
fn walking_velocity(
    env: &ForceEnv<'_>,
    s: &SocialForceScratch,
    i: usize,
    radius: f64,
    mut f: Vec2,
) -> Vec2 {
    let p = env.p;
    let me = s.walkers[i];
    s.grid.for_each_near(me.pos, |j| {
        if j != i {
            f += force::repulsion(p, &me, s.walkers[j].pos, s.vel[j], 0.0, 1.0);
        }
    });
    f = add_wall_forces(env, me.pos, f);
    if let Some((rp, rv)) = env.robot
        && p.robot_avoidance > 0.0
    {
        let shift = (env.robot_radius - radius).max(0.0);
        f += force::repulsion(p, &me, rp, rv, shift, p.robot_avoidance);
    }
    let mut v = force::integrate(s.vel[i], f, env.dt, s.v_max[i]);
    if let Some((rp, _)) = env.robot
        && env
            .give_way
            .must_stop(me.pos, radius, v, rp, env.robot_radius)
    {
        v = Vec2::zeros();
    }
    v
}

/// Adds to `f` the forces of the solids near `pos` and, when they repel, of the floor's
/// edges, in that order.
#[inline]
fn add_wall_forces(env: &ForceEnv<'_>, pos: Vec2, mut f: Vec2) -> Vec2 {
    let p = env.p;
    let map = env.map;
    for k in env.model.walls.near(pos) {
        let q = map.solids[k].footprint.closest_point(pos);
        f += force::wall(p, pos, q);
    }
    if env.model.edges_repel {
        let (lo, hi) = (map.origin, map.upper());
        for q in [
            Vec2::new(lo.x, pos.y),
            Vec2::new(hi.x, pos.y),
            Vec2::new(pos.x, lo.y),
            Vec2::new(pos.x, hi.y),
        ] {
            f += force::wall(p, pos, q);
        }
    }
    f
}
