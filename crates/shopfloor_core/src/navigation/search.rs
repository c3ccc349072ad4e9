//! A* over a [`CostGrid`]: 8-connected cell moves, each costing its length times one plus the
//! cost weight times the cell's inflated cost (so routes keep to the middle of aisles, as
//! Nav2's planners do on an inflated costmap), lethal cells and the cells a search blocks
//! (virtual walls on gate lines, people in the way) closed, and an octile heuristic, which never
//! overestimates. Then the cell path is shortened into few straight segments where a straight
//! line runs through no costlier cells than the stretch it replaces, so shortcuts never cut
//! toward a solid.
//!
//! The search keeps its state per thread and stamps its cells per search, so starting a search
//! costs nothing however large the grid. Ties are broken by cell index: results depend only on
//! the grid and the query.

use std::cell::RefCell;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

use super::costmap::{CostGrid, LETHAL, MAX_INFLATED};
use crate::geometry::Vec2;

/// Scratch of one thread's searches.
#[derive(Default)]
struct Scratch {
    search: u32,
    seen: Vec<u32>,
    closed: Vec<u32>,
    blocked: Vec<u32>,
    /// Cells that cost extra this search (stamped like `blocked`), and how much, metres.
    tolled: Vec<u32>,
    toll: Vec<f32>,
    g: Vec<f32>,
    parent: Vec<u32>,
    open: BinaryHeap<Reverse<u64>>,
}

impl Scratch {
    fn begin(&mut self, cells: usize) {
        if self.seen.len() != cells || self.search == u32::MAX {
            self.seen = vec![0; cells];
            self.closed = vec![0; cells];
            self.blocked = vec![0; cells];
            self.tolled = vec![0; cells];
            self.toll = vec![0.0; cells];
            self.g = vec![f32::INFINITY; cells];
            self.parent = vec![u32::MAX; cells];
            self.search = 0;
        }
        self.search += 1;
        self.open.clear();
    }

    fn g(&self, i: usize) -> f32 {
        if self.seen[i] == self.search {
            self.g[i]
        } else {
            f32::INFINITY
        }
    }

    fn is_blocked(&self, i: usize) -> bool {
        self.blocked[i] == self.search
    }
}

thread_local! {
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
}

/// What a search may not enter besides lethal cells: segments (virtual walls, rasterised as
/// supercover lines so they cannot be slipped through diagonally) and discs (people in the
/// way), both in metres; and segments that may be crossed at a toll (extra metres of route
/// for entering one of their cells).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Blocks {
    /// Thin walls.
    pub segments: Vec<(Vec2, Vec2)>,
    /// Discs: centre and radius.
    pub discs: Vec<(Vec2, f64)>,
    /// Segments crossed at a toll: ends and the toll, metres.
    pub tolls: Vec<(Vec2, Vec2, f64)>,
}

impl Blocks {
    /// No blocks.
    pub fn none() -> Self {
        Self::default()
    }
}

/// How a search weighs inflated costs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchCosts {
    /// Extra cost per metre of a cell at the lethal radius, in metres: a move through a cell of
    /// cost `c` costs `length * (1 + weight * c / 254)`.
    pub weight: f64,
}

/// A planned path: its points from the start to the goal (the start included) and the cells
/// it was planned through.
#[derive(Debug, Clone, PartialEq)]
pub struct GridPath {
    /// Waypoints, metres: the start, the corners of the shortened path, the goal.
    pub points: Vec<Vec2>,
    /// Cells the search expanded (for benches and tests).
    pub expanded: usize,
}

