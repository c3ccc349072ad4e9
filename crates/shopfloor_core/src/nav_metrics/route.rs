//! The reference route of a scenario: the planner's shortest path through every gate in order,
//! for SPL's shortest-path length, and per gate a route-distance field (the length of the
//! shortest grid route from any cell to the gate's midpoint), for progress.
//!
//! Both use the planning grids the scripted follower used before routes (`GateGrids`: 0.1 m cells, every other
//! gate's line and the sides of the due gate's posts as virtual walls, so a route never misses
//! or skips a gate) for a disc of the robot's footprint radius, without the follower's comfort
//! margin. The route may cross a gate at any of [`CROSSINGS`] evenly spaced points of its
//! opening (from one post's surface plus the footprint radius to the other's); the shortest
//! combination wins (dynamic programming over the legs). A leg after a gate starts just past
//! its crossing point (the footprint radius plus [`EXIT_CLEARANCE`] along the gate's forward
//! direction), where the robot is after passing it.
//!
//! Accuracy: legs are A* paths string-pulled into straight segments that keep half a cell
//! diagonal of slack, so a leg is at most a few centimetres per corner longer than the exact
//! shortest path; the crossing points are a quarter of the usable opening apart, and the exit
//! is straight ahead. The fields are 8-connected grid distances: up to 8.2% longer than the
//! exact route distance (at 22.5 degrees off the grid axes), read at the cell containing a
//! point.
//!
//! Building a route costs up to a few hundred milliseconds in a debug build of the factory
//! floor, so routes are shared by every environment of the same scenario in the process
//! ([`ReferenceRoute::shared`]).

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::sync::{Arc, Mutex};

use crate::floor_map::FloorMap;
use crate::geometry::Vec2;
use crate::planning::ClearanceGrid;
use crate::scenario::Scenario;

/// Per-target planning grids of a scenario (those the scripted follower planned on before
/// the inflated cost grid of [`crate::navigation`]; kept so SPL's reference stays as recorded): the clearance grid with virtual walls on every
/// other gate's line and beside the target gate's posts, so planned paths never miss a gate.
#[derive(Debug, Clone)]
pub(crate) struct GateGrids {
    grids: Vec<ClearanceGrid>,
}

impl GateGrids {
    /// Computes the grids (about 10 ms for the factory; share them with `Arc`).
    pub(crate) fn new(map: &FloorMap, scenario: &Scenario) -> Self {
        let base = ClearanceGrid::new(map, crate::planning::grid_resolution(map.size));
        let margin = scenario.mission.miss_margin + 0.3;
        let lines: Vec<(Vec2, Vec2, Vec2, Vec2)> = map
            .gates
            .iter()
            .map(|g| {
                let a = g.across();
                (g.left - a * margin, g.left, g.right, g.right + a * margin)
            })
            .collect();
        let grids = (0..map.gates.len())
            .map(|target| {
                let mut walls = Vec::new();
                for (g, &(far_l, l, r, far_r)) in lines.iter().enumerate() {
                    walls.push((far_l, l));
                    walls.push((r, far_r));
                    if g != target {
                        walls.push((l, r));
                    }
                }
                base.with_virtual_walls(&walls)
            })
            .collect();
        Self { grids }
    }

    /// The grid for planning toward gate `gate` (virtual walls on every other gate's line and
    /// beside this gate's posts).
    pub(crate) fn grid(&self, gate: usize) -> &ClearanceGrid {
        &self.grids[gate]
    }

    /// Number of grids (one per gate).
    pub(crate) fn len(&self) -> usize {
        self.grids.len()
    }
}

/// How far beyond the footprint radius past a gate's crossing point the next leg starts, m.
pub const EXIT_CLEARANCE: f64 = 0.15;

/// Candidate crossing points per gate.
pub const CROSSINGS: usize = 5;

/// Routes kept by [`ReferenceRoute::shared`], most recent last.
const CACHE_SIZE: usize = 8;

static CACHE: Mutex<Vec<(String, Arc<ReferenceRoute>)>> = Mutex::new(Vec::new());

/// A scenario's reference route and route-distance fields.
#[derive(Debug, Clone)]
pub struct ReferenceRoute {
    grids: GateGrids,
    fields: Vec<Vec<f32>>,
    /// Per gate, its candidate crossing points.
    crossings: Vec<Vec<Vec2>>,
    /// `tail[k][i]`: the shortest route from crossing `i` of gate `k` through the later gates.
    tail: Vec<Vec<Option<f64>>>,
    radius: f64,
}

