//! Routes: whether the robot, with its footprint's clearance, can drive from its start up to
//! every gate and through its opening in the forward direction.
//!
//! The floor is a grid of 0.1 m cells like the planner's
//! [`ClearanceGrid`](crate::planning::ClearanceGrid), built solid by solid ([`FreeGrid`]) to
//! stay cheap; the cells the robot's centre can occupy are flooded from the start, and a gate is reachable when, somewhere along its opening, the cell
//! behind the line, the cell on it and the cell ahead of it are all flooded. Free space is
//! undirected, so reaching every gate this way means a route through all of them in order
//! exists (crossings of other gates' lines on the way are not judged). The grid is coarse on
//! purpose: a cell passes when its centre has the robot's radius less half a cell diagonal of
//! clearance, so a real gap is never refused and only gaps narrower than the robot by less
//! than that slip through.

use crate::floor_map::{FloorMap, GateGeometry};
use crate::geometry::{Vec2, v2};
use crate::scenario::{Scenario, Start};

use super::Checker;
use super::raster::FreeGrid;

/// The most grid cells the check uses (coarser cells on huge floors).
const MAX_CELLS: f64 = 250_000.0;

/// The cells the robot's centre can reach from its start.
struct Reach {
    grid: FreeGrid,
    flooded: Vec<bool>,
}

impl Reach {
    fn flooded_at(&self, p: Vec2) -> bool {
        self.grid
            .cell(p)
            .is_some_and(|(i, j)| self.flooded[j * self.grid.nx + i])
    }

    /// Floods from the cell of `from` over passable 8-neighbours, a row span at a time: a
    /// span is grown left and right along its row, and the runs of open cells under and over
    /// it (one cell wider each side, for the diagonals) seed the next spans.
    fn flood(&mut self, from: Vec2) {
        let (w, h) = (self.grid.nx, self.grid.ny);
        let Some(start) = self.grid.cell(from) else {
            return;
        };
        let mut cells: Vec<u8> = self
            .grid
            .free_cells()
            .iter()
            .map(|&free| if free { OPEN } else { BLOCKED })
            .collect();
        let mut seeds = vec![start];
        while let Some((i, j)) = seeds.pop() {
            let row = &mut cells[j * w..(j + 1) * w];
            if row[i] != OPEN {
                continue;
            }
            let lo = row[..i]
                .iter()
                .rposition(|&c| c != OPEN)
                .map_or(0, |k| k + 1);
            let hi = i + open_run_len(&row[i..]) - 1;
            row[lo..=hi].fill(FLOODED);
            let (a, b) = (lo.saturating_sub(1), (hi + 1).min(w - 1));
            for next in [j.checked_sub(1), (j + 1 < h).then_some(j + 1)]
                .into_iter()
                .flatten()
            {
                push_run_starts(&cells[next * w + a..=next * w + b], |k| {
                    seeds.push((a + k, next))
                });
            }
        }
        for (flooded, c) in self.flooded.iter_mut().zip(cells) {
            *flooded = c == FLOODED;
        }
    }
}

/// A cell of the flood: a solid's (or the floor edge's) reach, free, or flooded. Only `OPEN` has
/// its lowest bit set, which [`push_run_starts`] tests eight cells at a time.
const BLOCKED: u8 = 0;
const OPEN: u8 = 1;
const FLOODED: u8 = 2;

/// How many cells at the start of `cells` are `OPEN`, eight at a time over open ground (a
/// span's growth along its row is most of a flood's work).
fn open_run_len(cells: &[u8]) -> usize {
    const ALL_OPEN: u64 = 0x0101_0101_0101_0101;
    let mut chunks = cells.chunks_exact(8);
    let mut k = 0;
    for chunk in chunks.by_ref() {
        let word = u64::from_le_bytes(chunk.try_into().expect("eight cells"));
        if word != ALL_OPEN {
            // The lowest byte that differs is the first cell that is not open.
            return k + ((word ^ ALL_OPEN).trailing_zeros() / 8) as usize;
        }
        k += 8;
    }
    let rest = chunks.remainder();
    k + rest.iter().position(|&c| c != OPEN).unwrap_or(rest.len())
}

/// Calls `start` with the index of the first cell of each run of `OPEN` cells in `span`,
/// skipping eight cells at a time where none is open (most of a flood's neighbour rows).
fn push_run_starts(span: &[u8], mut start: impl FnMut(usize)) {
    const LOW_BITS: u64 = 0x0101_0101_0101_0101;
    let mut before = BLOCKED;
    let mut cell_by_cell = |cells: &[u8], offset: usize, before: &mut u8| {
        for (d, &c) in cells.iter().enumerate() {
            if c == OPEN && *before != OPEN {
                start(offset + d);
            }
            *before = c;
        }
    };
    let mut chunks = span.chunks_exact(8);
    let mut k = 0;
    for chunk in chunks.by_ref() {
        let word = u64::from_le_bytes(chunk.try_into().expect("eight cells"));
        if word & LOW_BITS == 0 {
            before = BLOCKED;
        } else {
            cell_by_cell(chunk, k, &mut before);
        }
        k += 8;
    }
    cell_by_cell(chunks.remainder(), k, &mut before);
}

