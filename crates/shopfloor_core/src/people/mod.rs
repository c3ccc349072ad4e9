//! People on the floor: upright cylinders moved kinematically through rapier (the physics step
//! never moves one into a wall, obstacle or post, nor off the floor), spawned in free space from
//! their own seeded streams, and two built-in motion models selected by `people.model`:
//!
//! - `random_walk` (the paper's): random waypoints in free space (inside `people.spawn_regions`
//!   when there are any) reached along planned paths, a speed drawn per leg from `people.speed`,
//!   a pause from `people.pause_s` at each waypoint, and re-planning to a new waypoint when
//!   blocked for `replan_after_s` (param, default 1 s).
//! - `worker`: walks between workstations and dwells beside a station's left post (outside the
//!   opening the robot drives through) for a time drawn from `dwell_s_min`..`dwell_s_max`
//!   (params, defaults 5 and 20 s), as operators do; re-plans when blocked like `random_walk`.
//!
//! Both see the robot only when asked to: with `give_way_m` above 0 (param, default 0, the
//! paper's blind walkers), a walker stands still while the robot's body is less than
//! `give_way_m` ahead of its own (surface gap) within its field of view `give_way_fov_deg`
//! (param, default 120°, centred on the walking direction), and after `replan_after_s` of
//! waiting walks elsewhere, as people on a shop floor let a robot pass. A walker never sees
//! the robot behind or beside it, and the robot still hits a walker it drives into.
//!
//! Authored people (`people.routes`, see [`routes`]) walk their routes under whichever model
//! the scenario names; the models plan their legs with [`plan_next_leg`] and pause with
//! [`arrival_pause`], which is what an outside model calls too. People of `people.flows` (see
//! [`flows`]) enter and leave the floor during an episode and walk routes the same way; off
//! the floor they carry [`flows::Parked`] instead of [`Person`], so a model's query over
//! `Person` sees only the people on the floor. A model that keeps per-person state of its own
//! should key it on the point it is walking to (as `social_force` and `orca` do), since a
//! flow's entity is reused by later arrivals.
//!
//! A parameter the model does not know is a build error naming `people.params.<name>`.
//! Outside plugins add more models by registering a name with
//! [`SimBuilder::register_pedestrian_model`] and setting `PlanarVelocity` in `SimSystems::Move`
//! for people whose scenario model is theirs (see `shopfloor_social_force`); they reuse
//! [`kit`] (set-up, per-person state, parameter errors), [`sample_free_position`],
//! [`PeopleGrid`], [`check_params`] and [`draw_range`].
//!
//! Spawning never puts bodies on top of each other: people keep [`SPAWN_GAP`] from each other
//! and the robot and clear every solid; a floor too crowded for that within [`SPAWN_TRIES`]
//! draws per person fails the reset with an error naming `people.count` (validation already
//! rejects counts beyond what random placement can reach, see docs/scenario.md).

pub mod flows;
pub mod kit;
pub mod routes;

use std::sync::Arc;

use bevy_ecs::prelude::*;
use rand::RngExt;

use crate::components::{PlanarVelocity, Pose2, ResetFailure, Robot, ScenarioConfig, SimClock};
use crate::floor_map::FloorMap;
use crate::geometry::Vec2;
use crate::person_look::{PersonLook, draw_look};
use crate::planning::ClearanceGrid;
use crate::rng::{RngStreams, SimRng, derive_rng};
use crate::scenario::PeopleConfig;
use crate::schedule::{Plugin, ResetSystems, SimBuilder, SimSystems};

pub use crate::components::Person;
pub use routes::{RouteWalk, arrival_pause, plan_next_leg};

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
    /// Where an authored person is on its route (`None` for the random walkers).
    pub route: Option<Box<RouteWalk>>,
}

/// The people the built-in models move, with their walking state (never the robot).
pub type Walkers<'w, 's> = Query<
    'w,
    's,
    (
        &'static Person,
        &'static mut Pose2,
        &'static mut PlanarVelocity,
        &'static mut PersonRng,
        &'static mut Walk,
    ),
    Without<Robot>,