impl ReferenceRoute {
    /// Plans the route of a scenario.
    pub fn new(map: &FloorMap, scenario: &Scenario) -> Self {
        let grids = GateGrids::new(map, scenario);
        let radius = scenario.robot.footprint_radius;
        let mids: Vec<Vec2> = map.gates.iter().map(|g| g.mid).collect();
        let fields = (0..grids.len())
            .map(|k| route_field(grids.grid(k), mids[k], radius))
            .collect();
        let crossings: Vec<Vec<Vec2>> = map
            .gates
            .iter()
            .map(|g| {
                let inset = g.post_radius + radius;
                let (a, b) = (g.left + g.across() * inset, g.right - g.across() * inset);
                if (b - a).dot(&g.across()) <= 0.0 {
                    return vec![g.mid];
                }
                (0..CROSSINGS)
                    .map(|i| a + (b - a) * (i as f64 / (CROSSINGS - 1) as f64))
                    .collect()
            })
            .collect();
        let exit = radius + EXIT_CLEARANCE;
        let n = map.gates.len();
        let mut tail: Vec<Vec<Option<f64>>> = vec![Vec::new(); n];
        for k in (0..n).rev() {
            tail[k] = crossings[k]
                .iter()
                .map(|&c| {
                    if k + 1 == n {
                        return Some(0.0);
                    }
                    let from = c + map.gates[k].forward * exit;
                    let grid = grids.grid(k + 1);
                    let best = crossings[k + 1]
                        .iter()
                        .zip(&tail[k + 1])
                        .filter_map(|(&to, rest)| {
                            Some(leg_length(grid, from, to, radius)? + (*rest)?)
                        })
                        .min_by(f64::total_cmp)?;
                    Some(exit + best)
                })
                .collect();
        }
        Self {
            grids,
            fields,
            crossings,
            tail,
            radius,
        }
    }

    /// The route of `scenario`, planned once per process for every scenario with the same
    /// content hash (the last few are kept).
    pub fn shared(map: &FloorMap, scenario: &Scenario) -> Arc<Self> {
        let key = scenario.content_hash();
        let mut cache = CACHE.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(i) = cache.iter().position(|(k, _)| *k == key) {
            let entry = cache.remove(i);
            let route = entry.1.clone();
            cache.push(entry);
            return route;
        }
        let route = Arc::new(Self::new(map, scenario));
        if cache.len() >= CACHE_SIZE {
            cache.remove(0);
        }
        cache.push((key, route.clone()));
        route
    }

    /// Length of the shortest route from `start` through every gate in order; `None` when no
    /// route is found.
    pub fn length_from(&self, start: Vec2) -> Option<f64> {
        let (Some(first), Some(tail)) = (self.crossings.first(), self.tail.first()) else {
            return Some(0.0);
        };
        let grid = self.grids.grid(0);
        first
            .iter()
            .zip(tail)
            .filter_map(|(&c, rest)| Some(leg_length(grid, start, c, self.radius)? + (*rest)?))
            .min_by(f64::total_cmp)
    }

    /// Route distance from `p` to gate `gate`'s midpoint (grid cell resolution); infinite when
    /// the cell has no route, 0 past the last gate.
    pub fn distance_to_gate(&self, gate: usize, p: Vec2) -> f64 {
        let Some(field) = self.fields.get(gate) else {
            return 0.0;
        };
        let grid = self.grids.grid(gate);
        let (i, j) = grid.cell(p);
        field[j * grid.width + i] as f64
    }
}

/// Length of the planner's path from `from` to `to` for a disc of radius `r`.
fn leg_length(grid: &ClearanceGrid, from: Vec2, to: Vec2, r: f64) -> Option<f64> {
    let path = grid.plan(from, to, r, 0.0)?;
    if path.is_empty() {
        return Some((to - from).norm());
    }
    let mut length = 0.0;
    let mut at = from;
    for p in path {
        length += (p - at).norm();
        at = p;
    }
    Some(length)
}

/// Grid route distance from every cell to `goal` for a disc of radius `r` (Dijkstra over
/// 8-connected cells with at least `r` clearance). Cells with less clearance (where the
/// robot's centre is after brushing a virtual wall) get the distance through blocked cells
/// from the nearest free one, but no route passes through them; unreachable cells are infinite.
pub fn route_field(grid: &ClearanceGrid, goal: Vec2, r: f64) -> Vec<f32> {
    let (w, h) = (grid.width, grid.height);
    let mut dist = vec![f64::INFINITY; w * h];
    let Some(start) = (if grid.clearance_at(goal) >= r {
        Some(grid.cell(goal))
    } else {
        grid.nearest_free(goal, r)
    }) else {
        return vec![f32::INFINITY; w * h];
    };
    let s = start.1 * w + start.0;
    dist[s] = (grid.center(start) - goal).norm();
    let mut open = BinaryHeap::new();
    // Non-negative f64 bit patterns order like the values; the index breaks ties.
    open.push(Reverse((dist[s].to_bits(), s)));
    while let Some(Reverse((bits, ci))) = open.pop() {
        let d = f64::from_bits(bits);
        if d > dist[ci] {
            continue;
        }
        let c = (ci % w, ci / w);
        let free = grid.clearance(c) >= r;
        for (di, dj) in [
            (-1, 0),
            (1, 0),
            (0, -1),
            (0, 1),
            (-1, -1),
            (1, -1),
            (-1, 1),
            (1, 1),
        ] {
            let (i, j) = (c.0 as isize + di, c.1 as isize + dj);
            if i < 0 || j < 0 || i >= w as isize || j >= h as isize {
                continue;
            }
            let n = (i as usize, j as usize);
            // Blocked cells only pass distances on to blocked cells.
            if !free && grid.clearance(n) >= r {
                continue;
            }
            let step = if di != 0 && dj != 0 {
                std::f64::consts::SQRT_2
            } else {
                1.0
            } * grid.resolution;
            let ni = n.1 * w + n.0;
            if d + step < dist[ni] {
                dist[ni] = d + step;
                open.push(Reverse(((d + step).to_bits(), ni)));
            }
        }
    }
    dist.into_iter().map(|d| d as f32).collect()
}