/// Checks that every gate can be reached and driven through from the robot's start.
pub(super) fn gate_routes(c: &mut Checker, s: &Scenario, map: &FloorMap) {
    let r = s.robot.footprint_radius;
    let starts = start_points(s, map);
    let Some(first) = starts.first() else {
        return; // `robot_start` already says the start has no room.
    };
    let res = 0.1_f64.max((map.size.x * map.size.y / MAX_CELLS).sqrt());
    let need = (r - res * std::f64::consts::FRAC_1_SQRT_2).max(0.0);
    let grid = FreeGrid::new(map, map.origin, map.upper(), res, need);
    let cells = grid.nx * grid.ny;
    let mut reach = Reach {
        grid,
        flooded: vec![false; cells],
    };
    reach.flood(*first);
    if let Some(p) = starts.iter().find(|p| !reach.flooded_at(**p)) {
        c.push(
            "robot.start",
            format!(
                "the start region is split by solids: the robot cannot drive from ({:.2}, {:.2}) \
                 to ({:.2}, {:.2}) with its clearance (robot.footprint_radius = {r} m)",
                first.x, first.y, p.x, p.y
            ),
        );
    }
    for (i, g) in map.gates.iter().enumerate() {
        if g.opening <= 2.0 * r {
            continue; // Too narrow: `gate_posts` says so.
        }
        if let Some(why) = gate_blocked(&reach, g, r) {
            c.push(
                format!("gates[{i}]"),
                format!(
                    "no route from the robot's start drives through this gate (robot.footprint_radius \
                     = {r} m, gate centre ({:.2}, {:.2})): {why}",
                    g.mid.x, g.mid.y
                ),
            );
        }
    }
}

/// Where the robot may start: its pose, or a grid of free spots of its start region.
fn start_points(s: &Scenario, map: &FloorMap) -> Vec<Vec2> {
    let r = s.robot.footprint_radius;
    match &s.robot.start {
        Start::Pose { position, .. } => vec![v2(*position)],
        Start::Region { min, max, .. } => {
            const N: usize = 8;
            let (lo, hi) = (v2(*min), v2(*max));
            (0..N * N)
                .map(|k| {
                    let f = |n: usize| (n as f64 + 0.5) / N as f64;
                    lo + (hi - lo).component_mul(&Vec2::new(f(k % N), f(k / N)))
                })
                .filter(|p| map.is_free(*p, r))
                .collect()
        }
    }
}

/// Why gate `g` cannot be driven through, or `None` when it can: somewhere along the opening,
/// a flooded cell whose centre lies behind the gate's line, the cell on the line and a
/// flooded cell whose centre lies ahead of it.
fn gate_blocked(reach: &Reach, g: &GateGeometry, r: f64) -> Option<String> {
    let h = reach.grid.h;
    let half = (g.opening / 2.0 - r).max(0.0);
    let n = ((2.0 * half) / (h * 0.5)).ceil().max(1.0) as usize;
    // A flooded cell near `on`, its centre on the `side` (+1 ahead, -1 behind) of the line.
    let flooded_side = |on: Vec2, side: f64| {
        [0.5, 1.0, 1.5, 2.0].iter().any(|d| {
            let p = on + g.forward * (side * d * h);
            reach.grid.cell(p).is_some_and(|(i, j)| {
                reach.flooded[j * reach.grid.nx + i]
                    && (reach.grid.centre(i, j) - on).dot(&g.forward) * side > 0.0
            })
        })
    };
    let (mut behind, mut ahead) = (false, false);
    for k in 0..=n {
        let t = -half + 2.0 * half * k as f64 / n as f64;
        let on = g.mid + g.across() * t;
        let b = flooded_side(on, -1.0);
        let a = flooded_side(on, 1.0);
        if a && b && reach.flooded_at(on) {
            return None;
        }
        behind |= b;
        ahead |= a;
    }
    Some(
        match (behind, ahead) {
            (true, false) => {
                "the side ahead of the opening is walled off (the robot passes from behind, \
                 along posts.0 -> posts.1 turned 90 degrees counter-clockwise)"
            }
            (false, true) => {
                "the side behind the opening is walled off, so it cannot be passed forward \
                 (posts.0 -> posts.1 turned 90 degrees counter-clockwise); swap the posts to \
                 turn the gate around"
            }
            _ => "walls or obstacles cut the gate off from the start",
        }
        .to_string(),
    )
}

#[cfg(test)]
mod tests {
    use crate::scenario::{Scenario, validate};

