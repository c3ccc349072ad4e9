//! The inflated cost grid of the static world, as Nav2's inflation layer builds it: every
//! cell's clearance (the exact distance from its centre to the nearest solid or floor edge,
//! measured up to the inflation radius), lethal where the robot's centre would bring its
//! footprint (plus a safety margin) into a solid, and a cost decaying exponentially with the
//! distance beyond that, zero past the inflation radius.
//!
//! Clearances are exact at cell centres (each solid's footprint is measured over the cells of
//! its bounds grown by the inflation radius), and a straight move between two neighbouring
//! non-lethal centres keeps at least the lethal radius less half a cell diagonal from every
//! solid, so a margin of at least half a cell diagonal (0.071 m at 0.1 m cells) keeps a route
//! of cell moves collision-free for the footprint.

use super::fixed_layer::{LayerKey, is_moved, layer};
use crate::floor_map::FloorMap;
use crate::geometry::{Footprint, Vec2};

/// The clearance at the centre of every cell of a `width` x `height` grid of `resolution`
/// from the floor map's origin: the exact distance to the nearest solid or floor edge, capped at
/// `band` (each solid is measured only over the cells within `band` of its bounds, so the cost
/// grows with the solids' area, not the floor's times their number). Below the cap the values
/// are bit for bit `min(FloorMap::clearance, edge distance)` at the centres, as `f32`.
///
/// Everything but the gates' posts is measured once per thread for a map and reused for the
/// next world on the same map (see [`forget_fixed_layers`](super::forget_fixed_layers)); the
/// result is the same either way.
pub fn banded_clearance(
    map: &FloorMap,
    resolution: f64,
    width: usize,
    height: usize,
    band: f64,
) -> Vec<f32> {
    let raster = Raster {
        origin: map.origin,
        resolution,
        width,
        height,
    };
    let key = LayerKey::of(map, resolution, width, height, band);
    let fixed = layer(key, |key| fixed_clearance(key, &raster));
    let mut clearance = Vec::clone(&fixed);
    for solid in map.solids.iter().filter(|s| is_moved(s.kind)) {
        raster.lower_to(&mut clearance, &solid.footprint, band);
    }
    clearance
}

/// The clearance to the floor's edges and the solids of `key`.
fn fixed_clearance(key: &LayerKey, raster: &Raster) -> Vec<f32> {
    let (width, height, resolution, band) = (key.width, key.height, key.resolution, key.band);
    let mut clearance = Vec::with_capacity(width * height);
    // The floor's edges, one row and one column test at a time.
    let edge_x: Vec<f64> = (0..width)
        .map(|i| {
            let x = (i as f64 + 0.5) * resolution;
            x.min(key.size.x - x)
        })
        .collect();
    for j in 0..height {
        let y = (j as f64 + 0.5) * resolution;
        let edge_y = y.min(key.size.y - y);
        clearance.extend(
            edge_x
                .iter()
                .map(|&ex| ex.min(edge_y).clamp(0.0, band) as f32),
        );
    }
    for footprint in &key.solids {
        raster.lower_to(&mut clearance, footprint, band);
    }
    clearance
}

/// The geometry of a grid, for measuring footprints over it.
struct Raster {
    origin: Vec2,
    resolution: f64,
    width: usize,
    height: usize,
}

impl Raster {
    fn centre_x(&self, i: usize) -> f64 {
        self.origin.x + (i as f64 + 0.5) * self.resolution
    }

    fn centre_y(&self, j: usize) -> f64 {
        self.origin.y + (j as f64 + 0.5) * self.resolution
    }

    /// The cell range covering `p`, clamped to the grid; `None` when `p` is not finite.
    fn clamp_range(&self, p: Vec2) -> Option<(usize, usize)> {
        if !p.x.is_finite() || !p.y.is_finite() {
            return None;
        }
        let q = (p - self.origin) / self.resolution;
        let i = q.x.floor().clamp(0.0, (self.width - 1) as f64) as usize;
        let j = q.y.floor().clamp(0.0, (self.height - 1) as f64) as usize;
        Some((i, j))
    }