/// A* from `from` to `to`. A start or goal in a lethal or blocked cell is moved to the nearest
/// open cell within `snap` metres (the path then starts or ends with a straight step to it);
/// `None` when there is none or no path.
pub fn plan(
    grid: &CostGrid,
    from: Vec2,
    to: Vec2,
    blocks: &Blocks,
    costs: SearchCosts,
    snap: f64,
) -> Option<GridPath> {
    SCRATCH.with(|scratch| {
        let scratch = &mut *scratch.borrow_mut();
        scratch.begin(grid.len());
        mark_blocks(grid, scratch, blocks, costs);
        let start = open_cell_near(grid, scratch, from, snap)?;
        let goal = open_cell_near(grid, scratch, to, snap)?;
        let (cells, expanded) = astar(grid, scratch, start, goal, costs)?;
        let mut points = shorten(grid, scratch, &cells, costs);
        // The exact ends, not the cells' centres.
        points[0] = from;
        *points.last_mut().expect("a path has a cell") = to;
        if cells.len() == 1 && from != to {
            points = vec![from, to];
        }
        Some(GridPath { points, expanded })
    })
}

/// Adds `toll` to cell `c` of this search (the larger of two tolls on one cell).
fn add_toll(scratch: &mut Scratch, c: usize, toll: f32) {
    if scratch.tolled[c] != scratch.search {
        scratch.tolled[c] = scratch.search;
        scratch.toll[c] = toll;
    } else if toll > scratch.toll[c] {
        scratch.toll[c] = toll;
    }
}

fn mark_blocks(grid: &CostGrid, scratch: &mut Scratch, blocks: &Blocks, costs: SearchCosts) {
    let stamp = scratch.search;
    for &(a, b, toll) in &blocks.tolls {
        grid.line_cells(a, b, |c| {
            add_toll(scratch, c, toll as f32);
            true
        });
    }
    for &(a, b) in &blocks.segments {
        grid.line_cells(a, b, |c| {
            scratch.blocked[c] = stamp;
            true
        });
        halo(grid, scratch, a, b, costs);
    }
    for &(c, r) in &blocks.discs {
        let (Some(lo), Some(hi)) = (
            grid.cell_clamped(c - Vec2::new(r, r)),
            grid.cell_clamped(c + Vec2::new(r, r)),
        ) else {
            continue;
        };
        let ((i0, j0), (i1, j1)) = (grid.coords(lo), grid.coords(hi));
        for j in j0..=j1 {
            for i in i0..=i1 {
                let cell = j * grid.width() + i;
                if (grid.centre(cell) - c).norm() <= r {
                    scratch.blocked[cell] = stamp;
                }
            }
        }
    }
}

/// Inflates a virtual wall as solids are inflated: the cells near it cost what a cell that far
/// beyond the lethal radius costs, so routes keep off the line a gate's miss is judged on,
/// rather than running along it.
fn halo(grid: &CostGrid, scratch: &mut Scratch, a: Vec2, b: Vec2, costs: SearchCosts) {
    let inflation = grid.inflation();
    let band = inflation.inflation_radius - inflation.lethal_radius;
    if band <= 0.0 || costs.weight <= 0.0 {
        return;
    }
    let r = Vec2::new(band, band);
    let (Some(lo), Some(hi)) = (
        grid.cell_clamped(a.inf(&b) - r),
        grid.cell_clamped(a.sup(&b) + r),
    ) else {
        return;
    };
    let ((i0, j0), (i1, j1)) = (grid.coords(lo), grid.coords(hi));
    let res = grid.resolution();
    for j in j0..=j1 {
        for i in i0..=i1 {
            let c = j * grid.width() + i;
            let d = crate::planning::point_segment_distance(grid.centre(c), a, b);
            if d < band {
                let toll = res * costs.weight * (-inflation.cost_scaling * d).exp();
                add_toll(scratch, c, toll as f32);
            }
        }
    }
}

fn is_open(grid: &CostGrid, scratch: &Scratch, cell: usize) -> bool {
    !grid.is_lethal(cell) && !scratch.is_blocked(cell)
}

