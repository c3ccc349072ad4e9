//! Flows (`people.flows`): numbers in range, source and sink regions that exist and have room
//! for a person, `via` waypoints in free space, and every leg from source through `via` to
//! sink walkable on the people's planning grid (a flow through a wall is an error naming the
//! part it cannot reach).

use crate::floor_map::FloorMap;
use crate::geometry::{Vec2, v2};
use crate::people::routes::{lane_offset, lane_spacing, nominal_point};
use crate::people::{PLAN_COMFORT, PLAN_MARGIN};
use crate::planning::{ClearanceGrid, grid_resolution};
use crate::scenario::{PeopleConfig, Scenario, Waypoint};

use super::people_routes::{points_free, region_named};
use super::{Checker, first_free_spot, has_free_spot};

/// The most flows a scenario may author, people a flow may hold at once, and `via` waypoints.
const MAX_FLOWS: usize = 100;
const MAX_CAP: u32 = 256;
const MAX_VIA: usize = 1_000;
/// The most people an arrival's group may be (as for a route's group).
const MAX_GROUP: u32 = super::people_routes::MAX_GROUP;

/// The field a flow's synthesised route waypoint `k` came from (`from`, `via[j]` or `to`).
fn part(p: &PeopleConfig, i: usize, k: usize) -> String {
    let via = p.flows[i].via.len();
    let f = format!("people.flows[{i}]");
    match k {
        0 => format!("{f}.from"),
        k if k <= via => format!("{f}.via[{}]", k - 1),
        _ => format!("{f}.to"),
    }
}

/// Numbers and names, on any scenario (no floor map needed).
pub(super) fn flow_numbers(c: &mut Checker, s: &Scenario) {
    let p = &s.people;
    if !c.at_most("people.flows", p.flows.len(), MAX_FLOWS, "flows") {
        return;
    }
    for (i, flow) in p.flows.iter().enumerate() {
        let f = format!("people.flows[{i}]");
        region_named(c, p, format_args!("{f}.from"), &flow.from);
        region_named(c, p, format_args!("{f}.to"), &flow.to);
        c.positive(format_args!("{f}.per_minute"), flow.per_minute, 600.0);
        let cap_ok = c.count_in(format_args!("{f}.cap"), flow.cap, (1, MAX_CAP), "people");
        let group_ok = c.count_in(
            format_args!("{f}.group"),
            flow.group,
            (1, MAX_GROUP),
            "people",
        );
        if group_ok && cap_ok && flow.group.saturating_mul(flow.initial.max(1)) > flow.cap {
            let (field, what) = if flow.initial > 1 {
                (
                    "initial",
                    format!(
                        "{} groups of {} on the floor at the start are {} people",
                        flow.initial,
                        flow.group,
                        flow.initial.saturating_mul(flow.group)
                    ),
                )
            } else {
                ("group", format!("a group of {}", flow.group))
            };
            c.push(
                format!("{f}.{field}"),
                format!(
                    "{what}, more than the flow's cap of {}: raise people.flows[{i}].cap or \
                     make fewer",
                    flow.cap
                ),
            );
        }
        if flow.limit == Some(0) {
            c.push(
                format!("{f}.limit"),
                "0 is out of range: a flow's limit is at least 1 person (leave it out for no limit)",
            );
        }
        c.range(format_args!("{f}.start_s"), flow.start_s, 0.0, 1e6);
        if let Some(speed) = flow.speed {
            c.ordered(format_args!("{f}.speed"), speed, 0.0, 20.0);
        }
        c.ordered(format_args!("{f}.pause_s"), flow.pause_s, 0.0, 1e6);
        if !c.at_most(
            format_args!("{f}.via"),
            flow.via.len(),
            MAX_VIA,
            "waypoints",
        ) {
            continue;
        }
        for (k, w) in flow.via.iter().enumerate() {
            match w {
                Waypoint::At(x, y) => {
                    c.point(format_args!("{f}.via[{k}]"), (*x, *y));
                }
                Waypoint::In(name) => region_named(c, p, format_args!("{f}.via[{k}]"), name),
            }
        }
    }
}