    /// Lowers every cell within `band` of `footprint` to its distance from it.
    fn lower_to(&self, clearance: &mut [f32], footprint: &Footprint, band: f64) {
        let (lo, hi) = footprint.aabb();
        let grow = Vec2::new(band, band);
        let (Some((i0, j0)), Some((i1, j1))) =
            (self.clamp_range(lo - grow), self.clamp_range(hi + grow))
        else {
            return;
        };
        let w = self.width;
        match *footprint {
            // Axis-aligned boxes (every ROS map box): distances along x per column, along y
            // per row, worked out once each.
            Footprint::Rect {
                center,
                half,
                yaw: 0.0,
            } => {
                let dx: Vec<f64> = (i0..=i1)
                    .map(|i| ((self.centre_x(i) - center.x).abs() - half.x).max(0.0))
                    .collect();
                for j in j0..=j1 {
                    let dy = ((self.centre_y(j) - center.y).abs() - half.y).max(0.0);
                    let row = &mut clearance[j * w + i0..=j * w + i1];
                    for (c, &dx) in row.iter_mut().zip(&dx) {
                        let d = (dx * dx + dy * dy).sqrt() as f32;
                        if d < *c {
                            *c = d;
                        }
                    }
                }
            }
            _ => {
                let prepared = footprint.prepared();
                for j in j0..=j1 {
                    let y = self.centre_y(j);
                    for i in i0..=i1 {
                        let d = prepared.distance(Vec2::new(self.centre_x(i), y)) as f32;
                        let c = &mut clearance[j * w + i];
                        if d < *c {
                            *c = d;
                        }
                    }
                }
            }
        }
    }
}

/// The cost of a cell the robot's centre may not enter.
pub const LETHAL: u8 = 255;
/// The highest cost of a cell the robot's centre may enter (right at the lethal radius).
pub const MAX_INFLATED: u8 = 254;
/// The most cells a cost grid has; larger floors get coarser cells than asked for.
pub const MAX_CELLS: f64 = 4_000_000.0;

/// How the grid inflates solids.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inflation {
    /// Cell size asked for, metres (coarser on floors over [`MAX_CELLS`] cells).
    pub resolution: f64,
    /// Clearance below which a cell is lethal: the footprint radius plus a safety margin, m.
    pub lethal_radius: f64,
    /// Clearance from which a cell costs nothing, metres (Nav2's `inflation_radius`).
    pub inflation_radius: f64,
    /// Decay of the cost beyond the lethal radius, per metre (Nav2's `cost_scaling_factor`).
    pub cost_scaling: f64,
}

/// Clearance and cost of every cell of a floor.
#[derive(Debug, Clone, PartialEq)]
pub struct CostGrid {
    origin: Vec2,
    resolution: f64,
    width: usize,
    height: usize,
    clearance: Vec<f32>,
    cost: Vec<u8>,
    inflation: Inflation,
}

impl CostGrid {
    /// The grid of a floor map's solids and edges.
    pub fn new(map: &FloorMap, inflation: Inflation) -> Self {
        let resolution = inflation
            .resolution
            .max((map.size.x * map.size.y / MAX_CELLS).sqrt());
        let width = (map.size.x / resolution).ceil().max(1.0) as usize;
        let height = (map.size.y / resolution).ceil().max(1.0) as usize;
        let band = inflation.inflation_radius.max(inflation.lethal_radius) + resolution;
        let mut grid = Self {
            origin: map.origin,
            resolution,
            width,
            height,
            clearance: banded_clearance(map, resolution, width, height, band),
            cost: Vec::new(),
            inflation,
        };
        grid.cost = grid.clearance.iter().map(|&c| grid.cost_of(c)).collect();
        grid
    }