/// The open cell nearest to `p` (by distance between centres) within `snap` metres.
fn open_cell_near(grid: &CostGrid, scratch: &Scratch, p: Vec2, snap: f64) -> Option<usize> {
    let here = grid.cell_clamped(p)?;
    if is_open(grid, scratch, here) && grid.cell(p).is_some() {
        return Some(here);
    }
    let rings = (snap / grid.resolution()).ceil() as isize;
    let (ci, cj) = grid.coords(here);
    let mut best: Option<(f64, usize)> = None;
    for ring in 1..=rings {
        for dj in -ring..=ring {
            for di in -ring..=ring {
                if di.abs() != ring && dj.abs() != ring {
                    continue;
                }
                let (i, j) = (ci as isize + di, cj as isize + dj);
                if i < 0 || j < 0 || i >= grid.width() as isize || j >= grid.height() as isize {
                    continue;
                }
                let cell = j as usize * grid.width() + i as usize;
                if !is_open(grid, scratch, cell) {
                    continue;
                }
                let d = (grid.centre(cell) - p).norm();
                if d <= snap && best.is_none_or(|(bd, bc)| d < bd || (d == bd && cell < bc)) {
                    best = Some((d, cell));
                }
            }
        }
        // A later ring's cells are at least `ring` cells away: none can beat a hit closer than
        // that.
        if let Some((d, _)) = best
            && d <= ring as f64 * grid.resolution()
        {
            break;
        }
    }
    best.map(|(_, c)| c)
}

/// The open cells a robot's centre can reach from `from` (snapped to the nearest open cell
/// within `snap` metres) without entering a lethal or blocked cell: an 8-connected flood, the
/// same moves A* makes, filled a row's run of open cells at a time.
#[derive(Debug, Clone, PartialEq)]
pub struct Reach {
    reached: Vec<bool>,
}

impl Reach {
    /// Floods the grid from `from`; an empty reach when no open cell lies within `snap`.
    pub fn flood(grid: &CostGrid, from: Vec2, blocks: &Blocks, snap: f64) -> Self {
        SCRATCH.with(|scratch| {
            let s = &mut *scratch.borrow_mut();
            s.begin(grid.len());
            mark_blocks(grid, s, blocks, SearchCosts { weight: 0.0 });
            let mut reached = vec![false; grid.len()];
            let Some(start) = open_cell_near(grid, s, from, snap) else {
                return Self { reached };
            };
            flood_runs(grid.width(), grid.height(), start, &mut reached, |c| {
                is_open(grid, s, c)
            });
            Self { reached }
        })
    }

    /// Whether the cell is reached.
    pub fn reached(&self, cell: usize) -> bool {
        self.reached[cell]
    }

    /// Whether a point is reached: its cell, or (when that is lethal) a reached cell within
    /// `snap` metres, as a search from it would start.
    pub fn reaches(&self, grid: &CostGrid, p: Vec2, snap: f64) -> bool {
        let Some(here) = grid.cell_clamped(p) else {
            return false;
        };
        if self.reached[here] {
            return true;
        }
        let rings = (snap / grid.resolution()).ceil() as isize;
        let (ci, cj) = grid.coords(here);
        for dj in -rings..=rings {
            for di in -rings..=rings {
                let (i, j) = (ci as isize + di, cj as isize + dj);
                if i < 0 || j < 0 || i >= grid.width() as isize || j >= grid.height() as isize {
                    continue;
                }
                let cell = j as usize * grid.width() + i as usize;
                if self.reached[cell] && (grid.centre(cell) - p).norm() <= snap {
                    return true;
                }
            }
        }
        false
    }

    /// The reached cell nearest to `p` (its centre), if any is reached.
    pub fn nearest(&self, grid: &CostGrid, p: Vec2) -> Option<Vec2> {
        self.reached
            .iter()
            .enumerate()
            .filter(|(_, r)| **r)
            .map(|(c, _)| grid.centre(c))
            .min_by(|a, b| (a - p).norm().total_cmp(&(b - p).norm()))
    }
}

