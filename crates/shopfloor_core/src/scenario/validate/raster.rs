//! A grid of the spots where a disc fits (inside the floor, overlapping no solid), built solid
//! by solid over each one's bounds rather than cell by cell over every solid, so that the
//! route and capacity checks stay cheap on large floors with many solids (on each row, a solid
//! blocks one run of cells, whose two ends are all that is measured). At cell centres it agrees
//! with [`FloorMap::is_free`].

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
        // Inside the floor: a row test times a column test, each worked out once.
        let (floor_lo, floor_hi) = (map.origin, map.upper());
        let inside_x: Vec<bool> = (0..nx)
            .map(|i| {
                let p = grid.centre(i, 0);
                p.x - r >= floor_lo.x && p.x + r <= floor_hi.x
            })
            .collect();
        for j in 0..ny {
            let p = grid.centre(0, j);
            let inside_y = p.y - r >= floor_lo.y && p.y + r <= floor_hi.y;
            grid.free
                .extend(inside_x.iter().map(|&inside| inside && inside_y));
        }
        let r = r.max(1e-9);
        for solid in &map.solids {
            let footprint = solid.footprint.prepared();
            let (a, b) = solid.footprint.aabb();
            let (i0, j0) = grid.clamped(a - Vec2::new(r, r));
            let (i1, j1) = grid.clamped(b + Vec2::new(r, r));
            let hits = |i: usize, j: usize| footprint.distance(centre(lo, h, i, j)) < r;
            // The spots within `r` of a convex footprint are convex, so on a row they are one
            // run of cells, and its ends move little from row to row: each row's ends are
            // sought from the last row's, falling back to a scan of the whole row.
            let mut previous: Option<(usize, usize)> = None;
            for j in j0..=j1 {
                let hit = |i: usize| hits(i, j);
                let Some((first, last)) = run_near(previous, i0, i1, hit) else {
                    previous = None;
                    continue;
                };
                grid.free[j * nx + first..=j * nx + last].fill(false);
                previous = Some((first, last));
            }
        }
        grid
    }

    /// The centre of cell `(i, j)`.
    pub fn centre(&self, i: usize, j: usize) -> Vec2 {
        centre(self.lo, self.h, i, j)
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

    /// Whether the disc fits at each cell's centre, row by row (`j * nx + i`).
    pub fn free_cells(&self) -> &[bool] {
        &self.free
    }

    /// Whether the disc fits at the centre of cell `(i, j)`.
    pub fn is_free(&self, i: usize, j: usize) -> bool {
        self.free[j * self.nx + i]
    }
}

/// The ends of the one run of cells of `i0..=i1` where `hit` holds, or `None` when it holds
/// nowhere; `near` is the run of the row before, where the search starts. Exact for any
/// contiguous run: a cell found inside the run is walked out to its ends, and a run that is
/// not near the last one is found by the plain scan from both sides.
fn run_near(
    near: Option<(usize, usize)>,
    i0: usize,
    i1: usize,
    hit: impl Fn(usize) -> bool,
) -> Option<(usize, usize)> {
    let walk_left = |mut i: usize| {
        while i > i0 && hit(i - 1) {
            i -= 1;
        }
        i
    };
    let walk_right = |mut i: usize| {
        while i < i1 && hit(i + 1) {
            i += 1;
        }
        i
    };
    let scan = || {
        let first = (i0..=i1).find(|&i| hit(i))?;
        Some((first, (first..=i1).rev().find(|&i| hit(i)).unwrap_or(first)))
    };
    let Some((f, l)) = near else {
        return scan();
    };
    let first = if hit(f) {
        walk_left(f)
    } else {
        // Not inside at the last row's first cell: the run starts to its right within the
        // last row's run, or lies elsewhere (or nowhere), for the plain scan to find.
        match (f + 1..=l).find(|&i| hit(i)) {
            Some(i) => i,
            None => return scan(),
        }
    };
    let last = if l >= first && hit(l) {
        walk_right(l)
    } else if l > first {
        (first..l).rev().find(|&i| hit(i)).unwrap_or(first)
    } else {
        (first..=i1).rev().find(|&i| hit(i)).unwrap_or(first)
    };
    Some((first, last))
}

/// The centre of cell `(i, j)` of a grid from `lo` with cells of `h`.
fn centre(lo: Vec2, h: f64, i: usize, j: usize) -> Vec2 {
    lo + Vec2::new((i as f64 + 0.5) * h, (j as f64 + 0.5) * h)
}

#[cfg(test)]
mod tests {
    use super::FreeGrid;
    use crate::floor_map::FloorMap;
    use crate::scenario::Scenario;

    /// The run search started near the last row's run finds what the plain scan finds, for
    /// every run (or none) of a row and every starting run, exhaustively on short rows.
    #[test]
    fn the_run_search_from_the_last_row_finds_the_scanned_run() {
        let (i0, i1) = (2, 11);
        let mut runs: Vec<Option<(usize, usize)>> = vec![None];
        for a in i0..=i1 {
            for b in a..=i1 {
                runs.push(Some((a, b)));
            }
        }
        for &run in &runs {
            let hit = |i: usize| run.is_some_and(|(a, b)| (a..=b).contains(&i));
            assert_eq!(super::run_near(None, i0, i1, hit), run);
            for &near in runs.iter().flatten() {
                assert_eq!(
                    super::run_near(Some(near), i0, i1, hit),
                    run,
                    "run {run:?}, near {near:?}"
                );
            }
        }
    }

    /// Every cell centre of the grid says what `FloorMap::is_free` says there, on drawn halls
    /// (yawed machines, cylinders, interior walls) and on the hand-written factory.
    #[test]
    fn the_grid_agrees_with_the_floor_map_at_every_cell_centre() {
        let procedural = Scenario::bundled("procedural").unwrap();
        let mut worlds: Vec<Scenario> = (0..6)
            .map(|e| procedural.draw_world(2, e).unwrap())
            .collect();
        worlds.push(Scenario::bundled("factory").unwrap());
        for (w, s) in worlds.iter().enumerate() {
            let map = FloorMap::from_scenario(s);
            for (h, r) in [(0.1, 0.26), (0.13, 0.0), (0.25, 0.7)] {
                let grid = FreeGrid::new(&map, map.origin, map.upper(), h, r);
                for j in 0..grid.ny {
                    for i in 0..grid.nx {
                        let p = grid.centre(i, j);
                        assert_eq!(
                            grid.is_free(i, j),
                            map.is_free(p, r.max(1e-9)),
                            "world {w}, h {h}, r {r}, cell ({i}, {j})"
                        );
                    }
                }
            }
        }
    }
}
