//! Grid path planning on the floor map: a clearance grid (distance to the nearest solid or
//! floor edge at each cell centre), A* over 8-connected cells with a comfort cost near
//! obstacles, and string-pulling so that paths are few straight segments. Used by the scripted
//! gate follower and by the pedestrian models.

use std::cell::RefCell;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

use crate::floor_map::FloorMap;
use crate::geometry::Vec2;

/// A* state reused from plan to plan (per thread). Cells are valid only when their stamp is
/// the current search's, so starting a search costs nothing however large the grid.
#[derive(Default)]
struct Search {
    search: u32,
    cells: Vec<Node>,
    open: BinaryHeap<Reverse<(u64, usize)>>,
}

/// One cell's A* state, kept together so a visit touches one cache line.
#[derive(Debug, Clone, Copy)]
struct Node {
    stamp: u32,
    done: bool,
    from: usize,
    cost: f64,
}

impl Node {
    const FRESH: Node = Node {
        stamp: 0,
        done: false,
        from: usize::MAX,
        cost: f64::INFINITY,
    };
}

impl Search {
    fn begin(&mut self, cells: usize) {
        if self.cells.len() != cells || self.search == u32::MAX {
            self.cells = vec![Node::FRESH; cells];
            self.search = 0;
        }
        self.search += 1;
        self.open.clear();
    }

    /// Cell `i` as this search sees it (fresh when an earlier search left it).
    #[inline]
    fn node(&self, i: usize) -> Node {
        let n = self.cells[i];
        if n.stamp == self.search {
            n
        } else {
            Node::FRESH
        }
    }

    fn g(&self, i: usize) -> f64 {
        self.node(i).cost
    }

    fn parent(&self, i: usize) -> usize {
        self.node(i).from
    }

    fn closed(&self, i: usize) -> bool {
        self.node(i).done
    }

    fn set(&mut self, i: usize, cost: f64, parent: usize) {
        self.cells[i] = Node {
            stamp: self.search,
            done: false,
            from: parent,
            cost,
        };
    }

    fn close(&mut self, i: usize) {
        let n = self.node(i);
        self.cells[i] = Node {
            stamp: self.search,
            done: true,
            ..n
        };
    }
}

thread_local! {
    static SEARCH: RefCell<Search> = RefCell::new(Search::default());
}

/// Distance to the nearest solid (or floor edge) at the centre of every grid cell.
#[derive(Debug, Clone, PartialEq)]
pub struct ClearanceGrid {
    /// The grid's lower-left corner (the floor's origin), metres.
    pub origin: Vec2,
    /// Cell size, metres.
    pub resolution: f64,
    /// Cells along x.
    pub width: usize,
    /// Cells along y.
    pub height: usize,
    clearance: Vec<f32>,
}

/// The cell size of floor-wide planning grids (people's routes, the gate follower), metres.
pub const PLANNER_RESOLUTION: f64 = 0.1;

/// The most cells a floor-wide planning grid has. Floors over 100 x 100 m get cells coarser
/// than [`PLANNER_RESOLUTION`], so building the grid stays bounded (a 10 km floor would
/// otherwise need 10^10 cells and never finish building).
pub const MAX_GRID_CELLS: f64 = 1_000_000.0;

/// The largest clearance a [`ClearanceGrid`] tells apart, metres: people and routes plan with
/// radii and comfort margins well below it.
pub const CLEARANCE_CAP: f64 = 4.0;

/// The cell size for a floor-wide planning grid of a floor of `size` metres.
pub fn grid_resolution(size: Vec2) -> f64 {
    PLANNER_RESOLUTION.max((size.x * size.y / MAX_GRID_CELLS).sqrt())
}

impl ClearanceGrid {
    /// Computes the grid for a floor map. Clearances are exact up to [`CLEARANCE_CAP`]
    /// (beyond it they read as the cap: every planner's radius is far smaller), measured solid
    /// by solid over the cells near it, so large floors with many solids stay cheap.
    pub fn new(map: &FloorMap, resolution: f64) -> Self {
        Self::for_radius(map, resolution, 0.0)
    }

    /// [`Self::new`] for discs up to `radius`: clearances are exact up to the larger of
    /// [`CLEARANCE_CAP`] and `2 radius + 1` metres, beyond every threshold such a disc's plans
    /// compare with.
    pub fn for_radius(map: &FloorMap, resolution: f64, radius: f64) -> Self {
        let width = (map.size.x / resolution).ceil().max(1.0) as usize;
        let height = (map.size.y / resolution).ceil().max(1.0) as usize;
        let clearance = crate::navigation::costmap::banded_clearance(
            map,
            resolution,
            width,
            height,
            CLEARANCE_CAP.max(2.0 * radius + 1.0),
        );
        Self {
            origin: map.origin,
            resolution,
            width,
            height,
            clearance,
        }
    }

