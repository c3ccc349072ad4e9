//! A uniform grid for neighbour search among people (the social-force forces, ORCA's
//! neighbours): points are bucketed by cell (a counting sort into one flat array, rebuilt every
//! tick in O(n + cells)), and the neighbours of a point within one cell size lie in the 3 x 3
//! block of cells around it, visited in a fixed order (cells row by row, points ascending
//! within a cell), so finding all interacting pairs costs O(n k) for k neighbours per person
//! instead of O(n^2). The grid either covers a fixed floor ([`NeighbourGrid::new`], then
//! [`NeighbourGrid::rebuild`]) or is fitted to the points' bounding box every time
//! ([`NeighbourGrid::fit`]), with the cell grown when the box is huge compared with the crowd,
//! so it never has more than a few cells per point.

use crate::geometry::Vec2;

/// Point indices bucketed by grid cell.
#[derive(Debug, Clone, Default)]
pub struct NeighbourGrid {
    origin: Vec2,
    cell: f64,
    nx: usize,
    ny: usize,
    /// `start[c]..start[c + 1]` indexes `items` for cell `c`.
    start: Vec<u32>,
    /// Point indices ordered by cell, ascending within a cell.
    items: Vec<u32>,
    /// Cell of each point.
    cell_of: Vec<u32>,
}

impl NeighbourGrid {
    /// An empty grid of `cell`-sized cells over a floor of `size` from `origin` (points
    /// outside are clamped into the border cells, which keeps queries correct, only slower).
    pub fn new(origin: Vec2, size: Vec2, cell: f64) -> Self {
        let cell = cell.max(1e-3);
        let nx = ((size.x / cell).ceil() as usize).max(1);
        let ny = ((size.y / cell).ceil() as usize).max(1);
        Self {
            origin,
            cell,
            nx,
            ny,
            start: vec![0; nx * ny + 1],
            items: Vec::new(),
            cell_of: Vec::new(),
        }
    }

    /// Cell size, metres.
    pub fn cell_size(&self) -> f64 {
        self.cell
    }

    fn coords(&self, p: Vec2) -> (usize, usize) {
        let r = (p - self.origin) / self.cell;
        let i = r.x.floor().clamp(0.0, (self.nx - 1) as f64) as usize;
        let j = r.y.floor().clamp(0.0, (self.ny - 1) as f64) as usize;
        (i, j)
    }

    /// Lays the grid over `points`' bounding box with cells at least `range` wide, then
    /// buckets them.
    pub fn fit(&mut self, points: &[Vec2], range: f64) {
        let mut lo = Vec2::new(f64::INFINITY, f64::INFINITY);
        let mut hi = -lo;
        for p in points {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        if points.is_empty() {
            lo = Vec2::zeros();
            hi = Vec2::zeros();
        }
        let span = hi - lo;
        let max_cells = (4 * points.len()).max(16) as f64;
        let mut cell = range.max(1e-3);
        if (span.x / cell + 1.0) * (span.y / cell + 1.0) > max_cells {
            cell = cell
                .max((span.x * span.y / max_cells).sqrt())
                .max(span.x.max(span.y) / max_cells);
        }
        self.origin = lo;
        self.cell = cell;
        self.nx = ((span.x / cell).floor() as usize + 1).max(1);
        self.ny = ((span.y / cell).floor() as usize + 1).max(1);
        self.rebuild(points);
    }

    /// Buckets `points` into the grid's cells (replacing what was there).
    pub fn rebuild(&mut self, points: &[Vec2]) {
        self.start.clear();
        self.start.resize(self.nx * self.ny + 1, 0);
        self.cell_of.clear();
        for p in points {
            let (i, j) = self.coords(*p);
            let c = j * self.nx + i;
            self.cell_of.push(c as u32);
            self.start[c + 1] += 1;
        }
        for c in 0..self.nx * self.ny {
            self.start[c + 1] += self.start[c];
        }
        self.items.clear();
        self.items.resize(points.len(), 0);
        let mut fill = self.start.clone();
        for (k, &c) in self.cell_of.iter().enumerate() {
            let slot = &mut fill[c as usize];
            self.items[*slot as usize] = k as u32;
            *slot += 1;
        }
    }

    /// Calls `f(j)` for every point `j` in the 3 x 3 cells around `p`: a superset of the
    /// points within one cell size of `p`, visited in a fixed order.
    pub fn for_each_near(&self, p: Vec2, mut f: impl FnMut(usize)) {
        if self.nx == 0 {
            return;
        }
        let (ci, cj) = self.coords(p);
        for j in cj.saturating_sub(1)..=(cj + 1).min(self.ny - 1) {
            for i in ci.saturating_sub(1)..=(ci + 1).min(self.nx - 1) {
                let c = j * self.nx + i;
                for &k in &self.items[self.start[c] as usize..self.start[c + 1] as usize] {
                    f(k as usize);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn near(grid: &NeighbourGrid, points: &[Vec2], i: usize, range: f64) -> Vec<usize> {
        let mut near = Vec::new();
        grid.for_each_near(points[i], |j| {
            if j != i && (points[j] - points[i]).norm() < range {
                near.push(j);
            }
        });
        near.sort();
        near
    }

    fn brute(points: &[Vec2], i: usize, range: f64) -> Vec<usize> {
        (0..points.len())
            .filter(|&j| j != i && (points[j] - points[i]).norm() < range)
            .collect()
    }

    #[test]
    fn a_floor_grid_finds_exactly_the_brute_force_neighbours() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let size = Vec2::new(23.0, 11.0);
        let points: Vec<Vec2> = (0..400)
            .map(|_| Vec2::new(rng.random_range(-0.5..23.5), rng.random_range(-0.5..11.5)))
            .collect();
        let range = 1.7;
        let mut grid = NeighbourGrid::new(Vec2::zeros(), size, range);
        grid.rebuild(&points);
        for i in 0..points.len() {
            assert_eq!(
                near(&grid, &points, i, range),
                brute(&points, i, range),
                "point {i}"
            );
        }
        // Rebuilding with fewer points forgets the old ones.
        grid.rebuild(&points[..3]);
        let mut seen = 0;
        grid.for_each_near(Vec2::new(11.0, 5.0), |_| seen += 1);
        assert!(seen <= 3);
    }

    #[test]
    fn a_fitted_grid_finds_them_too_even_for_a_sparse_crowd_on_a_huge_box() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        // A dense cluster and a few points far away: the cell grows, queries stay exact.
        let mut points: Vec<Vec2> = (0..200)
            .map(|_| Vec2::new(rng.random_range(0.0..6.0), rng.random_range(0.0..6.0)))
            .collect();
        points.extend([Vec2::new(900.0, -400.0), Vec2::new(-300.0, 700.0)]);
        let range = 1.0;
        let mut grid = NeighbourGrid::default();
        grid.for_each_near(Vec2::zeros(), |_| panic!("an empty grid has no points"));
        grid.fit(&points, range);
        assert!(grid.cell_size() >= range);
        for i in 0..points.len() {
            assert_eq!(
                near(&grid, &points, i, range),
                brute(&points, i, range),
                "point {i}"
            );
        }
        grid.fit(&[], range);
        grid.for_each_near(Vec2::zeros(), |_| panic!("no points left"));
    }
}
