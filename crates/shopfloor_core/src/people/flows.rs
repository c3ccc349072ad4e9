//! Flows (`people.flows`): people who enter the floor at a seeded rate in a source region,
//! walk to a sink region and leave the floor there, at most `cap` of a flow at once.
//!
//! Each flow owns a pool of `cap` person entities, made once with the world (person indices
//! after the `people.count` random walkers and the routes' people, flow by flow). A pooled
//! person off the floor is *parked*: its [`Person`] is kept in [`Parked`] instead, its body
//! waits at [`parking_spot`](crate::physics::parking_spot), and so every system that queries
//! `Person` (models, sensors' bodies, metrics, the Env's truth) sees only the people on the
//! floor, with no filter to remember. Every pooled person is parked at each reset.
//!
//! Streams: a flow's arrival times and entry points come from `people.flows.<k>`; arrival `n`
//! of flow `k` walks with the stream `people.flows.<k>.<n>` (its points in regions, its speeds,
//! its pauses) and looks like `people.flows.<k>.<n>.look`. No other stream sees a flow's draws,
//! so adding a flow leaves every other person's draws as they were.
//!
//! Arrivals are a Poisson process of rate `per_minute`. An arrival that finds its flow at the
//! cap, or finds no free spot in the source within [`ENTRY_TRIES`] draws (people, the robot
//! or solids in the way), waits and enters at the first control step with room: arrivals are
//! delayed, never lost. A person leaves once it reaches its sink point (its route is done).

use std::sync::Arc;

use bevy_ecs::prelude::*;
use rand::RngExt;

use crate::components::{PlanarVelocity, Pose2, Robot, ScenarioConfig, SimClock};
use crate::floor_map::FloorMap;
use crate::geometry::Vec2;
use crate::person_look::{PersonLook, draw_look};
use crate::physics::{Physics, parking_spot};
use crate::rng::{RngStreams, SimRng};
use crate::scenario::{PeopleConfig, PersonRoute};

use super::routes::RouteWalk;
use super::{Person, PersonRng, SPAWN_GAP, Walk};

/// Draws for a free entry point in a source region per control step before the arrival waits.
pub const ENTRY_TRIES: usize = 50;

/// The surface gap a person entering keeps from the robot's body, metres: nobody steps out of
/// a door onto the robot.
pub const ENTRY_ROBOT_GAP: f64 = 0.3;

/// Which flow a pooled person belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Component)]
pub struct FlowMember {
    /// Index into `people.flows`.
    pub flow: usize,
}

/// A pooled person off the floor: its [`Person`], kept aside so no query over `Person` sees it.
#[derive(Debug, Clone, Copy, PartialEq, Component)]
pub struct Parked(pub Person);

/// One flow's clock for the episode.
#[derive(Debug, Clone)]
struct FlowClock {
    rng: SimRng,
    /// When the next arrival comes (it may already be due and waiting), seconds.
    next_s: f64,
    /// Arrivals that entered so far this episode.
    entered: u32,
    /// The flow's route, shared by its people.
    route: Arc<PersonRoute>,
}

/// The flows' clocks for the episode (one per `people.flows` entry).
#[derive(Debug, Clone, Default, Resource)]
pub struct FlowClocks(Vec<FlowClock>);

impl FlowClocks {
    /// How many people flow `k` has brought onto the floor this episode.
    pub fn entered(&self, k: usize) -> u32 {
        self.0.get(k).map_or(0, |c| c.entered)
    }
}

/// Seconds to the next arrival of a Poisson process of `per_minute` arrivals a minute.
fn interarrival(rng: &mut SimRng, per_minute: f64) -> f64 {
    let u: f64 = rng.random();
    -(1.0 - u).ln() * 60.0 / per_minute
}

/// Takes person `e` off the floor: `Person` into [`Parked`], its pose and body to its parking
/// spot, still, with a fresh walk.
fn park(world: &mut World, e: Entity) {
    let Some(person) = world.get::<Person>(e).copied() else {
        return;
    };
    let spot = parking_spot(person.index);
    let mut entity = world.entity_mut(e);
    entity.remove::<Person>().insert((
        Parked(person),
        Pose2 {
            x: spot.x,
            y: spot.y,
            theta: 0.0,
        },
        PlanarVelocity::default(),
        Walk::default(),
    ));
    world.resource_mut::<Physics>().park_person(person.index);
}

/// `ResetSystems::Populate` (scenarios with flows): parks every pooled person and restarts the
/// flows' clocks from their streams.
pub fn reset_flows(world: &mut World) {
    let present: Vec<Entity> = world
        .query_filtered::<Entity, (With<FlowMember>, With<Person>)>()
        .iter(world)
        .collect();
    for e in present {
        park(world, e);
    }
    let cfg = world.resource::<ScenarioConfig>().0.people.clone();
    let streams = *world.resource::<RngStreams>();
    let clocks = cfg
        .flows
        .iter()
        .enumerate()
        .map(|(k, f)| {
            let mut rng = streams.stream(&format!("people.flows.{k}"));
            let next_s = f.start_s + interarrival(&mut rng, f.per_minute);
            FlowClock {
                rng,
                next_s,
                entered: 0,
                route: Arc::new(cfg.flow_route(k)),
            }
        })
        .collect();
    world.insert_resource(FlowClocks(clocks));
}