    /// A copy in which thin virtual walls along `segments` block passage (clearance is the
    /// distance to the nearest real solid or virtual segment).
    pub fn with_virtual_walls(&self, segments: &[(Vec2, Vec2)]) -> Self {
        let mut out = self.clone();
        for j in 0..self.height {
            for i in 0..self.width {
                let p = self.center((i, j));
                let k = j * self.width + i;
                for &(a, b) in segments {
                    let d = point_segment_distance(p, a, b) as f32;
                    if d < out.clearance[k] {
                        out.clearance[k] = d;
                    }
                }
            }
        }
        out
    }

    /// The cell containing `p`, clamped to the grid.
    pub fn cell(&self, p: Vec2) -> (usize, usize) {
        let p = p - self.origin;
        let i = (p.x / self.resolution)
            .floor()
            .clamp(0.0, (self.width - 1) as f64) as usize;
        let j = (p.y / self.resolution)
            .floor()
            .clamp(0.0, (self.height - 1) as f64) as usize;
        (i, j)
    }

    /// Centre of a cell.
    pub fn center(&self, c: (usize, usize)) -> Vec2 {
        self.origin
            + Vec2::new(
                (c.0 as f64 + 0.5) * self.resolution,
                (c.1 as f64 + 0.5) * self.resolution,
            )
    }

    /// Clearance at a cell centre.
    pub fn clearance(&self, c: (usize, usize)) -> f64 {
        self.clearance[c.1 * self.width + c.0] as f64
    }

    /// Clearance at the cell containing `p`.
    pub fn clearance_at(&self, p: Vec2) -> f64 {
        self.clearance(self.cell(p))
    }

    /// Whether a disc of radius `r` fits along the segment `a -> b` (sampled every half cell).
    pub fn segment_free(&self, a: Vec2, b: Vec2, r: f64) -> bool {
        let len = (b - a).norm();
        let n = (len / (self.resolution * 0.5)).ceil().max(1.0) as usize;
        // Cell-centre clearance can overestimate by up to half a cell diagonal.
        let slack = self.resolution * std::f64::consts::FRAC_1_SQRT_2;
        (0..=n).all(|k| {
            let p = a + (b - a) * (k as f64 / n as f64);
            self.clearance_at(p) >= r + slack
        })
    }

    /// The free cell nearest to `p` (by Manhattan rings), for starts or goals inside obstacles.
    pub fn nearest_free(&self, p: Vec2, r: f64) -> Option<(usize, usize)> {
        let (ci, cj) = self.cell(p);
        let max_ring = self.width.max(self.height);
        for ring in 0..max_ring as isize {
            let mut best: Option<((usize, usize), f64)> = None;
            for dj in -ring..=ring {
                for di in -ring..=ring {
                    if di.abs() != ring && dj.abs() != ring {
                        continue;
                    }
                    let (i, j) = (ci as isize + di, cj as isize + dj);
                    if i < 0 || j < 0 || i >= self.width as isize || j >= self.height as isize {
                        continue;
                    }
                    let c = (i as usize, j as usize);
                    if self.clearance(c) >= r {
                        let d = (self.center(c) - p).norm();
                        if best.is_none_or(|(_, bd)| d < bd) {
                            best = Some((c, d));
                        }
                    }
                }
            }
            if let Some((c, _)) = best {
                return Some(c);
            }
        }
        None
    }