    /// The cell covering `p`, clamped to the grid; `None` when `p` is not finite.
    fn clamp_range(&self, p: Vec2) -> Option<(usize, usize)> {
        Raster {
            origin: self.origin,
            resolution: self.resolution,
            width: self.width,
            height: self.height,
        }
        .clamp_range(p)
    }

    fn cost_of(&self, clearance: f32) -> u8 {
        let c = clearance as f64;
        let inf = &self.inflation;
        if c < inf.lethal_radius {
            LETHAL
        } else if c >= inf.inflation_radius {
            0
        } else {
            let decay = (-inf.cost_scaling * (c - inf.lethal_radius)).exp();
            (MAX_INFLATED as f64 * decay).round() as u8
        }
    }

    fn centre_x(&self, i: usize) -> f64 {
        self.origin.x + (i as f64 + 0.5) * self.resolution
    }

    fn centre_y(&self, j: usize) -> f64 {
        self.origin.y + (j as f64 + 0.5) * self.resolution
    }

    /// Cell size, metres.
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// Cells along x.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Cells along y.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.cost.len()
    }

    /// Whether the grid has no cells (never: a grid has at least one).
    pub fn is_empty(&self) -> bool {
        self.cost.is_empty()
    }

    /// The inflation the grid was built with (its resolution as asked for).
    pub fn inflation(&self) -> &Inflation {
        &self.inflation
    }

    /// The lower-left corner of the grid (the floor's origin), metres.
    pub fn origin(&self) -> Vec2 {
        self.origin
    }

    /// The index of the cell holding `p`, or `None` off the grid (or not finite).
    pub fn cell(&self, p: Vec2) -> Option<usize> {
        let q = (p - self.origin) / self.resolution;
        (q.x >= 0.0 && q.y >= 0.0 && q.x < self.width as f64 && q.y < self.height as f64)
            .then(|| q.y as usize * self.width + q.x as usize)
    }

    /// The index of the cell nearest to `p`, clamped to the grid; `None` when `p` is not
    /// finite.
    pub fn cell_clamped(&self, p: Vec2) -> Option<usize> {
        self.clamp_range(p).map(|(i, j)| j * self.width + i)
    }

    /// Column and row of a cell index.
    pub fn coords(&self, cell: usize) -> (usize, usize) {
        (cell % self.width, cell / self.width)
    }

    /// The centre of a cell, metres.
    pub fn centre(&self, cell: usize) -> Vec2 {
        let (i, j) = self.coords(cell);
        Vec2::new(self.centre_x(i), self.centre_y(j))
    }

    /// The cost of a cell: [`LETHAL`], or 0 to [`MAX_INFLATED`].
    pub fn cost(&self, cell: usize) -> u8 {
        self.cost[cell]
    }

    /// Every cell's cost, row by row (`j * width + i`).
    pub fn costs(&self) -> &[u8] {
        &self.cost
    }

    /// Whether the robot's centre may not enter the cell.
    pub fn is_lethal(&self, cell: usize) -> bool {
        self.cost[cell] == LETHAL
    }

    /// The clearance at a cell's centre (capped just above the inflation radius), metres.
    pub fn clearance(&self, cell: usize) -> f64 {
        self.clearance[cell] as f64
    }

    /// The cost of the cell holding `p` ([`LETHAL`] off the grid).
    pub fn cost_at(&self, p: Vec2) -> u8 {
        self.cell(p).map_or(LETHAL, |c| self.cost[c])
    }

    /// The cells a straight segment passes through, in order, each once (a supercover line:
    /// both cells where it passes a corner), so that a line of blocked cells cannot be slipped
    /// through diagonally. Points off the grid are clamped to it.
    pub fn line_cells(&self, a: Vec2, b: Vec2, mut visit: impl FnMut(usize) -> bool) -> bool {
        let (Some(ca), Some(cb)) = (self.cell_clamped(a), self.cell_clamped(b)) else {
            return false;
        };
        let (mut i, mut j) = self.coords(ca);
        let (i1, j1) = self.coords(cb);
        let qa = (a - self.origin) / self.resolution;
        let qb = (b - self.origin) / self.resolution;
        let d = qb - qa;
        let (si, sj) = (
            sign(i1 as isize - i as isize),
            sign(j1 as isize - j as isize),
        );
        // Parameter along the segment at which it crosses the next column and row boundary.
        let next = |cell: usize, step: isize, from: f64, delta: f64| {
            if step == 0 || delta == 0.0 {
                f64::INFINITY
            } else {
                let boundary = if step > 0 {
                    cell as f64 + 1.0
                } else {
                    cell as f64
                };
                ((boundary - from) / delta).max(0.0)
            }
        };
        let (mut tx, mut ty) = (next(i, si, qa.x, d.x), next(j, sj, qa.y, d.y));
        let dtx = if d.x != 0.0 {
            (1.0 / d.x).abs()
        } else {
            f64::INFINITY
        };
        let dty = if d.y != 0.0 {
            (1.0 / d.y).abs()
        } else {
            f64::INFINITY
        };
        if !visit(j * self.width + i) {
            return false;
        }
        while (i, j) != (i1, j1) {
            if (tx - ty).abs() < 1e-12 {
                // Through a corner: both side cells, then the diagonal one.
                if i != i1 && !visit(j * self.width + step(i, si)) {
                    return false;
                }
                if j != j1 && !visit(step(j, sj) * self.width + i) {
                    return false;
                }
                if i != i1 {
                    i = step(i, si);
                    tx += dtx;
                }
                if j != j1 {
                    j = step(j, sj);
                    ty += dty;
                }
            } else if (tx < ty && i != i1) || j == j1 {
                i = step(i, si);
                tx += dtx;
            } else {
                j = step(j, sj);
                ty += dty;
            }
            if !visit(j * self.width + i) {
                return false;
            }
        }
        true
    }
}

