//! The static solids near each place on the floor, for the wall force: the floor is cut into
//! cells and each cell lists the solids (walls, obstacles, posts) whose footprint comes within
//! the interaction reach of any point of the cell. Built once per environment; a lookup is one
//! cell, so the cost of wall forces does not grow with the number of solids far away.

use shopfloor_core::floor_map::FloorMap;
use shopfloor_core::geometry::Vec2;

/// Per-cell lists of nearby solids.
#[derive(Debug, Clone)]
pub struct WallIndex {
    origin: Vec2,
    cell: f64,
    nx: usize,
    ny: usize,
    start: Vec<u32>,
    solids: Vec<u32>,
}

impl WallIndex {
    /// Indexes the solids of `map` that come within `reach` of each `cell`-sized cell.
    pub fn new(map: &FloorMap, cell: f64, reach: f64) -> Self {
        let cell = cell.max(1e-3);
        let nx = ((map.size.x / cell).ceil() as usize).max(1);
        let ny = ((map.size.y / cell).ceil() as usize).max(1);
        let mut start = Vec::with_capacity(nx * ny + 1);
        let mut solids = Vec::new();
        start.push(0);
        for j in 0..ny {
            for i in 0..nx {
                let lo = map.origin + Vec2::new(i as f64 * cell, j as f64 * cell);
                let hi = lo + Vec2::new(cell, cell);
                for (k, s) in map.solids.iter().enumerate() {
                    let (slo, shi) = s.footprint.aabb();
                    // Gap between the cell and the solid's bounding box.
                    let dx = (slo.x - hi.x).max(lo.x - shi.x).max(0.0);
                    let dy = (slo.y - hi.y).max(lo.y - shi.y).max(0.0);
                    if dx * dx + dy * dy <= reach * reach {
                        solids.push(k as u32);
                    }
                }
                start.push(solids.len() as u32);
            }
        }
        Self {
            origin: map.origin,
            cell,
            nx,
            ny,
            start,
            solids,
        }
    }

    /// Indices into `FloorMap::solids` of the solids within reach of the cell containing `p`
    /// (points off the floor use the nearest border cell).
    pub fn near(&self, p: Vec2) -> impl Iterator<Item = usize> + '_ {
        let p = p - self.origin;
        let i = (p.x / self.cell).floor().clamp(0.0, (self.nx - 1) as f64) as usize;
        let j = (p.y / self.cell).floor().clamp(0.0, (self.ny - 1) as f64) as usize;
        let c = j * self.nx + i;
        self.solids[self.start[c] as usize..self.start[c + 1] as usize]
            .iter()
            .map(|&k| k as usize)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shopfloor_core::scenario::Scenario;

    #[test]
    fn lists_every_solid_within_reach() {
        let s = Scenario::bundled("factory").unwrap();
        let map = FloorMap::from_scenario(&s);
        let reach = 1.0;
        let index = WallIndex::new(&map, 1.5, reach);
        for xi in 0..80 {
            for yi in 0..56 {
                let p = Vec2::new(xi as f64 * 0.25 + 0.1, yi as f64 * 0.25 + 0.1);
                let listed: Vec<usize> = index.near(p).collect();
                for (k, solid) in map.solids.iter().enumerate() {
                    if solid.footprint.distance(p) <= reach {
                        assert!(listed.contains(&k), "solid {k} missing at {p}");
                    }
                }
                assert!(listed.len() < map.solids.len(), "the index prunes at {p}");
            }
        }
    }
}
