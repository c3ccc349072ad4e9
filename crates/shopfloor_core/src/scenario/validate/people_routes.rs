//! Authored people (`people.routes`, `people.regions`): numbers in range, regions that exist
//! and have room, waypoints in free space, every leg walkable on the people's planning grid
//! for the body's radius (a route through a wall is an error naming the waypoint it cannot
//! reach), and starts that put no one on top of anyone else or of the robot.

use std::fmt::Display;

use crate::floor_map::FloorMap;
use crate::geometry::{Vec2, v2};
use crate::people::routes::{lane_offset, nominal_point, ring_spot};
use crate::people::{PLAN_COMFORT, PLAN_MARGIN, SPAWN_GAP};
use crate::planning::{ClearanceGrid, grid_resolution};
use crate::scenario::{PeopleConfig, RouteMode, Scenario, Start, Waypoint};

use super::{Checker, has_free_spot};

/// The most routes a scenario may author, and waypoints a route may have.
const MAX_ROUTES: usize = 1_000;
const MAX_WAYPOINTS: usize = 1_000;
/// The most people walking a route together (or arriving together in a flow).
pub(super) const MAX_GROUP: u32 = 5;

/// Numbers and names, on any scenario (no floor map needed).
pub(super) fn route_numbers(c: &mut Checker, s: &Scenario) {
    let p = &s.people;
    if !c.at_most("people.routes", p.routes.len(), MAX_ROUTES, "routes") {
        return;
    }
    for (name, r) in &p.regions {
        let f = format!("people.regions.{name}");
        if name.trim().is_empty() {
            c.push("people.regions", "a region's name is empty");
        }
        if c.point(format_args!("{f}.min"), r.min) & c.point(format_args!("{f}.max"), r.max)
            && (r.min.0 > r.max.0 || r.min.1 > r.max.1)
        {
            c.push(f, "region is reversed: min must be <= max on both axes");
        }
    }
    for (i, r) in p.routes.iter().enumerate() {
        let f = format!("people.routes[{i}]");
        if r.waypoints.is_empty() {
            c.push(
                format!("{f}.waypoints"),
                "a route needs at least one waypoint (one makes a standing person or group)",
            );
        } else {
            c.at_most(
                format_args!("{f}.waypoints"),
                r.waypoints.len(),
                MAX_WAYPOINTS,
                "waypoints",
            );
        }
        c.count_in(format_args!("{f}.group"), r.group, (1, MAX_GROUP), "people");
        if let Some(speed) = r.speed {
            c.ordered(format_args!("{f}.speed"), speed, 0.0, 20.0);
        }
        if let Some(pause) = r.pause_s {
            c.ordered(format_args!("{f}.pause_s"), pause, 0.0, 1e6);
        }
        c.ordered(format_args!("{f}.start_s"), r.start_s, 0.0, 1e6);
        c.range(format_args!("{f}.jitter_m"), r.jitter_m, 0.0, 10.0);
        for (k, w) in r.waypoints.iter().enumerate().take(MAX_WAYPOINTS) {
            match w {
                Waypoint::At(x, y) => {
                    c.point(format_args!("{f}.waypoints[{k}]"), (*x, *y));
                }
                Waypoint::In(name) => {
                    region_named(c, p, format_args!("{f}.waypoints[{k}]"), name);
                }
            }
        }
    }
    if p.total() > 10_000 {
        c.push(
            "people.routes",
            format!(
                "{} people in all (people.count, every route's group and every flow's cap) is \
                 out of range: allowed at most 10000",
                p.total()
            ),
        );
    }
}

/// Geometry on the floor map, once the numbers are sound.
pub(super) fn route_geometry(c: &mut Checker, s: &Scenario, map: &FloorMap) {
    let p = &s.people;
    if p.routes.is_empty() {
        return;
    }
    let r = p.radius;
    for (name, region) in &p.regions {
        if !has_free_spot(map, v2(region.min), v2(region.max), r) {
            c.push(
                format!("people.regions.{name}"),
                "region has no free space for a person",
            );
        }
    }
    let before = c.issues.len();
    for (i, route) in p.routes.iter().enumerate() {
        points_free(c, map, r, &route.waypoints, |k| {
            format!("people.routes[{i}].waypoints[{k}]")
        });
    }
    if c.issues.len() > before {
        return;
    }
    legs_walkable(c, s, map);
    starts_apart(c, s, map);
}

/// A region name `people.regions` holds; otherwise an issue on `field` listing the names.
pub(super) fn region_named(c: &mut Checker, p: &PeopleConfig, field: impl Display, name: &str) {
    if p.regions.contains_key(name) {
        return;
    }
    let known: Vec<&str> = p.regions.keys().map(String::as_str).collect();
    c.push(
        field.to_string(),
        format!(
            "no region named `{name}` in people.regions (named: {})",
            if known.is_empty() {
                "none".to_string()
            } else {
                known.join(", ")
            }
        ),
    );
}

