//! A grid of the spots where a disc fits (inside the floor, overlapping no solid), built solid
//! by solid over each one's bounds rather than cell by cell over every solid, so that the
//! route and capacity checks stay cheap on large floors with many solids. At cell centres it
//! agrees with [`FloorMap::is_free`].

use crate::floor_map::FloorMap;
use crate::geometry::Vec2;

/// Which cell centres of a grid keep a disc of radius `r` free.
pub(super) struct FreeGrid {
    lo: Vec2,
    /// Cell size, metres.
    pub h: f64,
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
    free: Vec<bool>,
}

impl FreeGrid {
    /// The grid over `[lo, hi]` with cells of `h` metres, for a disc of radius `r` (a radius
    /// of 0 still keeps centres out of solids).
    pub fn new(map: &FloorMap, lo: Vec2, hi: Vec2, h: f64, r: f64) -> Self {
        let nx = ((hi.x - lo.x) / h).ceil().max(1.0) as usize;
        let ny = ((hi.y - lo.y) / h).ceil().max(1.0) as usize;
        let mut grid = Self {
            lo,
            h,
            nx,
            ny,
            free: Vec::with_capacity(nx * ny),
        };
        for j in 0..ny {
            for i in 0..nx {
                let p = grid.centre(i, j);
                grid.free.push(map.contains_disc(p, r));
            }
        }
        let r = r.max(1e-9);
        for solid in &map.solids {
            let (a, b) = solid.footprint.aabb();
            let (i0, j0) = grid.clamped(a - Vec2::new(r, r));
            let (i1, j1) = grid.clamped(b + Vec2::new(r, r));
            for j in j0..=j1 {
                for i in i0..=i1 {
                    let k = j * nx + i;
                    if grid.free[k] && solid.footprint.overlaps_circle(grid.centre(i, j), r) {
                        grid.free[k] = false;
                    }
                }
            }
        }
        grid
    }

    /// The centre of cell `(i, j)`.
    pub fn centre(&self, i: usize, j: usize) -> Vec2 {
        self.lo + Vec2::new((i as f64 + 0.5) * self.h, (j as f64 + 0.5) * self.h)
    }

    /// The cell holding `p`, clamped to the grid.
    pub fn clamped(&self, p: Vec2) -> (usize, usize) {
        let f = |v: f64, n: usize| (v / self.h).floor().clamp(0.0, (n - 1) as f64) as usize;
        (f(p.x - self.lo.x, self.nx), f(p.y - self.lo.y, self.ny))
    }

    /// The cell holding `p`, or `None` off the grid.
    pub fn cell(&self, p: Vec2) -> Option<(usize, usize)> {
        let q = (p - self.lo) / self.h;
        (q.x >= 0.0 && q.y >= 0.0 && q.x < self.nx as f64 && q.y < self.ny as f64)
            .then(|| (q.x as usize, q.y as usize))
    }

    /// Whether the disc fits at the centre of cell `(i, j)`.
    pub fn is_free(&self, i: usize, j: usize) -> bool {
        self.free[j * self.nx + i]
    }
}
