//! Authored people (`people.routes`): one person or a group of 2-5 walks given waypoints once,
//! in a loop or back and forth, with the route's own speeds, pauses and start delay, every
//! model (`random_walk`, `worker`, `social_force`, `orca`, plugins) moving them through the
//! same two calls, [`plan_next_leg`] and [`arrival_pause`].
//!
//! Every member of a route draws from a copy of the route's own stream
//! (`people.routes.<index>`), at the same events in the same order (a waypoint's point when it
//! lies in a region, then its leg's speed, then the pause on arriving there), so a group's
//! members share speeds, pauses and drawn points and walk abreast in lanes
//! [`lane_spacing`] apart across the walking direction. The random walkers' streams
//! (`people.<index>`, indices below `people.count`) never see an authored person's draws.

use std::sync::Arc;

use rand::RngExt;

use crate::floor_map::FloorMap;
use crate::geometry::Vec2;
use crate::rng::{RngStreams, SimRng, draw_range};
use crate::scenario::{PeopleConfig, PersonRoute, RouteMode, Waypoint};

use super::{PeopleGrid, Walk, sample_free_position};

/// How close a walker must come to its target to count as arrived, metres.
pub const ARRIVAL_RADIUS: f64 = 0.35;

/// Draws for a free point in a region before it falls back to the region's centre.
const REGION_TRIES: usize = 200;

/// Where an authored person (or a flow's person) is on its route.
#[derive(Debug, Clone)]
pub struct RouteWalk {
    /// Index into `people.routes`, or into `people.flows` for a flow's person.
    pub route: usize,
    /// For a flow's person, the flow's index and the arrival's number in the episode (the
    /// people on the floor at the start are `0..initial`, later arrivals count on from there).
    pub flow: Option<(usize, u32)>,
    /// The route walked (`people.routes[route]`, or [`PeopleConfig::flow_route`]).
    pub spec: Arc<PersonRoute>,
    /// Member of the group, 0-based.
    pub member: usize,
    /// The route's stream (the same copy for every member).
    pub rng: SimRng,
    /// The `At` waypoints of this episode, jittered; `None` for `In` waypoints.
    pub points: Vec<Option<Vec2>>,
    /// The waypoint heading to.
    pub next: usize,
    /// Walking the waypoints in reverse (`BackAndForth` on its way back).
    pub backwards: bool,
    /// The group's point of the previous waypoint (lanes are offset across the leg from it).
    pub from: Vec2,
    /// This member's point of the waypoint heading to and the leg's speed, once drawn.
    pub target: Option<(Vec2, f64)>,
    /// No waypoint is left (a `Once` route's end, or a standing group).
    pub done: bool,
}

/// Which route and member each authored person is, in person-index order after the
/// `people.count` random walkers.
pub fn authored_slots(cfg: &PeopleConfig) -> Vec<(usize, usize)> {
    cfg.routes
        .iter()
        .enumerate()
        .flat_map(|(r, route)| (0..route.group as usize).map(move |m| (r, m)))
        .collect()
}

/// The distance between neighbouring lanes of a group, metres.
pub fn lane_spacing(radius: f64) -> f64 {
    radius * 2.0 + 0.3
}

/// Member `member`'s lane offset in a group of `group`, metres (left of the walking direction
/// positive; the lanes are centred on the route).
pub fn lane_offset(member: usize, group: u32, radius: f64) -> f64 {
    (member as f64 - (group as f64 - 1.0) / 2.0) * lane_spacing(radius)
}

/// Where member `member` of a standing group of `group` stands around `centre`: a ring whose
/// neighbours are [`lane_spacing`] apart (the centre itself for one person).
pub fn ring_spot(centre: Vec2, member: usize, group: u32, radius: f64) -> Vec2 {
    if group <= 1 {
        return centre;
    }
    let n = group as f64;
    let ring = lane_spacing(radius) / (2.0 * (std::f64::consts::PI / n).sin());
    let a = std::f64::consts::TAU * member as f64 / n;
    centre + Vec2::new(a.cos(), a.sin()) * ring
}

/// The nominal point of a waypoint (a region's centre for `In`), used for directions and
/// validation; `None` for a region the scenario does not name.
pub fn nominal_point(cfg: &PeopleConfig, w: &Waypoint) -> Option<Vec2> {
    match w {
        Waypoint::At(x, y) => Some(Vec2::new(*x, *y)),
        Waypoint::In(name) => cfg
            .regions
            .get(name)
            .map(|r| Vec2::new((r.min.0 + r.max.0) / 2.0, (r.min.1 + r.max.1) / 2.0)),
    }
}

/// Where member `member` of a group walking `route` stands around the group's point `at`: in
/// its lane across the way to waypoint `next` (`at` itself for one person, or when `at` is that
/// waypoint).
pub fn lane_spot(
    cfg: &PeopleConfig,
    route: &PersonRoute,
    (member, next): (usize, usize),
    at: Vec2,
) -> Vec2 {
    let ahead = nominal_point(cfg, &route.waypoints[next]).unwrap_or(at) - at;
    let offset = lane_offset(member, route.group, cfg.radius);
    match ahead.try_normalize(1e-9) {
        Some(d) if offset != 0.0 => at + Vec2::new(-d.y, d.x) * offset,
        _ => at,
    }
}