    /// A* from `from` to `to` for a disc of radius `r`, preferring cells with at least
    /// `r + comfort` clearance. Returns waypoints (string-pulled) ending at `to`, or `None`
    /// when no path exists.
    pub fn plan(&self, from: Vec2, to: Vec2, r: f64, comfort: f64) -> Option<Vec<Vec2>> {
        let start = if self.clearance_at(from) >= r {
            self.cell(from)
        } else {
            self.nearest_free(from, r)?
        };
        let goal = if self.clearance_at(to) >= r {
            self.cell(to)
        } else {
            self.nearest_free(to, r)?
        };
        // A straight segment with clearance is what A* plus string-pulling returns anyway (its
        // cells form an 8-connected chain of free cells, and string-pulling keeps the shortcut
        // from the start to the goal), so skip the search: on open floors most plans are this.
        if self.segment_free(from, to, r) {
            return Some(if start == goal { Vec::new() } else { vec![to] });
        }
        let idx = |c: (usize, usize)| c.1 * self.width + c.0;
        let n = self.width * self.height;
        let mut cells = SEARCH.with(|search| {
            let search = &mut *search.borrow_mut();
            search.begin(n);
            let goal_centre = self.center(goal);
            let h = |c: (usize, usize)| (self.center(c) - goal_centre).norm();
            search.set(idx(start), 0.0, usize::MAX);
            // Non-negative f64 bit patterns order like the values; the index breaks ties.
            search.open.push(Reverse((h(start).to_bits(), idx(start))));
            while let Some(Reverse((_, ci))) = search.open.pop() {
                if search.closed(ci) {
                    continue;
                }
                search.close(ci);
                if ci == idx(goal) {
                    break;
                }
                let g = search.g(ci);
                let c = (ci % self.width, ci / self.width);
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
                    if i < 0 || j < 0 || i >= self.width as isize || j >= self.height as isize {
                        continue;
                    }
                    let nc = (i as usize, j as usize);
                    let ni = idx(nc);
                    let cl = self.clearance(nc);
                    if search.closed(ni) || cl < r {
                        continue;
                    }
                    let step = if di != 0 && dj != 0 {
                        std::f64::consts::SQRT_2
                    } else {
                        1.0
                    } * self.resolution;
                    let penalty = if comfort > 0.0 && cl < r + comfort {
                        3.0 * (r + comfort - cl) / comfort
                    } else {
                        0.0
                    };
                    let cost = g + step * (1.0 + penalty);
                    if cost < search.g(ni) {
                        search.set(ni, cost, ci);
                        search.open.push(Reverse(((cost + h(nc)).to_bits(), ni)));
                    }
                }
            }
            if !search.closed(idx(goal)) {
                return None;
            }
            let mut cells = vec![idx(goal)];
            while *cells.last().expect("non-empty") != idx(start) {
                let p = search.parent(*cells.last().expect("non-empty"));
                if p == usize::MAX {
                    return None;
                }
                cells.push(p);
            }
            Some(cells)
        })?;
        cells.reverse();
        let mut points: Vec<Vec2> = cells
            .iter()
            .map(|&i| self.center((i % self.width, i / self.width)))
            .collect();
        points[0] = from;
        let last = points.len() - 1;
        points[last] = to;
        Some(self.string_pull(&points, r))
    }

    /// Drops waypoints that a straight segment can skip with clearance `r`.
    fn string_pull(&self, points: &[Vec2], r: f64) -> Vec<Vec2> {
        if points.len() <= 2 {
            return points[1..].to_vec();
        }
        let mut out = Vec::new();
        let mut anchor = 0;
        while anchor < points.len() - 1 {
            let mut far = anchor + 1;
            for k in (anchor + 2..points.len()).rev() {
                if self.segment_free(points[anchor], points[k], r) {
                    far = k;
                    break;
                }
            }
            out.push(points[far]);
            anchor = far;
        }
        out
    }
}

/// Distance from `p` to the segment `a -> b`.
pub fn point_segment_distance(p: Vec2, a: Vec2, b: Vec2) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + ab * t - p).norm()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    fn pillar_hall() -> FloorMap {
        let s = Scenario::from_ron_str(
            r#"(floor: (size: (10.0, 6.0)),
                obstacles: [(shape: Box(center: (5.0, 3.0), size: (1.0, 4.0)), height: 1.0)],
                gates: [(posts: ((8.0, 4.0), (8.0, 2.0)), colour: (0.0, 1.0, 0.0))],
                robot: (start: Pose(position: (1.0, 3.0), heading_deg: 0.0)))"#,
            "test",
        )
        .unwrap();
        FloorMap::from_scenario(&s)
    }

    #[test]
    fn plans_around_an_obstacle() {
        let grid = ClearanceGrid::new(&pillar_hall(), 0.1);
        let path = grid
            .plan(Vec2::new(1.0, 3.0), Vec2::new(9.0, 3.0), 0.3, 0.2)
            .unwrap();
        assert!((path.last().unwrap() - Vec2::new(9.0, 3.0)).norm() < 1e-9);
        let mut prev = Vec2::new(1.0, 3.0);
        for p in &path {
            assert!(
                grid.segment_free(prev, *p, 0.3 - 0.08),
                "segment {prev} -> {p} is blocked"
            );
            prev = *p;
        }
        assert!(path.len() >= 2, "must go around the obstacle: {path:?}");
    }

    #[test]
    fn a_clear_line_is_one_segment_and_searches_do_not_leak_into_each_other() {
        let grid = ClearanceGrid::new(&pillar_hall(), 0.1);
        let (a, b) = (Vec2::new(1.0, 1.0), Vec2::new(3.5, 5.0));
        assert_eq!(grid.plan(a, b, 0.3, 0.2), Some(vec![b]));
        assert_eq!(grid.plan(a, a, 0.3, 0.2), Some(vec![]));
        // A search on a grid of another size, and one that fails, leave no state behind.
        let around = grid.plan(Vec2::new(1.0, 3.0), Vec2::new(9.0, 3.0), 0.3, 0.2);
        let coarse = ClearanceGrid::new(&pillar_hall(), 0.25);
        assert!(
            coarse
                .plan(Vec2::new(1.0, 3.0), Vec2::new(9.0, 3.0), 0.3, 0.2)
                .is_some()
        );
        assert_eq!(
            grid.plan(Vec2::new(1.0, 3.0), Vec2::new(9.0, 3.0), 5.0, 0.2),
            None
        );
        assert_eq!(
            grid.plan(Vec2::new(1.0, 3.0), Vec2::new(9.0, 3.0), 0.3, 0.2),
            around
        );
        let fresh = std::thread::spawn(move || {
            ClearanceGrid::new(&pillar_hall(), 0.1).plan(
                Vec2::new(1.0, 3.0),
                Vec2::new(9.0, 3.0),
                0.3,
                0.2,
            )
        })
        .join()
        .unwrap();
        assert_eq!(fresh, around);
    }
}