    /// How long validation (and its route check) takes on the bundled factory: printed, not
    /// asserted (run with `--nocapture` to see it).
    #[test]
    fn factory_validates_and_reports_the_time() {
        let s = Scenario::bundled("factory").unwrap();
        let t = std::time::Instant::now();
        let issues = validate(&s);
        let all = t.elapsed();
        let map = crate::floor_map::FloorMap::from_scenario(&s);
        let mut c = super::Checker { issues: Vec::new() };
        let t = std::time::Instant::now();
        super::gate_routes(&mut c, &s, &map);
        let route = t.elapsed();
        println!(
            "factory: validate {:.2} ms, of which the route check {:.2} ms",
            all.as_secs_f64() * 1e3,
            route.as_secs_f64() * 1e3
        );
        assert!(issues.is_empty(), "{issues:?}");
        assert!(c.issues.is_empty(), "{:?}", c.issues);
        // With people (the capacity check runs too).
        let s = Scenario::bundled("factory_people").unwrap();
        let t = std::time::Instant::now();
        let issues = validate(&s);
        println!(
            "factory_people: validate {:.2} ms",
            t.elapsed().as_secs_f64() * 1e3
        );
        assert!(issues.is_empty(), "{issues:?}");
    }

    /// A wall 0.35 m behind a gate's line leaves the robot's footprint (radius 0.26 m) room to
    /// come from behind along the wall and cross: the reachability check passes it, though the
    /// scripted follower's route, which needs a straight run into the gate, refuses it. The
    /// same gate turned around passes both, but backed against the floor's edge it cannot be
    /// passed forward.
    #[test]
    fn a_wall_close_behind_a_gate_is_fine_until_the_robot_cannot_fit() {
        let text = |posts: &str, wall: &str| {
            format!(
                "(floor: (size: (10.0, 6.0)), walls: [{wall}], \
                 gates: [(posts: {posts}, colour: (0.0, 1.0, 0.0))], \
                 robot: (start: Pose(position: (1.0, 3.0), heading_deg: 0.0)))"
            )
        };
        let world = |posts: &str, wall: &str| {
            let s: Scenario = ron::from_str(&text(posts, wall)).unwrap();
            let map = crate::floor_map::FloorMap::from_scenario(&s);
            let mut c = super::Checker { issues: Vec::new() };
            super::gate_routes(&mut c, &s, &map);
            c.issues
        };
        let wall = "(from: (4.6, 1.0), to: (4.6, 5.0), thickness: 0.1)";
        assert_eq!(world("((5.0, 4.0), (5.0, 2.0))", wall), vec![]);
        let s: Scenario = ron::from_str(&text("((5.0, 4.0), (5.0, 2.0))", wall)).unwrap();
        let issues = validate(&s);
        assert_eq!(issues.len(), 1, "{issues:?}");
        assert_eq!(issues[0].field, "gates[0]");
        assert!(issues[0].message.contains("too close before the opening"));
        assert_eq!(world("((5.0, 2.0), (5.0, 4.0))", wall), vec![]);
        let s: Scenario = ron::from_str(&text("((5.0, 2.0), (5.0, 4.0))", wall)).unwrap();
        assert_eq!(validate(&s), vec![]);
        let issues = world("((9.8, 2.0), (9.8, 4.0))", "");
        assert_eq!(issues.len(), 1, "{issues:?}");
        assert_eq!(issues[0].field, "gates[0]");
        assert!(
            issues[0]
                .message
                .contains("the side behind the opening is walled off")
        );
    }

    /// The span flood reaches exactly the cells a plain breadth-first flood over the
    /// 8-neighbours reaches, on drawn halls with walls and machines.
    #[test]
    fn the_span_flood_reaches_what_a_cell_by_cell_flood_reaches() {
        use super::{FreeGrid, Reach};
        let s = Scenario::bundled("procedural").unwrap();
        for e in 0..20 {
            let w = s.draw_world(9, e).unwrap();
            let map = crate::floor_map::FloorMap::from_scenario(&w);
            let grid = FreeGrid::new(&map, map.origin, map.upper(), 0.1, 0.2);
            let (nx, ny) = (grid.nx, grid.ny);
            let start = super::start_points(&w, &map)[0];
            let mut reach = Reach {
                grid,
                flooded: vec![false; nx * ny],
            };
            reach.flood(start);
            let mut plain = vec![false; nx * ny];
            let first = reach.grid.cell(start).unwrap();
            let mut queue = std::collections::VecDeque::from([first]);
            plain[first.1 * nx + first.0] = reach.grid.is_free(first.0, first.1);
            while let Some((i, j)) = queue.pop_front() {
                for (di, dj) in (-1..=1).flat_map(|a| (-1..=1).map(move |b| (a, b))) {
                    let (a, b) = (i as isize + di, j as isize + dj);
                    if a < 0 || b < 0 || a >= nx as isize || b >= ny as isize {
                        continue;
                    }
                    let (a, b) = (a as usize, b as usize);
                    if !plain[b * nx + a] && reach.grid.is_free(a, b) {
                        plain[b * nx + a] = true;
                        queue.push_back((a, b));
                    }
                }
            }
            assert_eq!(reach.flooded, plain, "world {e}");
            assert!(plain.iter().filter(|f| **f).count() > nx * ny / 4);
        }
    }
}