/// The heading from `at` towards the waypoint `walk` heads to.
fn walk_heading(walk: &RouteWalk, cfg: &PeopleConfig, at: Vec2) -> f64 {
    let ahead = walk.nominal(cfg, walk.next).unwrap_or(at) - at;
    ahead.y.atan2(ahead.x)
}

/// Offsets `base` by `offset` to the left of `dir`, keeping `base` when that spot is not free.
fn in_lane(map: &FloorMap, base: Vec2, dir: Vec2, offset: f64, radius: f64) -> Vec2 {
    if offset == 0.0 {
        return base;
    }
    let Some(d) = dir.try_normalize(1e-9) else {
        return base;
    };
    let p = base + Vec2::new(-d.y, d.x) * offset;
    if map.is_free(p, radius + 0.05) {
        p
    } else {
        base
    }
}

impl RouteWalk {
    /// Starts member `member` of route `route` for the episode: its stream, its jittered
    /// points, and where it starts (position, heading, wait before walking). A start drawn in
    /// a region or moved by `jitter_m` keeps `d` from every `(q, d)` of `avoid` (the same list
    /// for every member, so they all draw alike; a jittered start that would not stays where
    /// it was written).
    pub fn start(
        cfg: &PeopleConfig,
        map: &FloorMap,
        streams: &RngStreams,
        (route, member): (usize, usize),
        avoid: &[(Vec2, f64)],
    ) -> (Self, Vec2, f64, f64) {
        let r = &cfg.routes[route];
        let spec = Arc::new(r.clone());
        let mut rng = streams.stream(&format!("people.routes.{route}"));
        let clear = |q: Vec2| avoid.iter().all(|(o, d)| (q - o).norm() >= *d);
        let points = r
            .waypoints
            .iter()
            .enumerate()
            .map(|(i, w)| match w {
                Waypoint::At(x, y) => {
                    let p = Vec2::new(*x, *y);
                    if r.jitter_m <= 0.0 {
                        return Some(p);
                    }
                    let j = r.jitter_m;
                    let q = p + Vec2::new(rng.random_range(-j..=j), rng.random_range(-j..=j));
                    // A jittered start also keeps clear of the people placed before.
                    let ok = map.is_free(q, cfg.radius + 0.05) && (i > 0 || clear(q));
                    Some(if ok { q } else { p })
                }
                Waypoint::In(_) => None,
            })
            .collect();
        let mut walk = Self {
            route,
            flow: None,
            spec,
            member,
            rng,
            points,
            next: 0,
            backwards: false,
            from: Vec2::zeros(),
            target: None,
            done: false,
        };
        let base = walk.base_point(cfg, map, 0, avoid);
        walk.from = base;
        let wait = draw_range(&mut walk.rng, r.start_s);
        if r.waypoints.len() == 1 {
            walk.done = true;
            let spot = ring_spot(base, member, r.group, cfg.radius);
            let spot = if map.is_free(spot, cfg.radius) {
                spot
            } else {
                base
            };
            let facing = base - spot;
            return (walk, spot, facing.y.atan2(facing.x), wait);
        }
        let ahead = walk.nominal(cfg, 1).unwrap_or(base) - base;
        let offset = lane_offset(member, r.group, cfg.radius);
        walk.next = 1;
        let spot = in_lane(map, base, ahead, offset, cfg.radius);
        (walk, spot, ahead.y.atan2(ahead.x), wait)
    }

    /// Member `member` of a flow's arrival entering the floor, heading for the route's
    /// waypoint `next` from `at`, the group's point (a free point of the source the flow drew,
    /// or a point along the route for the people on the floor at the start): it draws from
    /// `stream` (the same for every member, so a group shares its points, speeds and pauses).
    /// Returns the walk and its heading.
    pub fn enter(
        cfg: &PeopleConfig,
        spec: Arc<PersonRoute>,
        (flow, arrival): (usize, u32),
        (member, next): (usize, usize),
        (stream, at): (SimRng, Vec2),
    ) -> (Self, f64) {
        let points = spec
            .waypoints
            .iter()
            .enumerate()
            .map(|(i, w)| match w {
                _ if i == 0 => Some(at),
                Waypoint::At(x, y) => Some(Vec2::new(*x, *y)),
                Waypoint::In(_) => None,
            })
            .collect();
        let walk = Self {
            route: flow,
            flow: Some((flow, arrival)),
            spec,
            member,
            rng: stream,
            points,
            next,
            backwards: false,
            from: at,
            target: None,
            done: false,
        };
        let heading = walk_heading(&walk, cfg, at);
        (walk, heading)
    }

    fn nominal(&self, cfg: &PeopleConfig, i: usize) -> Option<Vec2> {
        self.points[i].or_else(|| nominal_point(cfg, &self.spec.waypoints[i]))
    }