/// Marks in `reached` every cell 8-connected to `start` through cells that are `open` (a
/// `width` x `height` grid, row-major; `start` is taken as open): a scanline fill. A seed fills
/// the whole run of open cells along its row, and seeds one cell of each run of open, unfilled
/// cells in the rows above and below that touches it (diagonals included). A run is always
/// filled whole, so a seed found filled when its turn comes has nothing left to do.
fn flood_runs(
    width: usize,
    height: usize,
    start: usize,
    reached: &mut [bool],
    open: impl Fn(usize) -> bool,
) {
    let fresh = |reached: &[bool], c: usize| !reached[c] && open(c);
    let mut seeds = vec![start];
    while let Some(seed) = seeds.pop() {
        if reached[seed] {
            continue;
        }
        let (row, i) = (seed / width, seed % width);
        let base = row * width;
        reached[seed] = true;
        let (mut lo, mut hi) = (i, i);
        while lo > 0 && fresh(reached, base + lo - 1) {
            lo -= 1;
            reached[base + lo] = true;
        }
        while hi + 1 < width && fresh(reached, base + hi + 1) {
            hi += 1;
            reached[base + hi] = true;
        }
        let (from, to) = (lo.saturating_sub(1), (hi + 1).min(width - 1));
        for next in [row.wrapping_sub(1), row + 1] {
            if next >= height {
                continue;
            }
            let nb = next * width;
            let mut in_run = false;
            for k in from..=to {
                let here = fresh(reached, nb + k);
                if here && !in_run {
                    seeds.push(nb + k);
                }
                in_run = here;
            }
        }
    }
}

/// The octile distance between two cells, metres.
fn octile(grid: &CostGrid, a: usize, b: usize) -> f32 {
    octile_between(grid.coords(a), grid.coords(b), grid.resolution() as f32)
}

/// The octile distance between cells at (column, row) `a` and `b` of cells `res` wide.
#[inline]
fn octile_between(a: (usize, usize), b: (usize, usize), res: f32) -> f32 {
    let (dx, dy) = (a.0.abs_diff(b.0) as f32, a.1.abs_diff(b.1) as f32);
    let (lo, hi) = if dx < dy { (dx, dy) } else { (dy, dx) };
    (hi + (std::f32::consts::SQRT_2 - 1.0) * lo) * res
}

/// The search proper: the cells from `start` to `goal`, and how many were expanded.
fn astar(
    grid: &CostGrid,
    s: &mut Scratch,
    start: usize,
    goal: usize,
    costs: SearchCosts,
) -> Option<(Vec<usize>, usize)> {
    let (w, h) = (grid.width(), grid.height());
    let res = grid.resolution() as f32;
    let weight = (costs.weight / MAX_INFLATED as f64) as f32;
    let stamp = s.search;
    let key = |f: f32, cell: usize| ((f.to_bits() as u64) << 32) | cell as u64;
    s.seen[start] = stamp;
    s.g[start] = 0.0;
    s.parent[start] = u32::MAX;
    let goal_at = grid.coords(goal);
    s.open.push(Reverse(key(octile(grid, start, goal), start)));
    let costs_of = grid.costs();
    let mut expanded = 0;
    const MOVES: [(isize, isize, f32); 8] = [
        (1, 0, 1.0),
        (-1, 0, 1.0),
        (0, 1, 1.0),
        (0, -1, 1.0),
        (1, 1, std::f32::consts::SQRT_2),
        (-1, 1, std::f32::consts::SQRT_2),
        (1, -1, std::f32::consts::SQRT_2),
        (-1, -1, std::f32::consts::SQRT_2),
    ];
    while let Some(Reverse(k)) = s.open.pop() {
        let cell = (k & 0xffff_ffff) as usize;
        if s.closed[cell] == stamp {
            continue;
        }
        s.closed[cell] = stamp;
        expanded += 1;
        if cell == goal {
            break;
        }
        let g = s.g[cell];
        let (i, j) = ((cell % w) as isize, (cell / w) as isize);
        for &(di, dj, len) in &MOVES {
            let (ni, nj) = (i + di, j + dj);
            if ni < 0 || nj < 0 || ni >= w as isize || nj >= h as isize {
                continue;
            }
            let n = nj as usize * w + ni as usize;
            let c = costs_of[n];
            if c == LETHAL || s.closed[n] == stamp || s.blocked[n] == stamp {
                continue;
            }
            let mut ng = g + len * res * (1.0 + weight * c as f32);
            if s.tolled[n] == stamp {
                ng += s.toll[n];
            }
            if ng < s.g(n) {
                s.seen[n] = stamp;
                s.g[n] = ng;
                s.parent[n] = cell as u32;
                let h = octile_between((ni as usize, nj as usize), goal_at, res);
                s.open.push(Reverse(key(ng + h, n)));
            }
        }
    }
    if s.closed[goal] != stamp {
        return None;
    }
    let mut cells = vec![goal];
    let mut at = goal;
    while at != start {
        at = s.parent[at] as usize;
        cells.push(at);
    }
    cells.reverse();
    Some((cells, expanded))
}