>;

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
        if cfg.total() == 0 {
            return;
        }
        let problems = match cfg.model.as_str() {
            "random_walk" => check_random_walk(&cfg),
            "worker" => check_worker(&cfg),
            _ => Vec::new(),
        };
        for p in problems {
            sim.fail(p);
        }
        let map = sim.world().resource::<FloorMap>().clone();
        sim.insert_resource(PeopleGrid(Arc::new(ClearanceGrid::for_radius(
            &map,
            crate::planning::grid_resolution(map.size),
            cfg.radius,
        ))));
        let pooled = flow_slots(&cfg);
        let first_pooled = cfg.total() as usize - pooled.len();
        for index in 0..cfg.total() as usize {
            let mut person = sim.world_mut().spawn((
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
            if let Some(&flow) = index.checked_sub(first_pooled).and_then(|i| pooled.get(i)) {
                person.insert(flows::FlowMember { flow });
            }
        }
        if !pooled.is_empty() {
            sim.init_resource::<flows::FlowClocks>().add_flow_systems(
                flows::flow_people,
                flows::reset_flows,
                flows::populate_flows,
            );
        }
        sim.add_reset_systems(ResetSystems::Populate, place_people);
        if cfg.appearance.is_human() {
            let entities: Vec<Entity> = sim
                .world_mut()
                .query_filtered::<Entity, With<Person>>()
                .iter(sim.world())
                .collect();
            let look = PersonLook::new(
                draw_look(&cfg.appearance, &mut derive_rng(0, 0, "unseeded")),
                0.0,
            );
            for e in entities {
                sim.world_mut().entity_mut(e).insert(look);
            }
            sim.add_reset_systems(ResetSystems::Populate, draw_looks.after(place_people));
            // After the physics moved people, so the gait follows the velocity they really had.
            sim.add_systems(SimSystems::Mission, advance_gait);
        }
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

/// The flow of each pooled person, in person-index order after the `people.count` random
/// walkers and the routes' people: flow 0's `cap` people, then flow 1's, and so on.
pub fn flow_slots(cfg: &PeopleConfig) -> Vec<usize> {
    cfg.flows
        .iter()
        .enumerate()
        .flat_map(|(k, f)| std::iter::repeat_n(k, f.cap as usize))
        .collect()
}

/// A model parameter, or its default.
pub fn param(cfg: &PeopleConfig, name: &str, default: f64) -> f64 {
    cfg.params.get(name).copied().unwrap_or(default)
}

/// Checks `people.params` against the parameter names a model knows: one message per unknown
/// name, naming `people.params.<name>`, the model and the names it knows.
pub fn check_params(cfg: &PeopleConfig, known: &[&str]) -> Vec<String> {
    cfg.params
        .keys()
        .filter(|k| !known.contains(&k.as_str()))
        .map(|k| {
            format!(
                "people.params.{k}: unknown parameter of pedestrian model `{}` (known: {})",
                cfg.model,
                known.join(", ")
            )
        })
        .collect()
}

/// Parameters of `random_walk`.
pub const RANDOM_WALK_PARAMS: &[&str] = &["replan_after_s", "give_way_m", "give_way_fov_deg"];
/// Parameters of `worker`.
pub const WORKER_PARAMS: &[&str] = &[
    "replan_after_s",
    "dwell_s_min",
    "dwell_s_max",
    "give_way_m",
    "give_way_fov_deg",
];

/// How walkers of the built-in models give way to the robot (`give_way_m`,
/// `give_way_fov_deg`); `distance` 0 means they do not see it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GiveWay {
    /// Surface gap to the robot below which a walker that sees it stands still, metres.
    pub distance: f64,
    /// Half the field of view, radians.
    pub half_fov: f64,
}

impl GiveWay {
    /// The parameters of `cfg`, or their defaults (0 m: blind; 120°).
    pub fn from_config(cfg: &PeopleConfig) -> Self {
        Self {
            distance: param(cfg, "give_way_m", 0.0),
            half_fov: param(cfg, "give_way_fov_deg", 120.0).to_radians() / 2.0,
        }
    }

    /// Whether a walker at `me` (body radius `radius`) heading along `velocity` must stop for
    /// a robot at `robot` with footprint radius `robot_radius`.
    pub fn must_stop(
        &self,
        me: Vec2,
        radius: f64,
        velocity: Vec2,
        robot: Vec2,
        robot_radius: f64,
    ) -> bool {
        if self.distance <= 0.0 {
            return false;
        }
        let speed = velocity.norm();
        let to_robot = robot - me;
        let dist = to_robot.norm();
        if speed <= 0.0 || dist - radius - robot_radius >= self.distance {
            return false;
        }
        if dist <= 1e-9 {
            return true;
        }
        let cos = velocity.dot(&to_robot) / (speed * dist);
        cos >= self.half_fov.cos()
    }
}

fn check_give_way(cfg: &PeopleConfig, out: &mut Vec<String>) {
    let d = param(cfg, "give_way_m", 0.0);
    if !(d >= 0.0 && d.is_finite()) {
        out.push(format!(
            "people.params.give_way_m: {d} is out of range: must be 0 (blind walkers) or more metres"
        ));
    }
    let fov = param(cfg, "give_way_fov_deg", 120.0);
    if !(fov > 0.0 && fov <= 360.0) {
        out.push(format!(
            "people.params.give_way_fov_deg: {fov} is out of range: must be above 0 and at most 360 degrees"
        ));
    }
}

fn check_replan(cfg: &PeopleConfig, out: &mut Vec<String>) {
    let r = param(cfg, "replan_after_s", 1.0);
    if r <= 0.0 {
        out.push(format!(
            "people.params.replan_after_s: {r} is out of range: must be above 0 seconds"
        ));
    }
}

fn check_random_walk(cfg: &PeopleConfig) -> Vec<String> {
    let mut out = check_params(cfg, RANDOM_WALK_PARAMS);
    check_replan(cfg, &mut out);
    check_give_way(cfg, &mut out);
    out
}

fn check_worker(cfg: &PeopleConfig) -> Vec<String> {
    let mut out = check_params(cfg, WORKER_PARAMS);
    check_replan(cfg, &mut out);
    check_give_way(cfg, &mut out);
    let (lo, hi) = (
        param(cfg, "dwell_s_min", 5.0),
        param(cfg, "dwell_s_max", 20.0),
    );
    if lo < 0.0 {
        out.push(format!(
            "people.params.dwell_s_min: {lo} is out of range: must be 0 seconds or more"
        ));
    } else if hi < lo {
        out.push(format!(
            "people.params.dwell_s_max: {hi} is below people.params.dwell_s_min = {lo}"
        ));
    }
    out
}

pub use crate::rng::draw_range;

/// Draws per person (and per waypoint) before giving up: bounded, so a floor too crowded to
/// hold everyone is an error rather than a hang.
pub const SPAWN_TRIES: usize = 20_000;

/// The gap spawning keeps between two people's bodies, and between a person and the robot,
/// metres.
pub const SPAWN_GAP: f64 = 0.1;

/// The rectangles people spawn in: `people.spawn_regions`, or the whole floor.
pub fn spawn_rects(cfg: &PeopleConfig, map: &FloorMap) -> Vec<(Vec2, Vec2)> {
    if cfg.spawn_regions.is_empty() {
        vec![(map.origin, map.upper())]
    } else {
        cfg.spawn_regions
            .iter()
            .map(|r| (Vec2::new(r.min.0, r.min.1), Vec2::new(r.max.0, r.max.1)))
            .collect()
    }
}

/// Draws a free position for a person from the spawn regions (or the whole floor), at least
/// `d` from every `(q, d)` of `avoid`, in at most [`SPAWN_TRIES`] draws; `None` when none was
/// found (the floor is too crowded).
pub fn try_sample_free_position(
    cfg: &PeopleConfig,
    map: &FloorMap,
    rng: &mut SimRng,
    avoid: &[(Vec2, f64)],
) -> Option<Vec2> {
    let regions = spawn_rects(cfg, map);
    let margin = cfg.radius + SPAWN_GAP / 2.0;
    for _ in 0..SPAWN_TRIES {
        let (lo, hi) = regions[rng.random_range(0..regions.len())];
        let p = Vec2::new(draw_range(rng, (lo.x, hi.x)), draw_range(rng, (lo.y, hi.y)));
        if map.is_free(p, margin) && avoid.iter().all(|(q, d)| (p - q).norm() >= *d) {
            return Some(p);
        }
    }
    None
}

/// A waypoint for a walker: [`try_sample_free_position`], or the floor's centre when no free
/// spot was drawn (a plan to it then fails and the walker tries again later).
pub fn sample_free_position(
    cfg: &PeopleConfig,
    map: &FloorMap,
    rng: &mut SimRng,
    avoid: &[(Vec2, f64)],
) -> Vec2 {
    try_sample_free_position(cfg, map, rng, avoid).unwrap_or_else(|| map.centre())
}

/// How close a person may spawn to the robot's start, centre to centre: `start_clearance`,
/// but never so close that the bodies touch.
pub fn robot_spawn_distance(cfg: &PeopleConfig, robot_radius: f64) -> f64 {
    cfg.start_clearance
        .max(cfg.radius * 2.0)
        .max(robot_radius + cfg.radius + SPAWN_GAP)
}

/// `ResetSystems::Populate`: reseeds each person's stream and places them in free space,
/// [`SPAWN_GAP`] apart and [`robot_spawn_distance`] from the robot. When someone cannot be
/// placed in [`SPAWN_TRIES`] draws, the episode fails with a [`ResetFailure`] naming
/// `people.count`, and the people not placed wait off the floor (never on top of anyone).
pub fn place_people(
    scenario: Res<ScenarioConfig>,
    map: Res<FloorMap>,
    streams: Res<RngStreams>,
    robot: Query<&Pose2, With<Robot>>,
    mut failure: ResMut<ResetFailure>,
    mut people: Walkers,
) {
    let cfg = &scenario.0.people;
    let near_robot = robot_spawn_distance(cfg, scenario.0.robot.footprint_radius);
    let mut avoid: Vec<(Vec2, f64)> = robot.iter().map(|p| (p.position(), near_robot)).collect();
    let mut sorted: Vec<_> = people.iter_mut().collect();
    sorted.sort_by_key(|(p, ..)| p.index);
    let random = (cfg.count as usize).min(sorted.len());
    // Authored people first, at their routes' starts (validation keeps those apart), so the
    // random walkers spawn clear of them; without routes nothing changes for the random ones.
    let slots = routes::authored_slots(cfg);
    let mut route_spots: Vec<(Vec2, f64)> = Vec::new();
    let mut current_route = None;
    for (person, pose, vel, rng, walk) in sorted[random..].iter_mut() {
        rng.0 = streams.stream(&format!("people.{}", person.index));
        **vel = PlanarVelocity::default();
        **walk = Walk::default();
        let Some(&slot) = slots.get(person.index - random) else {
            continue;
        };
        // A route's members are kept clear of the routes before theirs, not of each other
        // (their lanes keep them apart), so they all draw alike.
        if current_route != Some(slot.0) {
            avoid.append(&mut route_spots);
            current_route = Some(slot.0);
        }
        let (route_walk, spot, heading, wait) = RouteWalk::start(cfg, &map, &streams, slot, &avoid);
        **pose = Pose2 {
            x: spot.x,
            y: spot.y,
            theta: heading,
        };
        walk.pause_left = wait;
        walk.route = Some(Box::new(route_walk));
        route_spots.push((spot, cfg.radius * 2.0 + SPAWN_GAP));
    }
    avoid.append(&mut route_spots);
    let mut placed = 0;
    for (person, pose, vel, rng, walk) in sorted[..random].iter_mut() {
        rng.0 = streams.stream(&format!("people.{}", person.index));
        let spot = if placed == person.index {
            try_sample_free_position(cfg, &map, &mut rng.0, &avoid)
        } else {
            None
        };
        let p = match spot {
            Some(p) => {
                placed += 1;
                avoid.push((p, cfg.radius * 2.0 + SPAWN_GAP));
                p
            }
            None => off_floor_spot(cfg, person.index),
        };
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
    if placed < random {
        failure.0 = Some(crowded_message(cfg, placed, random, near_robot));
    }
}

/// `ResetSystems::Populate` (human bodies): each person's look for the episode, drawn from its
/// own stream `people.<index>.look` (so the walkers' motion does not depend on how they look),
/// standing and facing its spawn heading.
pub fn draw_looks(
    scenario: Res<ScenarioConfig>,
    streams: Res<RngStreams>,
    mut people: Query<(&Person, &Pose2, &mut PersonLook), Without<Robot>>,
) {
    let appearance = &scenario.0.people.appearance;
    for (person, pose, mut look) in &mut people {
        let mut rng = streams.stream(&format!("people.{}.look", person.index));
        *look = PersonLook::new(draw_look(appearance, &mut rng), pose.theta);
    }
}

/// `SimSystems::Mission` (human bodies): the gait follows each person's velocity.
pub fn advance_gait(
    scenario: Res<ScenarioConfig>,
    mut people: Query<(&PlanarVelocity, &mut PersonLook), Without<Robot>>,
) {
    let dt = scenario.0.timing.control_period;
    for (vel, mut look) in &mut people {
        look.advance(Vec2::new(vel.x, vel.y), dt);
    }
}

/// Where person `index` waits when it could not be placed: outside the floor, in a row.
fn off_floor_spot(cfg: &PeopleConfig, index: usize) -> Vec2 {
    let pitch = cfg.radius * 2.0 + SPAWN_GAP;
    Vec2::new(-1.0 - cfg.radius - pitch * index as f64, -1.0 - cfg.radius)
}

fn crowded_message(cfg: &PeopleConfig, placed: usize, count: usize, near_robot: f64) -> String {
    let area = match cfg.spawn_regions.len() {
        0 => "the free floor (people.spawn_regions is empty)".to_string(),
        1 => "people.spawn_regions[0]".to_string(),
        n => format!("people.spawn_regions (its {n} rectangles)"),
    };
    format!(
        "people.count: only {placed} of {count} people fit in {area}: person {placed} found no \
         free spot in {SPAWN_TRIES} draws (bodies of people.radius = {} m, {SPAWN_GAP} m apart, \
         {near_robot} m from the robot's start, clear of every solid); lower people.count or \
         people.radius, or enlarge the spawn area",
        cfg.radius
    )
}

/// The robot as the built-in walkers see it this tick (nothing when they are blind).
struct RobotInView {
    rule: GiveWay,
    robot: Option<(Vec2, f64)>,
}

impl RobotInView {
    fn new(
        cfg: &PeopleConfig,
        scenario: &ScenarioConfig,
        robot: &Query<&Pose2, With<Robot>>,
    ) -> Self {
        let rule = GiveWay::from_config(cfg);
        let robot = (rule.distance > 0.0)
            .then(|| robot.single().ok())
            .flatten()
            .map(|p| (p.position(), scenario.0.robot.footprint_radius));
        Self { rule, robot }
    }

    /// Stops a walker that must give way; its path stays, so waiting counts as being blocked.
    fn apply(&self, radius: f64, pose: &Pose2, vel: &mut PlanarVelocity) {
        if let Some((at, r)) = self.robot
            && self
                .rule
                .must_stop(pose.position(), radius, Vec2::new(vel.x, vel.y), at, r)
        {
            vel.x = 0.0;
            vel.y = 0.0;
        }
    }
}

/// Extra clearance over the body radius that the built-in models' planned paths keep, metres.
pub const PLAN_MARGIN: f64 = 0.05;
/// Clearance beyond the margin that the people's planner prefers, metres.
pub const PLAN_COMFORT: f64 = 0.3;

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
    robot: Query<&Pose2, With<Robot>>,
    mut people: Walkers,
) {
    let cfg = &scenario.0.people;
    let dt = clock.control_period;
    let replan_after = param(cfg, "replan_after_s", 1.0);
    let give_way = RobotInView::new(cfg, &scenario, &robot);
    let legs = Legs {
        cfg,
        map: &map,
        grid: &grid,
        dt,
    };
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
        legs.walk(
            person, &mut pose, &mut vel, &mut rng.0, &mut walk, was_moving,
        );
        give_way.apply(person.radius, &pose, &mut vel);
    }
}

