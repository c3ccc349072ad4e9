//! Flows (`people.flows`): people who enter the floor at a seeded rate in a source region,
//! walk to a sink region and leave the floor there, at most `cap` of a flow at once.
//!
//! Each flow owns a pool of `cap` person entities, made once with the world (person indices
//! after the `people.count` random walkers and the routes' people, flow by flow). A pooled
//! person off the floor is *parked*: its [`Person`] is kept in [`Parked`] instead, its body
//! waits at [`parking_spot`], and so every system that queries
//! `Person` (models, sensors' bodies, metrics, the Env's truth) sees only the people on the
//! floor, with no filter to remember. Every pooled person is parked at each reset.
//!
//! Streams: a flow's arrival times and entry points come from `people.flows.<k>`; arrival `n`
//! of flow `k` walks with the stream `people.flows.<k>.<n>` (its points in regions, its speeds,
//! its pauses) and looks like `people.flows.<k>.<n>.look`. No other stream sees a flow's draws,
//! so adding a flow leaves every other person's draws as they were.
//!
//! Arrivals are a Poisson process of rate `per_minute`; each is `group` people, who enter
//! together in lanes across the way to their next waypoint and share the arrival's stream, so
//! they walk abreast as a route's group does. An arrival that finds too few of its flow's
//! people parked (the cap counts people), or no spot in the source within [`ENTRY_TRIES`]
//! draws where every member is clear of people, the robot and solids, waits and enters at the
//! first control step with room: arrivals are delayed, never lost. A person leaves once it
//! reaches its sink point (its route is done).
//!
//! At each reset, after the other people are placed, a flow's `initial` arrivals are put at
//! points drawn along its route from `people.flows.<k>.initial`, walking on to the sink; the
//! `i`-th walks and looks by `people.flows.<k>.initial.<i>`.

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

use super::routes::{RouteWalk, lane_spot, nominal_point};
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

/// [`PeopleSystems::Enter`](crate::schedule::PeopleSystems::Enter) at reset (scenarios with
/// flows): each flow's `initial` arrivals are put on the floor at points drawn along its route
/// (from `people.flows.<k>.initial`), clear of the robot and the people placed before them,
/// walking on to the sink. An initial arrival that finds no room in [`ENTRY_TRIES`] draws is
/// left out of that episode.
pub fn populate_flows(world: &mut World) {
    let scenario = Arc::clone(&world.resource::<ScenarioConfig>().0);
    let cfg = &scenario.people;
    if cfg.flows.iter().all(|f| f.initial == 0) {
        return;
    }
    let robot = robot_disc(world, &scenario);
    let streams = *world.resource::<RngStreams>();
    let clocks = std::mem::take(&mut world.resource_mut::<FlowClocks>().0);
    for (k, clock) in clocks.iter().enumerate() {
        let flow = &cfg.flows[k];
        if flow.initial == 0 {
            continue;
        }
        let mut rng = streams.stream(&format!("people.flows.{k}.initial"));
        let path = route_polyline(world, cfg, &clock.route);
        for i in 0..flow.initial {
            let Some(slots) = free_slots(world, k, flow.group) else {
                break;
            };
            let arrival = Arrival::Initial(i);
            let draw = |rng: &mut SimRng| {
                let (at, leg) = along(&path, rng)?;
                Some((at, leg + 1))
            };
            if let Some((at, next)) = group_spot(world, cfg, (k, clock), &mut rng, robot, draw) {
                enter(world, cfg, (k, clock), arrival, (&slots, at, next));
            }
        }
    }
    world.resource_mut::<FlowClocks>().0 = clocks;
}

/// Who an arrival of a flow is: the `n`-th to enter at the source in the episode, or the
/// `i`-th of the people already on the floor at the start.
#[derive(Debug, Clone, Copy)]
enum Arrival {
    Due(u32),
    Initial(u32),
}

impl Arrival {
    /// The stream its walk draws from (every member of a group the same).
    fn stream(self, k: usize) -> String {
        match self {
            Arrival::Due(n) => format!("people.flows.{k}.{n}"),
            Arrival::Initial(i) => format!("people.flows.{k}.initial.{i}"),
        }
    }

    /// The stream member `m`'s look draws from.
    fn look(self, k: usize, m: usize) -> String {
        match m {
            0 => format!("{}.look", self.stream(k)),
            m => format!("{}.look.{m}", self.stream(k)),
        }
    }

    /// Its number in the episode: the people on the floor at the start are `0..initial`, the
    /// arrivals at the source count on from `initial`.
    fn number(self, initial: u32) -> u32 {
        match self {
            Arrival::Due(n) => initial.saturating_add(n),
            Arrival::Initial(i) => i,
        }
    }
}

/// The nominal points of a flow's route (regions by their centres), in order.
fn route_polyline(world: &World, cfg: &PeopleConfig, route: &PersonRoute) -> Vec<Vec2> {
    let centre = world.resource::<FloorMap>().centre();
    route
        .waypoints
        .iter()
        .map(|w| nominal_point(cfg, w).unwrap_or(centre))
        .collect()
}

/// A point drawn uniformly along the polyline `path` (jittered across its leg by up to
/// [`ALONG_JITTER`]), and the leg it lies on.
fn along(path: &[Vec2], rng: &mut SimRng) -> Option<(Vec2, usize)> {
    let lengths: Vec<f64> = path.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
    let total: f64 = lengths.iter().sum();
    let mut s = rng.random::<f64>() * total;
    let side = rng.random_range(-ALONG_JITTER..=ALONG_JITTER);
    for (leg, &len) in lengths.iter().enumerate() {
        if s <= len && len > 0.0 {
            let d = (path[leg + 1] - path[leg]) / len;
            return Some((path[leg] + d * s + Vec2::new(-d.y, d.x) * side, leg));
        }
        s -= len;
    }
    None
}