/// Every `At` waypoint is free for a body of radius `r`; otherwise an issue on `field(k)`.
pub(super) fn points_free(
    c: &mut Checker,
    map: &FloorMap,
    r: f64,
    waypoints: &[Waypoint],
    field: impl Fn(usize) -> String,
) {
    for (k, w) in waypoints.iter().enumerate() {
        if let Waypoint::At(x, y) = w
            && !map.is_free(Vec2::new(*x, *y), r)
        {
            c.push(
                field(k),
                format!(
                    "({x}, {y}) is not free for a person of people.radius = {r} m: it lies in \
                     or beside a solid, or off the floor"
                ),
            );
        }
    }
}

/// Every leg (and a `Loop`'s way back to its first waypoint) has a path on the people's grid.
fn legs_walkable(c: &mut Checker, s: &Scenario, map: &FloorMap) {
    let p = &s.people;
    let grid = ClearanceGrid::for_radius(map, grid_resolution(map.size), p.radius);
    let clearance = p.radius + PLAN_MARGIN;
    for (i, route) in p.routes.iter().enumerate() {
        let n = route.waypoints.len();
        let closing = route.mode == RouteMode::Loop && n > 2;
        let legs = (1..n)
            .map(|k| (k - 1, k))
            .chain(closing.then_some((n - 1, 0)));
        for (a, b) in legs {
            let from = nominal_point(p, &route.waypoints[a]);
            let to = nominal_point(p, &route.waypoints[b]);
            let (Some(from), Some(to)) = (from, to) else {
                continue;
            };
            // A region's centre may sit inside a solid; its legs are judged from free points.
            if !map.is_free(from, p.radius) || !map.is_free(to, p.radius) {
                continue;
            }
            if grid.plan(from, to, clearance, PLAN_COMFORT).is_none() {
                c.push(
                    format!("people.routes[{i}].waypoints[{b}]"),
                    format!(
                        "no walkable way from waypoints[{a}] at ({:.2}, {:.2}) to ({:.2}, {:.2}) \
                         for a person of people.radius = {} m: walls or solids cut it off",
                        from.x, from.y, to.x, to.y, p.radius
                    ),
                );
            }
        }
    }
}

/// Where each authored person starts (without jitter), as spawning puts them.
fn start_spots(s: &Scenario) -> Vec<(usize, usize, Vec2)> {
    let p = &s.people;
    let mut out = Vec::new();
    for (i, route) in p.routes.iter().enumerate() {
        let Some(base) = route.waypoints.first().and_then(|w| nominal_point(p, w)) else {
            continue;
        };
        let ahead = route
            .waypoints
            .get(1)
            .and_then(|w| nominal_point(p, w))
            .map(|q| q - base);
        for m in 0..route.group as usize {
            let spot = match ahead.and_then(|d| d.try_normalize(1e-9)) {
                None => ring_spot(base, m, route.group, p.radius),
                Some(d) => base + Vec2::new(-d.y, d.x) * lane_offset(m, route.group, p.radius),
            };
            out.push((i, m, spot));
        }
    }
    out
}

/// No two authored people start on each other, nor on the robot.
fn starts_apart(c: &mut Checker, s: &Scenario, map: &FloorMap) {
    let p = &s.people;
    let spots = start_spots(s);
    for (n, &(i, m, at)) in spots.iter().enumerate() {
        let f = format!("people.routes[{i}]");
        if route_starts_in_region(p, i) {
            continue;
        }
        if !map.is_free(at, p.radius) {
            c.push(
                f.clone(),
                format!(
                    "person {m} of the group (of {}) would start at ({:.2}, {:.2}), which is not \
                     free: move the first waypoint away from solids or make the group smaller",
                    p.routes[i].group, at.x, at.y
                ),
            );
            continue;
        }
        for &(j, o, other) in &spots[..n] {
            if route_starts_in_region(p, j) {
                continue;
            }
            if (at - other).norm() < p.radius * 2.0 + SPAWN_GAP {
                c.push(
                    f.clone(),
                    format!(
                        "person {m} starts at ({:.2}, {:.2}), on person {o} of \
                         people.routes[{j}] at ({:.2}, {:.2}): starts must be at least \
                         {:.2} m apart (two people.radius and a {SPAWN_GAP} m gap)",
                        at.x,
                        at.y,
                        other.x,
                        other.y,
                        p.radius * 2.0 + SPAWN_GAP
                    ),
                );
            }
        }
        let near = s.robot.footprint_radius + p.radius + SPAWN_GAP;
        let robot_gap = match &s.robot.start {
            Start::Pose { position, .. } => (v2(*position) - at).norm(),
            Start::Region { min, max, .. } => {
                let q = Vec2::new(at.x.clamp(min.0, max.0), at.y.clamp(min.1, max.1));
                (q - at).norm()
            }
        };
        if robot_gap < near {
            c.push(
                f.clone(),
                format!(
                    "person {m} starts at ({:.2}, {:.2}), where the robot may start: keep route \
                     starts at least {near:.2} m from robot.start",
                    at.x, at.y
                ),
            );
        }
    }
}

fn route_starts_in_region(p: &crate::scenario::PeopleConfig, i: usize) -> bool {
    matches!(p.routes[i].waypoints.first(), Some(Waypoint::In(_)))
}