/// What walking planned legs reads: `random_walk`'s legs, and authored people's under `worker`.
struct Legs<'a> {
    cfg: &'a PeopleConfig,
    map: &'a FloorMap,
    grid: &'a PeopleGrid,
    dt: f64,
}

impl Legs<'_> {
    /// Plans a leg when the path ran out ([`plan_next_leg`]), follows it, and pauses on
    /// arriving ([`arrival_pause`]).
    fn walk(
        &self,
        person: &Person,
        pose: &mut Pose2,
        vel: &mut PlanarVelocity,
        rng: &mut SimRng,
        walk: &mut Walk,
        was_moving: bool,
    ) {
        if walk.path.is_empty() {
            let clearance = person.radius + PLAN_MARGIN;
            let at = pose.position();
            plan_next_leg(
                self.cfg,
                self.map,
                self.grid,
                at,
                clearance,
                PLAN_COMFORT,
                rng,
                walk,
            );
        }
        if follow(walk, pose, vel, self.dt) && was_moving {
            walk.pause_left = arrival_pause(self.cfg, pose.position(), 0.05, rng, walk);
        }
    }
}

/// A free spot beside gate `g`'s left post, on the side away from the opening, where an
/// operator works; `along` shifts it along the gate's forward axis (metres), so that several
/// workers at one station stand side by side rather than in one place. When a machine stands
/// right outside the post, the spot turns toward the front or back of the post (never past
/// the post's side, so never into the opening) before it moves farther out.
pub fn work_spot(map: &FloorMap, g: usize, radius: f64, along: f64) -> Vec2 {
    let gate = &map.gates[g];
    let out = -gate.across();
    let near = gate.post_radius + radius + 0.35;
    let base = gate.left + out * near + gate.forward * along;
    let turned = |deg: f64| {
        let (s, c) = deg.to_radians().sin_cos();
        Vec2::new(c * out.x - s * out.y, s * out.x + c * out.y)
    };
    (0..20)
        .flat_map(|k| {
            [0.0, 20.0, -20.0, 40.0, -40.0, 60.0, -60.0, 80.0, -80.0]
                .map(|deg| gate.left + turned(deg) * (near + 0.1 * k as f64) + gate.forward * along)
        })
        .find(|p| map.is_free(*p, radius + 0.05))
        .unwrap_or(base)
}