/// Geometry on the floor map, once the numbers are sound.
pub(super) fn flow_geometry(c: &mut Checker, s: &Scenario, map: &FloorMap) {
    let p = &s.people;
    if p.flows.is_empty() {
        return;
    }
    let r = p.radius;
    let before = c.issues.len();
    for (i, flow) in p.flows.iter().enumerate() {
        for (field, name, what) in [("from", &flow.from, "source"), ("to", &flow.to, "sink")] {
            let Some(region) = p.regions.get(name) else {
                continue;
            };
            if !has_free_spot(map, v2(region.min), v2(region.max), r) {
                c.push(
                    format!("people.flows[{i}].{field}"),
                    format!(
                        "the {what} region `{name}` has no free space for a person of \
                         people.radius = {r} m: move it clear of solids and onto the floor"
                    ),
                );
            }
        }
        points_free(c, map, r, &flow.via, |k| {
            format!("people.flows[{i}].via[{k}]")
        });
        if flow.group > 1 && !group_fits_at_source(p, map, i) {
            c.push(
                format!("people.flows[{i}].group"),
                format!(
                    "a group of {} abreast ({:.2} m between neighbours) fits nowhere in the \
                     source region `{}`: make the region wider or the group smaller",
                    flow.group,
                    lane_spacing(r),
                    flow.from
                ),
            );
        }
    }
    if c.issues.len() > before {
        return;
    }
    let grid = ClearanceGrid::for_radius(map, grid_resolution(map.size), r);
    for i in 0..p.flows.len() {
        let route = p.flow_route(i);
        for b in 1..route.waypoints.len() {
            let a = b - 1;
            let (Some(from), Some(to)) = (
                free_point(p, map, &route.waypoints[a]),
                free_point(p, map, &route.waypoints[b]),
            ) else {
                continue;
            };
            if grid.plan(from, to, r + PLAN_MARGIN, PLAN_COMFORT).is_none() {
                c.push(
                    part(p, i, b),
                    format!(
                        "no walkable way from {} at ({:.2}, {:.2}) to ({:.2}, {:.2}) for a \
                         person of people.radius = {r} m: walls or solids cut it off",
                        part(p, i, a),
                        from.x,
                        from.y,
                        to.x,
                        to.y
                    ),
                );
            }
        }
    }
}

/// Whether flow `i`'s group fits abreast somewhere in its source (a 16 x 16 grid of points
/// over the region), facing the route's next waypoint, every member's spot free.
fn group_fits_at_source(p: &PeopleConfig, map: &FloorMap, i: usize) -> bool {
    const N: usize = 16;
    let flow = &p.flows[i];
    let Some(region) = p.regions.get(&flow.from) else {
        return true;
    };
    let route = p.flow_route(i);
    let Some(ahead) = nominal_point(p, &route.waypoints[1]) else {
        return true;
    };
    let (lo, hi) = (v2(region.min), v2(region.max));
    (0..N * N).any(|k| {
        let fx = ((k / N) as f64 + 0.5) / N as f64;
        let fy = ((k % N) as f64 + 0.5) / N as f64;
        let at = Vec2::new(lo.x + fx * (hi.x - lo.x), lo.y + fy * (hi.y - lo.y));
        let left = match (ahead - at).try_normalize(1e-9) {
            Some(d) => Vec2::new(-d.y, d.x),
            None => Vec2::new(0.0, 1.0),
        };
        (0..flow.group as usize).all(|m| {
            let spot = at + left * lane_offset(m, flow.group, p.radius);
            map.is_free(spot, p.radius + 0.05)
        })
    })
}

/// A free point a waypoint stands for: an `At` point, or the first free point of a grid over
/// its region (a region's centre may lie inside a solid).
fn free_point(p: &PeopleConfig, map: &FloorMap, w: &Waypoint) -> Option<Vec2> {
    match w {
        Waypoint::At(..) => nominal_point(p, w),
        Waypoint::In(name) => {
            let region = p.regions.get(name)?;
            first_free_spot(map, v2(region.min), v2(region.max), p.radius)
        }
    }
}