/// Shortens a cell path into straight segments: from each corner, a far cell ahead that a
/// straight line reaches through open cells at no more cost (by the search's own measure, the
/// line's length times its cells' mean cost factor, tolls added) than the stretch of path it
/// replaces, and through no cell costlier than the stretch's costliest, so a shortcut never
/// cuts toward a solid. The cell is found by doubling the stretch until a line
/// fails, then halving between the last clear and the first failed one, so a path of `n` cells
/// costs about `n log n` cell visits however long its straight runs.
fn shorten(grid: &CostGrid, s: &Scratch, cells: &[usize], costs: SearchCosts) -> Vec<Vec2> {
    let weight = costs.weight / MAX_INFLATED as f64;
    let clear = |from: usize, to: usize| {
        let (a, b) = (grid.centre(cells[from]), grid.centre(cells[to]));
        let worst = cells[from..=to]
            .iter()
            .map(|&c| grid.cost(c))
            .max()
            .unwrap_or(0);
        let (mut sum, mut n, mut tolls) = (0.0, 0usize, 0.0);
        let open = grid.line_cells(a, b, |c| {
            sum += 1.0 + weight * grid.cost(c) as f64;
            n += 1;
            if s.tolled[c] == s.search {
                tolls += s.toll[c] as f64;
            }
            is_open(grid, s, c) && grid.cost(c) <= worst
        });
        let stretch = (s.g[cells[to]] - s.g[cells[from]]) as f64;
        open && (b - a).norm() * sum / n as f64 + tolls <= stretch + 1e-4
    };
    let mut points = vec![grid.centre(cells[0])];
    let mut anchor = 0;
    let last = cells.len() - 1;
    while anchor < last {
        let mut good = anchor + 1;
        let mut step = 2;
        let mut bad = None;
        while good < last {
            let k = (anchor + step).min(last);
            if clear(anchor, k) {
                good = k;
                step *= 2;
            } else {
                bad = Some(k);
                break;
            }
        }
        if let Some(mut hi) = bad {
            while hi - good > 1 {
                let mid = (good + hi) / 2;
                if clear(anchor, mid) {
                    good = mid;
                } else {
                    hi = mid;
                }
            }
        }
        points.push(grid.centre(cells[good]));
        anchor = good;
    }
    points
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::floor_map::FloorMap;
    use crate::navigation::costmap::Inflation;
    use crate::scenario::Scenario;

    fn grid_of(text: &str, inflation_radius: f64) -> CostGrid {
        CostGrid::new(
            &map_of(text),
            Inflation {
                resolution: 0.1,
                lethal_radius: 0.34,
                inflation_radius,
                cost_scaling: 3.0,
            },
        )
    }

    fn map_of(text: &str) -> FloorMap {
        FloorMap::from_scenario(&Scenario::from_ron_str(text, "test").unwrap())
    }

    const OPEN: &str = r#"(floor: (size: (10.0, 6.0)),
        gates: [(posts: ((9.0, 4.0), (9.0, 2.0)), colour: (0.0, 1.0, 0.0))],
        robot: (start: Pose(position: (1.0, 1.0), heading_deg: 0.0)))"#;

    const PILLAR: &str = r#"(floor: (size: (10.0, 6.0)),
        obstacles: [(shape: Box(center: (5.0, 2.5), size: (1.0, 5.0)), height: 1.0)],
        gates: [(posts: ((9.0, 4.0), (9.0, 2.0)), colour: (0.0, 1.0, 0.0))],
        robot: (start: Pose(position: (1.0, 1.0), heading_deg: 0.0)))"#;

    /// The cells a cell-by-cell 8-connected flood reaches, for checking the scanline fill.
    fn flood_cell_by_cell(w: usize, h: usize, start: usize, open: &[bool]) -> Vec<bool> {
        let mut reached = vec![false; w * h];
        let mut stack = vec![start];
        reached[start] = true;
        while let Some(c) = stack.pop() {
            let (i, j) = ((c % w) as isize, (c / w) as isize);
            for dj in -1..=1 {
                for di in -1..=1 {
                    let (ni, nj) = (i + di, j + dj);
                    if ni < 0 || nj < 0 || ni >= w as isize || nj >= h as isize {
                        continue;
                    }
                    let n = nj as usize * w + ni as usize;
                    if !reached[n] && open[n] {
                        reached[n] = true;
                        stack.push(n);
                    }
                }
            }
        }
        reached
    }

    proptest::proptest! {
        /// The scanline fill reaches exactly the cells a cell-by-cell flood does, on grids
        /// from nearly open to nearly closed.
        #[test]
        fn scanline_fill_reaches_what_a_cell_flood_does(
            w in 1usize..40,
            h in 1usize..40,
            density in 0.0f64..0.8,
            seed in proptest::prelude::any::<u64>(),
        ) {
            use rand::{RngExt, SeedableRng};
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let open: Vec<bool> = (0..w * h).map(|_| !rng.random_bool(density)).collect();
            let start = rng.random_range(0..w * h);
            let mut reached = vec![false; w * h];
            flood_runs(w, h, start, &mut reached, |c| open[c]);
            proptest::prop_assert_eq!(reached, flood_cell_by_cell(w, h, start, &open));
        }
    }

    fn length(points: &[Vec2]) -> f64 {
        points.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
    }

    /// Every point of the path keeps the lethal radius less half a cell diagonal from every
    /// solid and edge (measured exactly on the floor map).
    fn keeps_clear(map: &FloorMap, points: &[Vec2]) {
        for w in points.windows(2) {
            for k in 0..=100 {
                let p = w[0] + (w[1] - w[0]) * (k as f64 / 100.0);
                let edge = (p - map.origin).min().min((map.upper() - p).min());
                let clearance = map.clearance(p).min(edge);
                assert!(
                    clearance >= 0.34 - 0.0708,
                    "{p} is {clearance} m from a solid"
                );
            }
        }
    }

    /// On an open floor the route is the straight line; around a wall of known length it is
    /// the shortest way round, to within the grid's corner slack.
    #[test]
    fn routes_have_the_known_shortest_lengths() {
        let costs = SearchCosts { weight: 0.0 };
        let grid = grid_of(OPEN, 0.34);
        let (a, b) = (Vec2::new(1.0, 1.0), Vec2::new(8.0, 5.0));
        let path = plan(&grid, a, b, &Blocks::none(), costs, 0.5).unwrap();
        assert_eq!(path.points, vec![a, b]);
        // The pillar leaves a 1 m gap at the top (y 5 to 6): the centre keeps 0.34 m from the
        // pillar's corner (5.5, 5.0)... going over the top means passing (4.5, 5.34) and
        // (5.5, 5.34) at least.
        let grid = grid_of(PILLAR, 0.34);
        let (a, b) = (Vec2::new(1.0, 1.0), Vec2::new(9.0, 1.0));
        let path = plan(&grid, a, b, &Blocks::none(), costs, 0.5).unwrap();
        let c0 = Vec2::new(
            4.5 - 0.34 * std::f64::consts::FRAC_1_SQRT_2,
            5.0 + 0.34 * std::f64::consts::FRAC_1_SQRT_2,
        );
        let c1 = Vec2::new(
            5.5 + 0.34 * std::f64::consts::FRAC_1_SQRT_2,
            5.0 + 0.34 * std::f64::consts::FRAC_1_SQRT_2,
        );
        let shortest = (c0 - a).norm() + (c1 - c0).norm() + (b - c1).norm();
        let got = length(&path.points);
        assert!(got >= shortest - 0.05, "{got} < {shortest}");
        assert!(
            got <= shortest + 0.3,
            "{got} vs {shortest}: {:?}",
            path.points
        );
        keeps_clear(&map_of(PILLAR), &path.points);
    }

    /// With inflation costs the route keeps to the middle of a corridor; without, it may hug
    /// the wall.
    #[test]
    fn inflation_keeps_routes_in_the_middle_of_a_corridor() {
        let corridor = r#"(floor: (size: (12.0, 3.0)),
            gates: [(posts: ((11.0, 2.0), (11.0, 1.0)), colour: (0.0, 1.0, 0.0))],
            robot: (start: Pose(position: (1.0, 0.5), heading_deg: 0.0)))"#;
        let grid = grid_of(corridor, 1.5);
        let (a, b) = (Vec2::new(0.5, 0.5), Vec2::new(11.5, 0.5));
        let hug = plan(
            &grid,
            a,
            b,
            &Blocks::none(),
            SearchCosts { weight: 0.0 },
            0.5,
        )
        .unwrap();
        let mid = plan(
            &grid,
            a,
            b,
            &Blocks::none(),
            SearchCosts { weight: 5.0 },
            0.5,
        )
        .unwrap();
        let max_y = |p: &GridPath| p.points.iter().map(|q| q.y).fold(0.0, f64::max);
        assert!(max_y(&hug) < 0.6, "{:?}", hug.points);
        assert!(max_y(&mid) > 1.2, "{:?}", mid.points);
        keeps_clear(&map_of(corridor), &mid.points);
    }

    /// A blocked segment across the floor leaves no path; a gap in it is taken; a disc in the
    /// way is gone round. The same query gives the same path again (after other searches).
    #[test]
    fn blocks_close_cells_and_searches_do_not_leak_into_each_other() {
        let costs = SearchCosts { weight: 3.0 };
        let grid = grid_of(OPEN, 1.0);
        let (a, b) = (Vec2::new(1.0, 3.0), Vec2::new(9.0, 3.0));
        let wall = Blocks {
            segments: vec![(Vec2::new(5.0, -1.0), Vec2::new(5.0, 7.0))],
            discs: vec![],
            tolls: vec![],
        };
        assert!(plan(&grid, a, b, &wall, costs, 0.5).is_none());
        let gap = Blocks {
            segments: vec![
                (Vec2::new(5.0, -1.0), Vec2::new(5.0, 3.5)),
                (Vec2::new(5.0, 4.5), Vec2::new(5.0, 7.0)),
            ],
            discs: vec![],
            tolls: vec![],
        };
        let through = plan(&grid, a, b, &gap, costs, 0.5).unwrap();
        assert!(
            through
                .points
                .iter()
                .any(|p| (p.x - 5.0).abs() < 0.6 && p.y > 3.4)
        );
        let disc = Blocks {
            segments: vec![],
            discs: vec![(Vec2::new(5.0, 3.0), 1.0)],
            tolls: vec![],
        };
        let round = plan(&grid, a, b, &disc, costs, 0.5).unwrap();
        for w in round.points.windows(2) {
            grid.line_cells(w[0], w[1], |c| {
                assert!((grid.centre(c) - Vec2::new(5.0, 3.0)).norm() > 0.9);
                true
            });
        }
        let again = plan(&grid, a, b, &gap, costs, 0.5).unwrap();
        assert_eq!(again, through);
        let plain = plan(&grid, a, b, &Blocks::none(), costs, 0.5).unwrap();
        assert_eq!(plain.points, vec![a, b]);
    }

    /// A tolled segment is crossed only when the way round is longer than its toll.
    #[test]
    fn tolls_send_routes_round_unless_the_way_round_is_too_long() {
        let costs = SearchCosts { weight: 0.0 };
        let grid = grid_of(OPEN, 0.34);
        let (a, b) = (Vec2::new(1.0, 3.0), Vec2::new(9.0, 3.0));
        // A wall across the floor with a tolled gap in its middle and a free gap at its top.
        let wall = |toll: f64| Blocks {
            segments: vec![
                (Vec2::new(5.0, -1.0), Vec2::new(5.0, 2.5)),
                (Vec2::new(5.0, 3.5), Vec2::new(5.0, 4.6)),
            ],
            discs: vec![],
            tolls: vec![(Vec2::new(5.0, 2.5), Vec2::new(5.0, 3.5), toll)],
        };
        let through = plan(&grid, a, b, &wall(0.5), costs, 0.5).unwrap();
        assert!(length(&through.points) < 8.8, "{:?}", through.points);
        let round = plan(&grid, a, b, &wall(5.0), costs, 0.5).unwrap();
        assert!(round.points.iter().any(|p| p.y > 4.5), "{:?}", round.points);
    }

    /// A flood reaches what A* can: both sides of a wall with a gap, one side without.
    #[test]
    fn a_flood_reaches_what_a_search_reaches() {
        let grid = grid_of(OPEN, 1.0);
        let (a, b) = (Vec2::new(1.0, 3.0), Vec2::new(9.0, 3.0));
        let wall = Blocks {
            segments: vec![(Vec2::new(5.0, -1.0), Vec2::new(5.0, 7.0))],
            discs: vec![],
            tolls: vec![],
        };
        let reach = Reach::flood(&grid, a, &wall, 0.5);
        assert!(reach.reaches(&grid, a, 0.5));
        assert!(!reach.reaches(&grid, b, 0.5));
        let near = reach.nearest(&grid, b).unwrap();
        assert!(near.x < 5.0 && near.x > 4.7, "{near}");
        let open = Reach::flood(&grid, a, &Blocks::none(), 0.5);
        assert!(open.reaches(&grid, b, 0.5));
        assert!(plan(&grid, a, b, &wall, SearchCosts { weight: 0.0 }, 0.5).is_none());
    }

    /// A start inside a solid's lethal zone snaps to the nearest open cell.
    #[test]
    fn starts_in_lethal_cells_snap_to_open_ones() {
        let grid = grid_of(PILLAR, 0.34);
        let inside = Vec2::new(4.4, 1.0);
        let path = plan(
            &grid,
            inside,
            Vec2::new(1.0, 1.0),
            &Blocks::none(),
            SearchCosts { weight: 0.0 },
            0.5,
        )
        .unwrap();
        assert_eq!(path.points[0], inside);
        assert!(
            plan(
                &grid,
                Vec2::new(5.0, 1.0),
                Vec2::new(1.0, 1.0),
                &Blocks::none(),
                SearchCosts { weight: 0.0 },
                0.3
            )
            .is_none()
        );
    }
}
