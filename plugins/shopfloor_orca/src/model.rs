//! The `orca` model as an ECS system in `SimSystems::Move`: each person's preferred velocity
//! comes from its goal and path ([`crate::walk`]); ORCA turns everyone's preferred velocity
//! into a collision-free one at once, from the positions and velocities at the start of the
//! tick (so the visiting order does not matter), with the floor's solids as obstacles and,
//! with `robot_visible`, the robot as an agent that does not reciprocate. The physics step
//! then moves people with the new velocities and stops them before any solid.

use bevy_ecs::prelude::*;
use shopfloor_core::components::{
    BodyVelocity, PlanarVelocity, Pose2, Robot, ScenarioConfig, SimClock,
};
use shopfloor_core::floor_map::FloorMap;
use shopfloor_core::geometry::Vec2;
use shopfloor_core::people::{GiveWay, PeopleGrid, Person, PersonRng, Walk};
use shopfloor_crowd::orca::{Agent, Obstacles, OrcaSolver};

use crate::params::OrcaModelParams;
use shopfloor_core::people::kit::FollowContext;

use crate::walk::{OrcaWalker, WalkState, preferred_velocity};

/// The model's parameters and the floor's solids as ORCA obstacles.
#[derive(Resource)]
pub struct OrcaModel {
    /// Parameters from `people.params`.
    pub params: OrcaModelParams,
    /// Walls, boxes (polygons), cylinders and posts (discs), and the floor's edges when no
    /// perimeter wall stands there.
    pub obstacles: Obstacles,
}

impl OrcaModel {
    /// The model for a floor whose people walk at most `top_speed`.
    pub fn new(
        params: OrcaModelParams,
        map: &FloorMap,
        edges: bool,
        top_speed: f64,
        radius: f64,
    ) -> Self {
        let reach = params.orca.time_horizon_obst * top_speed + radius + 0.5;
        Self {
            params,
            obstacles: Obstacles::from_floor_map(map, edges, reach),
        }
    }
}

/// The solver and buffers, reused from tick to tick.
#[derive(Resource, Default)]
pub struct OrcaScratch {
    solver: OrcaSolver,
    agents: Vec<Agent>,
    out: Vec<Vec2>,
}

/// `ResetSystems::Clear`: forgets the last episode's progress (the walker kit's).
pub use shopfloor_core::people::kit::reset_progress as reset_walkers;

/// An `orca` walker's components.
type WalkerState<'a> = (
    &'a Person,
    &'a mut Pose2,
    &'a mut PlanarVelocity,
    &'a mut PersonRng,
    &'a mut Walk,
    &'a mut OrcaWalker,
);

/// `SimSystems::Move`: the ORCA model for every person.
#[expect(
    clippy::too_many_arguments,
    reason = "a bevy system: each parameter is one resource or query it uses"
)]
pub fn orca_step(
    scenario: Res<ScenarioConfig>,
    map: Res<FloorMap>,
    grid: Res<PeopleGrid>,
    clock: Res<SimClock>,
    model: Res<OrcaModel>,
    mut scratch: ResMut<OrcaScratch>,
    robot: Query<(&Pose2, &BodyVelocity), With<Robot>>,
    mut people: Query<WalkerState, Without<Robot>>,
) {
    let p = &model.params;
    let cfg = &scenario.0.people;
    let dt = clock.control_period;
    let mut list: Vec<_> = people.iter_mut().collect();
    list.sort_by_key(|t| t.0.index);
    let s = &mut *scratch;
    s.solver.params = p.orca;
    s.agents.clear();
    let ctx = FollowContext {
        cfg,
        map: &map,
        grid: &grid,
        dt,
        replan_after_s: p.replan_after_s,
        waypoint_radius: p.waypoint_radius,
    };
    for (person, pose, vel, rng, walk, walker) in list.iter_mut() {
        let preferred = preferred_velocity(&ctx, person, pose, WalkState { rng, walk, walker });
        s.agents.push(Agent {
            position: pose.position(),
            velocity: Vec2::new(vel.x, vel.y),
            preferred,
            radius: person.radius,
            // A standing person still steps aside at its walking speed.
            max_speed: walk.speed.max(cfg.speed.0).max(0.0),
            responsive: true,
        });
    }
    let robot = robot.single().ok().map(|(pose, v)| {
        let heading = Vec2::new(pose.theta.cos(), pose.theta.sin());
        (pose.position(), heading * v.v)
    });
    let robot_radius = scenario.0.robot.footprint_radius;
    if p.robot_visible
        && let Some((position, velocity)) = robot
    {
        s.agents.push(Agent {
            position,
            velocity,
            preferred: velocity,
            radius: robot_radius,
            max_speed: velocity.norm(),
            responsive: false,
        });
    }
    s.solver.step(&s.agents, &model.obstacles, dt, &mut s.out);
    let give_way = GiveWay {
        distance: p.give_way_m,
        half_fov: p.give_way_fov_deg.to_radians() / 2.0,
    };
    for (i, (person, pose, vel, _, _, _)) in list.iter_mut().enumerate() {
        let mut v = s.out[i];
        if let Some((rp, _)) = robot
            && give_way.must_stop(pose.position(), person.radius, v, rp, robot_radius)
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