    /// The group's point of waypoint `i`: its jittered point, or a free point drawn in its
    /// region from the route's stream.
    fn base_point(
        &mut self,
        cfg: &PeopleConfig,
        map: &FloorMap,
        i: usize,
        avoid: &[(Vec2, f64)],
    ) -> Vec2 {
        if let Some(p) = self.points[i] {
            return p;
        }
        let Waypoint::In(name) = &self.spec.waypoints[i] else {
            unreachable!("only region waypoints have no fixed point");
        };
        let Some(region) = cfg.regions.get(name) else {
            return map.centre();
        };
        let (lo, hi) = (
            Vec2::new(region.min.0, region.min.1),
            Vec2::new(region.max.0, region.max.1),
        );
        for _ in 0..REGION_TRIES {
            let p = Vec2::new(
                draw_range(&mut self.rng, (lo.x, hi.x)),
                draw_range(&mut self.rng, (lo.y, hi.y)),
            );
            if map.is_free(p, cfg.radius + 0.05) && avoid.iter().all(|(q, d)| (p - q).norm() >= *d)
            {
                return p;
            }
        }
        (lo + hi) / 2.0
    }

    /// This member's point of the waypoint heading to and the leg's speed, drawing them the
    /// first time they are asked for; `None` once no waypoint is left.
    pub fn target(&mut self, cfg: &PeopleConfig, map: &FloorMap) -> Option<(Vec2, f64)> {
        if self.done {
            return None;
        }
        if self.target.is_none() {
            let base = self.base_point(cfg, map, self.next, &[]);
            let r = Arc::clone(&self.spec);
            let speed = draw_range(&mut self.rng, r.speed.unwrap_or(cfg.speed));
            let offset = lane_offset(self.member, r.group, cfg.radius);
            let point = in_lane(map, base, base - self.from, offset, cfg.radius);
            self.target = Some((point, speed));
            self.from = base;
        }
        self.target
    }

    /// Moves on to the next waypoint after arriving at the current one.
    fn advance(&mut self) {
        let last = self.spec.waypoints.len() - 1;
        self.target = None;
        match self.spec.mode {
            RouteMode::Once if self.next == last => self.done = true,
            RouteMode::Once => self.next += 1,
            RouteMode::Loop => self.next = (self.next + 1) % (last + 1),
            RouteMode::BackAndForth => {
                if self.backwards && self.next == 0 {
                    self.backwards = false;
                } else if !self.backwards && self.next == last {
                    self.backwards = true;
                }
                self.next = if self.backwards {
                    self.next - 1
                } else {
                    self.next + 1
                };
            }
        }
    }
}

/// Plans the next leg of a walker whose path is empty, on the people's planning grid with
/// `clearance` and `comfort` (see `ClearanceGrid::plan`): an authored person heads for its
/// route's next waypoint (straight at it when no path is found, so it tries again once
/// blocked); any other walker draws up to 20 random free goals from `rng` until one is
/// reachable, with a speed from `people.speed`, as every built-in model always has.
#[allow(clippy::too_many_arguments)]
pub fn plan_next_leg(
    cfg: &PeopleConfig,
    map: &FloorMap,
    grid: &PeopleGrid,
    pos: Vec2,
    clearance: f64,
    comfort: f64,
    rng: &mut SimRng,
    walk: &mut Walk,
) {
    if let Some(route) = walk.route.as_mut() {
        if let Some((target, speed)) = route.target(cfg, map) {
            walk.path = grid
                .0
                .plan(pos, target, clearance, comfort)
                .unwrap_or_else(|| vec![target]);
            walk.speed = speed;
        }
        return;
    }
    for _ in 0..20 {
        let goal = sample_free_position(cfg, map, rng, &[]);
        if let Some(path) = grid.0.plan(pos, goal, clearance, comfort) {
            walk.path = path;
            walk.speed = draw_range(rng, cfg.speed);
            break;
        }
    }
}

/// The pause of a walker whose path just ran out at `pos`, for a model that drops a waypoint
/// within `reach` metres: an authored person that reached its waypoint (within `reach` or
/// [`ARRIVAL_RADIUS`]) moves on to the next one and pauses for the route's `pause_s` (from the
/// route's stream; no pause when it has not arrived, so it plans again at once); any other
/// walker draws `people.pause_s` from `rng`.
pub fn arrival_pause(
    cfg: &PeopleConfig,
    pos: Vec2,
    reach: f64,
    rng: &mut SimRng,
    walk: &mut Walk,
) -> f64 {
    let Some(route) = walk.route.as_mut() else {
        return draw_range(rng, cfg.pause_s);
    };
    match route.target {
        Some((target, _)) if (target - pos).norm() <= reach.max(ARRIVAL_RADIUS) + 1e-9 => {
            let pause = route.spec.pause_s.unwrap_or(cfg.pause_s);
            let pause = draw_range(&mut route.rng, pause);
            route.advance();
            pause
        }
        _ => 0.0,
    }
}
