//! People capacity: whether `people.count` bodies can be spawned in the spawn area at all.
//!
//! Spawning draws centres uniformly and keeps every body [`SPAWN_GAP`] from the others, from
//! the robot's start and from every solid: random sequential placement of discs of radius
//! `people.radius + SPAWN_GAP / 2`. Such placement jams when the discs cover about 0.547 of
//! the area they can reach (random sequential adsorption of discs, Feder 1980), and with a
//! finite number of draws per body it gives up before that (on `procedural_people.ron`'s first
//! world it placed 532 bodies, a coverage of 0.509, where the jamming limit let 572 through),
//! so a count whose discs would cover more than [`PACKING_LIMIT`] of it, 0.47, is an error
//! naming `people.count`. The area is measured on a grid: the cells where a disc's
//! centre fits (inside a spawn rectangle, clear of solids, not within the start clearance of
//! any point the robot may start from), grown by the disc's radius, since a body reaches past
//! its centre.

use std::f64::consts::PI;

use crate::floor_map::FloorMap;
use crate::geometry::{Vec2, v2};
use crate::people::{SPAWN_GAP, robot_spawn_distance, spawn_rects};
use crate::scenario::{Scenario, Start};

use super::Checker;
use super::raster::FreeGrid;

/// The largest fraction of the reachable spawn area that people's padded discs may cover: the
/// jamming coverage (0.547) less a margin for placement's finite number of draws.
pub const PACKING_LIMIT: f64 = 0.47;

/// The most grid cells the measurement uses (coarser cells on huge floors).
const MAX_CELLS: f64 = 250_000.0;

/// Checks `people.count` against the room its spawn area leaves (see the module docs).
pub(super) fn people_capacity(c: &mut Checker, s: &Scenario, map: &FloorMap) {
    let p = &s.people;
    if p.count == 0 {
        return;
    }
    let rho = p.radius + SPAWN_GAP / 2.0;
    let area = reachable_area(s, map, rho);
    let disc = PI * rho * rho;
    let fits = (PACKING_LIMIT * area / disc).floor() as u64;
    if u64::from(p.count) <= fits {
        return;
    }
    let place = match p.spawn_regions.len() {
        0 => "the free floor (people.spawn_regions is empty)".to_string(),
        1 => "people.spawn_regions[0]".to_string(),
        n => format!("people.spawn_regions (its {n} rectangles)"),
    };
    c.push(
        "people.count",
        format!(
            "{} people do not fit in {place}: each needs a disc of radius {rho} m \
             (people.radius = {} m plus half the {SPAWN_GAP} m gap kept between bodies), \
             {:.1} m^2 in all, but the bodies can reach only {area:.1} m^2 there (clear of \
             solids and of the {:.2} m start clearance around the robot), and random placement \
             fills at most {:.1}% of that: room for {fits} people",
            p.count,
            p.radius,
            f64::from(p.count) * disc,
            robot_spawn_distance(p, s.robot.footprint_radius),
            PACKING_LIMIT * 100.0,
        ),
    );
}

/// The area people's discs of radius `rho` can cover, square metres.
fn reachable_area(s: &Scenario, map: &FloorMap, rho: f64) -> f64 {
    let rects = spawn_rects(&s.people, map);
    let mut lo = Vec2::new(f64::INFINITY, f64::INFINITY);
    let mut hi = Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
    for (a, b) in &rects {
        lo = lo.inf(a);
        hi = hi.sup(b);
    }
    // Bodies reach `rho` past the centres; the floor bounds both.
    let lo = lo.sup(&map.origin) - Vec2::new(rho, rho);
    let hi = hi.inf(&map.upper()) + Vec2::new(rho, rho);
    let extent = hi - lo;
    if !(extent.x > 0.0 && extent.y > 0.0) {
        return 0.0;
    }
    let h = (rho / 2.0).max((extent.x * extent.y / MAX_CELLS).sqrt());
    let grid = FreeGrid::new(map, lo, hi, h, rho);
    let (nx, ny) = (grid.nx, grid.ny);
    let near_robot = robot_exclusion(s);
    let centre: Vec<bool> = (0..ny)
        .flat_map(|j| (0..nx).map(move |i| (i, j)))
        .map(|(i, j)| {
            let q = grid.centre(i, j);
            grid.is_free(i, j)
                && rects
                    .iter()
                    .any(|(a, b)| q.x >= a.x && q.y >= a.y && q.x <= b.x && q.y <= b.y)
                && !near_robot(q)
        })
        .collect();
    // Grow the centre cells by `rho`: a cell is covered when a centre cell lies within reach.
    let k = (rho / h).floor() as isize;
    let offsets: Vec<(isize, isize)> = (-k..=k)
        .flat_map(|dj| (-k..=k).map(move |di| (di, dj)))
        .filter(|(di, dj)| ((di * di + dj * dj) as f64) * h * h <= rho * rho)
        .collect();
    let covered = (0..ny)
        .flat_map(|j| (0..nx).map(move |i| (i as isize, j as isize)))
        .filter(|&(i, j)| {
            offsets.iter().any(|(di, dj)| {
                let (a, b) = (i + di, j + dj);
                a >= 0
                    && b >= 0
                    && (a as usize) < nx
                    && (b as usize) < ny
                    && centre[b as usize * nx + a as usize]
            })
        })
        .count();
    covered as f64 * h * h
}

/// Whether a spot may be within the start clearance of the robot (for a start region: within
/// it of some point of the region), so that a count found to fit fits wherever the robot
/// starts.
fn robot_exclusion(s: &Scenario) -> impl Fn(Vec2) -> bool {
    let d = robot_spawn_distance(&s.people, s.robot.footprint_radius);
    let (lo, hi) = match &s.robot.start {
        Start::Pose { position, .. } => (v2(*position), v2(*position)),
        Start::Region { min, max, .. } => (v2(*min), v2(*max)),
    };
    move |q| (q - q.sup(&lo).inf(&hi)).norm() < d
}