/// How far across its leg an initial arrival may stand from the route's line, metres.
pub const ALONG_JITTER: f64 = 0.5;

/// The robot's position and footprint radius, when there is a robot.
fn robot_disc(world: &mut World, scenario: &crate::scenario::Scenario) -> Option<(Vec2, f64)> {
    let radius = scenario.robot.footprint_radius;
    world
        .query_filtered::<&Pose2, With<Robot>>()
        .iter(world)
        .next()
        .map(|p| (p.position(), radius))
}

/// [`PeopleSystems::Flows`](crate::schedule::PeopleSystems::Flows) each tick (scenarios with
/// flows): people whose route is done leave the floor, then every arrival that is due enters
/// while its flow has room under its cap for the arrival's group and its source has room.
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
    let robot = robot_disc(world, &scenario);
    let mut clocks = std::mem::take(&mut world.resource_mut::<FlowClocks>().0);
    for (k, clock) in clocks.iter_mut().enumerate() {
        let flow = &cfg.flows[k];
        let region = cfg.regions.get(&flow.from);
        let draw = |rng: &mut SimRng| {
            let region = region?;
            let at = Vec2::new(
                crate::rng::draw_range(rng, (region.min.0, region.max.0)),
                crate::rng::draw_range(rng, (region.min.1, region.max.1)),
            );
            Some((at, 1))
        };
        while clock.next_s <= now && flow.limit.is_none_or(|l| clock.entered < l) {
            let Some(slots) = free_slots(world, k, flow.group) else {
                break;
            };
            // The clock's stream draws the entry points; the clock itself is read alongside.
            let mut rng = clock.rng.clone();
            let spot = group_spot(world, cfg, (k, clock), &mut rng, robot, draw);
            clock.rng = rng;
            let Some((at, next)) = spot else {
                break;
            };
            let arrival = Arrival::Due(clock.entered);
            enter(world, cfg, (k, clock), arrival, (&slots, at, next));
            clock.entered += 1;
            clock.next_s += interarrival(&mut clock.rng, flow.per_minute);
        }
    }
    world.resource_mut::<FlowClocks>().0 = clocks;
}

/// Flow `k`'s `n` parked people of lowest index, when the flow has that many off the floor
/// (the people on the floor stay within its cap).
fn free_slots(world: &mut World, k: usize, n: u32) -> Option<Vec<Entity>> {
    let mut parked: Vec<(usize, Entity)> = world
        .query::<(Entity, &FlowMember, &Parked)>()
        .iter(world)
        .filter(|(_, m, _)| m.flow == k)
        .map(|(e, _, p)| (p.0.index, e))
        .collect();
    if parked.len() < n as usize {
        return None;
    }
    parked.sort_unstable();
    Some(parked.iter().take(n as usize).map(|&(_, e)| e).collect())
}

/// A group point for flow `k` from `draw` (a point and the waypoint to head for) where every
/// member's lane spot is free of solids, of the people on the floor and of the robot, in at
/// most [`ENTRY_TRIES`] draws.
fn group_spot(
    world: &mut World,
    cfg: &PeopleConfig,
    (k, clock): (usize, &FlowClock),
    rng: &mut SimRng,
    robot: Option<(Vec2, f64)>,
    draw: impl Fn(&mut SimRng) -> Option<(Vec2, usize)>,
) -> Option<(Vec2, usize)> {
    let people: Vec<(Vec2, f64)> = world
        .query::<(&Person, &Pose2)>()
        .iter(world)
        .map(|(p, pose)| (pose.position(), p.radius))
        .collect();
    let map = world.resource::<FloorMap>();
    let r = cfg.radius;
    let group = cfg.flows[k].group as usize;
    (0..ENTRY_TRIES).find_map(|_| {
        let (at, next) = draw(rng)?;
        let all_free = (0..group).all(|m| {
            let p = lane_spot(cfg, &clock.route, (m, next), at);
            let clear_of_people = people
                .iter()
                .all(|(q, qr)| (p - q).norm() >= r + qr + SPAWN_GAP);
            let clear_of_robot =
                robot.is_none_or(|(q, rr)| (p - q).norm() >= r + rr + ENTRY_ROBOT_GAP);
            clear_of_people && clear_of_robot && map.is_free(p, r + 0.05)
        });
        all_free.then_some((at, next))
    })
}

/// Puts the parked people `slots` on the floor as `arrival` of flow `k`, a group around `at`
/// heading for waypoint `next`.
fn enter(
    world: &mut World,
    cfg: &PeopleConfig,
    (k, clock): (usize, &FlowClock),
    arrival: Arrival,
    (slots, at, next): (&[Entity], Vec2, usize),
) {
    let streams = *world.resource::<RngStreams>();
    for (member, &e) in slots.iter().enumerate() {
        let Some(Parked(person)) = world.get::<Parked>(e).copied() else {
            continue;
        };
        let (route, heading) = RouteWalk::enter(
            cfg,
            Arc::clone(&clock.route),
            (k, arrival.number(cfg.flows[k].initial)),
            (member, next),
            (streams.stream(&arrival.stream(k)), at),
        );
        let spot = lane_spot(cfg, &clock.route, (member, next), at);
        let pose = Pose2 {
            x: spot.x,
            y: spot.y,
            theta: heading,
        };
        let look = world.get::<PersonLook>(e).is_some().then(|| {
            let mut rng = streams.stream(&arrival.look(k, member));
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
            .set_person_position(person.index, spot);
    }
}