/// [`PeopleSystems::Flows`](crate::schedule::PeopleSystems::Flows) each tick (scenarios with
/// flows): people whose route is done leave the floor, then every arrival that is due enters
/// while its flow is under its cap and its source has room.
pub fn flow_people(world: &mut World) {
    let leaving: Vec<Entity> = world
        .query_filtered::<(Entity, &Walk), (With<FlowMember>, With<Person>)>()
        .iter(world)
        .filter(|(_, w)| w.route.as_ref().is_some_and(|r| r.done))
        .map(|(e, _)| e)
        .collect();
    for e in leaving {
        park(world, e);
    }
    let now = world.resource::<SimClock>().time;
    let scenario = Arc::clone(&world.resource::<ScenarioConfig>().0);
    let cfg = &scenario.people;
    let robot = {
        let radius = scenario.robot.footprint_radius;
        world
            .query_filtered::<&Pose2, With<Robot>>()
            .iter(world)
            .next()
            .map(|p| (p.position(), radius))
    };
    let mut clocks = std::mem::take(&mut world.resource_mut::<FlowClocks>().0);
    for (k, clock) in clocks.iter_mut().enumerate() {
        let flow = &cfg.flows[k];
        while clock.next_s <= now && flow.limit.is_none_or(|l| clock.entered < l) {
            let Some(slot) = free_slot(world, k) else {
                break;
            };
            let Some(at) = entry_point(world, cfg, k, &mut clock.rng, robot) else {
                break;
            };
            enter(world, cfg, slot, clock, (k, at));
            clock.entered += 1;
            clock.next_s += interarrival(&mut clock.rng, flow.per_minute);
        }
    }
    world.resource_mut::<FlowClocks>().0 = clocks;
}

/// Flow `k`'s parked person of lowest index, when the flow is under its cap.
fn free_slot(world: &mut World, k: usize) -> Option<Entity> {
    world
        .query::<(Entity, &FlowMember, &Parked)>()
        .iter(world)
        .filter(|(_, m, _)| m.flow == k)
        .min_by_key(|(_, _, p)| p.0.index)
        .map(|(e, _, _)| e)
}

/// A free point of flow `k`'s source, clear of the people on the floor and the robot, in at
/// most [`ENTRY_TRIES`] draws.
fn entry_point(
    world: &mut World,
    cfg: &PeopleConfig,
    k: usize,
    rng: &mut SimRng,
    robot: Option<(Vec2, f64)>,
) -> Option<Vec2> {
    let region = cfg.regions.get(&cfg.flows[k].from)?;
    let people: Vec<(Vec2, f64)> = world
        .query::<(&Person, &Pose2)>()
        .iter(world)
        .map(|(p, pose)| (pose.position(), p.radius))
        .collect();
    let map = world.resource::<FloorMap>();
    let r = cfg.radius;
    (0..ENTRY_TRIES).find_map(|_| {
        let p = Vec2::new(
            crate::rng::draw_range(rng, (region.min.0, region.max.0)),
            crate::rng::draw_range(rng, (region.min.1, region.max.1)),
        );
        let clear_of_people = people
            .iter()
            .all(|(q, qr)| (p - q).norm() >= r + qr + SPAWN_GAP);
        let clear_of_robot = robot.is_none_or(|(q, rr)| (p - q).norm() >= r + rr + ENTRY_ROBOT_GAP);
        (clear_of_people && clear_of_robot && map.is_free(p, r + 0.05)).then_some(p)
    })
}

/// Puts parked person `e` on the floor at `at` as the next arrival of flow `k`.
fn enter(
    world: &mut World,
    cfg: &PeopleConfig,
    e: Entity,
    clock: &FlowClock,
    (k, at): (usize, Vec2),
) {
    let Some(Parked(person)) = world.get::<Parked>(e).copied() else {
        return;
    };
    let streams = *world.resource::<RngStreams>();
    let arrival = clock.entered;
    let (route, heading) =
        RouteWalk::enter(cfg, &streams, Arc::clone(&clock.route), (k, arrival), at);
    let pose = Pose2 {
        x: at.x,
        y: at.y,
        theta: heading,
    };
    let look = world.get::<PersonLook>(e).is_some().then(|| {
        let mut rng = streams.stream(&format!("people.flows.{k}.{arrival}.look"));
        PersonLook::new(draw_look(&cfg.appearance, &mut rng), heading)
    });
    let mut entity = world.entity_mut(e);
    entity.remove::<Parked>().insert((
        person,
        pose,
        PlanarVelocity::default(),
        PersonRng(streams.stream(&format!("people.{}", person.index))),
        Walk {
            route: Some(Box::new(route)),
            ..Walk::default()
        },
    ));
    if let Some(look) = look {
        entity.insert(look);
    }
    world
        .resource_mut::<Physics>()
        .set_person_position(person.index, at);
}