/// How far along a gate's forward axis workers spread around their work spot, metres.
pub const WORK_SPOT_SPREAD: f64 = 0.6;

/// `worker`: walks to a random workstation's work spot, dwells there, moves on.
pub fn worker(
    scenario: Res<ScenarioConfig>,
    map: Res<FloorMap>,
    grid: Res<PeopleGrid>,
    clock: Res<SimClock>,
    robot: Query<&Pose2, With<Robot>>,
    mut people: Walkers,
) {
    let cfg = &scenario.0.people;
    let dt = clock.control_period;
    let dwell = (
        param(cfg, "dwell_s_min", 5.0),
        param(cfg, "dwell_s_max", 20.0),
    );
    let replan_after = param(cfg, "replan_after_s", 1.0);
    let give_way = RobotInView::new(cfg, &scenario, &robot);
    let legs = Legs {
        cfg,
        map: &map,
        grid: &grid,
        dt,
    };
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
        if walk.route.is_some() {
            legs.walk(
                person, &mut pose, &mut vel, &mut rng.0, &mut walk, was_moving,
            );
            give_way.apply(person.radius, &pose, &mut vel);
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
            let along = rng.0.random_range(-WORK_SPOT_SPREAD..=WORK_SPOT_SPREAD);
            let goal = work_spot(&map, station, person.radius, along);
            if let Some(path) = grid
                .0
                .plan(pose.position(), goal, person.radius + 0.05, 0.3)
            {
                walk.path = path;
                walk.speed = draw_range(&mut rng.0, cfg.speed);
                walk.station = Some(station);
            }
        }
        if follow(&mut walk, &mut pose, &mut vel, dt) && was_moving {
            walk.pause_left = draw_range(&mut rng.0, dwell);
        }
        give_way.apply(person.radius, &pose, &mut vel);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rule(distance: f64, fov_deg: f64) -> GiveWay {
        GiveWay {
            distance,
            half_fov: fov_deg.to_radians() / 2.0,
        }
    }

    #[test]
    fn give_way_sees_the_robot_ahead_within_range_only() {
        let r = rule(0.5, 120.0);
        let me = Vec2::new(0.0, 0.0);
        let east = Vec2::new(1.0, 0.0);
        // Robot 1.0 m away centre to centre, radii 0.25 + 0.25: gap 0.5 is not below 0.5.
        assert!(!r.must_stop(me, 0.25, east, Vec2::new(1.0, 0.0), 0.25));
        assert!(r.must_stop(me, 0.25, east, Vec2::new(0.9, 0.0), 0.25));
        // 59 degrees off the walking direction is in view, 61 is not.
        let at = |deg: f64| {
            let (s, c) = deg.to_radians().sin_cos();
            Vec2::new(0.8 * c, 0.8 * s)
        };
        assert!(r.must_stop(me, 0.25, east, at(59.0), 0.25));
        assert!(!r.must_stop(me, 0.25, east, at(61.0), 0.25));
        assert!(!r.must_stop(me, 0.25, east, at(180.0), 0.25));
        // A standing walker and a blind one never stop for the robot.
        assert!(!r.must_stop(me, 0.25, Vec2::zeros(), at(0.0), 0.25));
        assert!(!rule(0.0, 120.0).must_stop(me, 0.25, east, at(0.0), 0.25));
        // A 360-degree view sees behind too.
        assert!(rule(0.5, 360.0).must_stop(me, 0.25, east, at(180.0), 0.25));
    }
}