fn sign(v: isize) -> isize {
    v.signum()
}

fn step(v: usize, s: isize) -> usize {
    (v as isize + s) as usize
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::floor_map::SolidKind;
    use crate::scenario::Scenario;

    fn inflation() -> Inflation {
        Inflation {
            resolution: 0.1,
            lethal_radius: 0.34,
            inflation_radius: 1.0,
            cost_scaling: 3.0,
        }
    }

    fn hall() -> FloorMap {
        let s = Scenario::from_ron_str(
            r#"(floor: (size: (10.0, 6.0)),
                obstacles: [
                    (shape: Box(center: (5.0, 3.0), size: (1.0, 4.0)), height: 1.0),
                    (shape: Box(center: (2.0, 4.5), size: (1.0, 0.6), yaw_deg: 30.0), height: 1.0),
                    (shape: Cylinder(center: (8.0, 1.0), radius: 0.3), height: 1.0),
                ],
                gates: [(posts: ((8.0, 4.0), (8.0, 2.5)), colour: (0.0, 1.0, 0.0))],
                robot: (start: Pose(position: (1.0, 1.0), heading_deg: 0.0)))"#,
            "test",
        )
        .unwrap();
        FloorMap::from_scenario(&s)
    }

    /// Every cell's clearance is the floor map's exact clearance at its centre (the edges
    /// included), up to the band, and its cost follows the clearance.
    #[test]
    fn clearances_are_exact_at_cell_centres() {
        let map = hall();
        let grid = CostGrid::new(&map, inflation());
        let band = 1.1;
        for cell in 0..grid.len() {
            let p = grid.centre(cell);
            let edge = (p.x - map.origin.x)
                .min(p.y - map.origin.y)
                .min(map.origin.x + map.size.x - p.x)
                .min(map.origin.y + map.size.y - p.y);
            let exact = map.clearance(p).min(edge).min(band);
            assert!(
                (grid.clearance(cell) - exact).abs() < 1e-5,
                "cell {cell} at {p}: {} vs {exact}",
                grid.clearance(cell)
            );
            assert_eq!(grid.is_lethal(cell), exact < 0.34);
            if exact >= 1.0 {
                assert_eq!(grid.cost(cell), 0);
            }
        }
        // Costs fall with clearance.
        let near = grid.cell(Vec2::new(5.0 + 0.5 + 0.36, 3.0)).unwrap();
        let far = grid.cell(Vec2::new(5.0 + 0.5 + 0.8, 3.0)).unwrap();
        assert!(grid.cost(near) > grid.cost(far) && grid.cost(far) > 0);
    }

    /// The drawn worlds of one scenario reuse the fixed layer; every grid equals the one
    /// measured from scratch, whether the cache held its map or another's, and a map whose
    /// fixed solids changed is measured anew.
    #[test]
    fn reused_fixed_layers_give_the_grids_measured_from_scratch() {
        let scenario = Scenario::bundled("warehouse").unwrap();
        let worlds: Vec<FloorMap> = (0..4)
            .map(|e| FloorMap::from_scenario(&scenario.draw_world(7, e).unwrap()))
            .chain([hall()])
            .collect();
        let cold: Vec<CostGrid> = worlds
            .iter()
            .map(|m| {
                super::super::forget_fixed_layers();
                CostGrid::new(m, inflation())
            })
            .collect();
        super::super::forget_fixed_layers();
        for _ in 0..2 {
            for (m, want) in worlds.iter().zip(&cold) {
                assert_eq!(CostGrid::new(m, inflation()), *want);
            }
        }
        // Same solids, posts moved: only the posts are measured anew, and the grid changes.
        let mut moved = hall();
        for solid in &mut moved.solids {
            if let (SolidKind::Post { .. }, Footprint::Circle { center, .. }) =
                (solid.kind, &mut solid.footprint)
            {
                center.x -= 1.3;
            }
        }
        let warm = CostGrid::new(&moved, inflation());
        super::super::forget_fixed_layers();
        assert_eq!(warm, CostGrid::new(&moved, inflation()));
        assert_ne!(warm, cold[4]);
    }

    /// A supercover line visits a chain of edge-adjacent cells from one end to the other.
    #[test]
    fn lines_visit_edge_connected_cells() {
        let grid = CostGrid::new(&hall(), inflation());
        for (a, b) in [
            ((0.55, 0.55), (9.45, 5.45)),
            ((3.0, 0.05), (3.0, 5.9)),
            ((9.9, 0.2), (0.1, 0.2)),
            ((1.0, 1.0), (2.0, 2.0)),
            ((4.23, 1.17), (1.5, 4.81)),
            ((2.0, 2.0), (2.0, 2.0)),
        ] {
            let (a, b) = (Vec2::new(a.0, a.1), Vec2::new(b.0, b.1));
            let mut cells = Vec::new();
            grid.line_cells(a, b, |c| {
                cells.push(c);
                true
            });
            assert_eq!(cells[0], grid.cell(a).unwrap());
            assert_eq!(*cells.last().unwrap(), grid.cell(b).unwrap());
            // 4-connected: every cell shares an edge with one visited before it (through a
            // corner both side cells come before the diagonal one).
            for (k, &c) in cells.iter().enumerate().skip(1) {
                let (i1, j1) = grid.coords(c);
                let joined = cells[..k].iter().any(|&e| {
                    let (i0, j0) = grid.coords(e);
                    i0.abs_diff(i1) + j0.abs_diff(j1) == 1
                });
                assert!(joined, "{a} -> {b}: {cells:?}");
            }
            // Every cell the segment passes through is visited (the ends checked above: a
            // sampled end can round into the next cell).
            let n = 200;
            for k in 1..n {
                let p = a + (b - a) * (k as f64 / n as f64);
                let c = grid.cell(p).unwrap();
                assert!(
                    cells.contains(&c),
                    "{a} -> {b}: {p} in {:?} not in {cells:?}",
                    grid.coords(c)
                );
            }
        }
    }
}
