//! A uniform grid over the floor for neighbour search: points are bucketed by cell (a counting
//! sort into one flat array, rebuilt every tick in O(n + cells)), and the neighbours of a point
//! within the cell size are found in the 3 x 3 block of cells around it. With the cell equal to
//! the interaction range, finding all interacting pairs costs O(n k) for k neighbours per
//! person instead of O(n^2).

use shopfloor_core::geometry::Vec2;

/// Points bucketed by grid cell.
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
        let p = p - self.origin;
        let i = (p.x / self.cell).floor().clamp(0.0, (self.nx - 1) as f64) as usize;
        let j = (p.y / self.cell).floor().clamp(0.0, (self.ny - 1) as f64) as usize;
        (i, j)
    }

    /// Buckets `points` (replacing what was there).
    pub fn rebuild(&mut self, points: &[Vec2]) {
        self.cell_of.clear();
        self.start.iter_mut().for_each(|s| *s = 0);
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

    #[test]
    fn finds_exactly_the_brute_force_neighbours() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let size = Vec2::new(23.0, 11.0);
        let points: Vec<Vec2> = (0..400)
            .map(|_| Vec2::new(rng.random_range(-0.5..23.5), rng.random_range(-0.5..11.5)))
            .collect();
        let range = 1.7;
        let mut grid = NeighbourGrid::new(Vec2::zeros(), size, range);
        grid.rebuild(&points);
        for (i, p) in points.iter().enumerate() {
            let mut near = Vec::new();
            grid.for_each_near(*p, |j| {
                if j != i && (points[j] - p).norm() < range {
                    near.push(j);
                }
            });
            near.sort();
            let brute: Vec<usize> = (0..points.len())
                .filter(|&j| j != i && (points[j] - p).norm() < range)
                .collect();
            assert_eq!(near, brute, "point {i} at {p}");
        }
        // Rebuilding with fewer points forgets the old ones.
        grid.rebuild(&points[..3]);
        let mut seen = 0;
        grid.for_each_near(Vec2::new(11.0, 5.0), |_| seen += 1);
        assert!(seen <= 3);
    }
}
