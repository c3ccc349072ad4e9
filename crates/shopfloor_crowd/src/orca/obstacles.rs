//! Static obstacles as ORCA sees them: convex or concave polygons given counter-clockwise
//! (RVO2's obstacle representation: each vertex knows its neighbours, its edge direction and
//! whether it is convex), and discs (cylinders and gate posts, kept exact rather than cut
//! into polygons). [`Obstacles::from_floor_map`] turns a scenario's walls and box obstacles
//! into rectangles and its cylinders and posts into discs, with the floor's edges as four
//! outside boxes when the floor has no perimeter wall.
//!
//! A cell index lists the edges and discs within a reach of each 1 m cell, so finding the
//! obstacles near an agent costs the obstacles nearby, not all of them.

use shopfloor_core::floor_map::FloorMap;
use shopfloor_core::geometry::{Footprint, Vec2, cross};

/// One vertex of a polygon, with the edge that starts at it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vertex {
    /// Position.
    pub point: Vec2,
    /// Index of the next vertex (counter-clockwise).
    pub next: usize,
    /// Index of the previous vertex.
    pub prev: usize,
    /// Unit direction of the edge to the next vertex.
    pub unit_dir: Vec2,
    /// Whether the polygon is convex at this vertex.
    pub convex: bool,
}

/// A static disc.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disc {
    /// Centre.
    pub center: Vec2,
    /// Radius.
    pub radius: f64,
}

/// What is near an agent: an edge (by its first vertex) or a disc.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Near {
    /// The edge from vertex `i` to its next.
    Edge(usize),
    /// Disc `i`.
    Disc(usize),
}

/// Per-cell lists of obstacles within reach.
#[derive(Debug, Clone)]
struct CellIndex {
    origin: Vec2,
    cell: f64,
    nx: usize,
    ny: usize,
    reach: f64,
    start: Vec<u32>,
    items: Vec<Near>,
}

/// The static obstacles of a world.
#[derive(Debug, Clone, Default)]
pub struct Obstacles {
    /// Polygon vertices.
    pub vertices: Vec<Vertex>,
    /// Discs.
    pub discs: Vec<Disc>,
    index: Option<CellIndex>,
}

impl Obstacles {
    /// No obstacles.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a polygon given counter-clockwise (agents stay outside it); fewer than two points
    /// add nothing. Drops the cell index (call [`Self::build_index`] again).
    pub fn add_polygon(&mut self, points: &[Vec2]) {
        let n = points.len();
        if n < 2 {
            return;
        }
        let base = self.vertices.len();
        for (k, &p) in points.iter().enumerate() {
            let next = points[(k + 1) % n];
            let prev = points[(k + n - 1) % n];
            // A two-point "polygon" is a segment: both ends count as convex (as in RVO2).
            let convex = n == 2 || cross(p - prev, next - p) >= 0.0;
            self.vertices.push(Vertex {
                point: p,
                next: base + (k + 1) % n,
                prev: base + (k + n - 1) % n,
                unit_dir: (next - p)
                    .try_normalize(1e-12)
                    .unwrap_or(Vec2::new(1.0, 0.0)),
                convex,
            });
        }
        self.index = None;
    }

    /// Adds a disc.
    pub fn add_disc(&mut self, center: Vec2, radius: f64) {
        self.discs.push(Disc { center, radius });
        self.index = None;
    }

    /// Adds a footprint: a rectangle as a polygon, a circle as a disc.
    pub fn add_footprint(&mut self, footprint: &Footprint) {
        match *footprint {
            Footprint::Circle { center, radius } => self.add_disc(center, radius),
            Footprint::Rect { .. } => self.add_polygon(&footprint.outline(4)),
        }
    }

    /// Every solid of a floor map; the floor's edges as 1 m boxes outside it when `edges`.
    /// Indexed for agents reaching up to `reach` metres.
    pub fn from_floor_map(map: &FloorMap, edges: bool, reach: f64) -> Self {
        let mut obstacles = Self::new();
        for s in &map.solids {
            obstacles.add_footprint(&s.footprint);
        }
        if edges {
            let (w, h, t) = (map.size.x, map.size.y, 1.0);
            let o = map.origin;
            for (lo, hi) in [
                (Vec2::new(-t, -t), Vec2::new(w + t, 0.0)),
                (Vec2::new(-t, h), Vec2::new(w + t, h + t)),
                (Vec2::new(-t, 0.0), Vec2::new(0.0, h)),
                (Vec2::new(w, 0.0), Vec2::new(w + t, h)),
            ] {
                let (lo, hi) = (lo + o, hi + o);
                obstacles.add_polygon(&[lo, Vec2::new(hi.x, lo.y), hi, Vec2::new(lo.x, hi.y)]);
            }
        }
        obstacles.build_index(reach);
        obstacles
    }

    /// Distance from `p` to the edge starting at vertex `i`.
    pub fn edge_distance(&self, i: usize, p: Vec2) -> f64 {
        let a = self.vertices[i].point;
        let b = self.vertices[self.vertices[i].next].point;
        shopfloor_core::planning::point_segment_distance(p, a, b)
    }

    /// Whether `p` lies on the outer (right) side of the edge starting at vertex `i`, the
    /// only side from which RVO2 lets an agent see an edge.
    pub fn faces(&self, i: usize, p: Vec2) -> bool {
        let a = self.vertices[i].point;
        let b = self.vertices[self.vertices[i].next].point;
        cross(a - p, b - a) < 0.0
    }

    /// The gap between `p` and an obstacle's surface (edge distance, or distance to the
    /// disc's rim).
    pub fn gap(&self, near: Near, p: Vec2) -> f64 {
        match near {
            Near::Edge(i) => self.edge_distance(i, p),
            Near::Disc(i) => (p - self.discs[i].center).norm() - self.discs[i].radius,
        }
    }

    /// Builds the cell index for queries reaching up to `reach` metres.
    pub fn build_index(&mut self, reach: f64) {
        let mut lo = Vec2::new(f64::INFINITY, f64::INFINITY);
        let mut hi = -lo;
        let boxes: Vec<(Near, Vec2, Vec2)> = self.items().map(|n| self.aabb(n)).collect();
        for (_, a, b) in &boxes {
            lo = lo.inf(a);
            hi = hi.sup(b);
        }
        if boxes.is_empty() {
            self.index = None;
            return;
        }
        let origin = lo - Vec2::new(reach, reach);
        let span = hi - lo + Vec2::new(2.0 * reach, 2.0 * reach);
        // 1 m cells, coarser on huge worlds so the index stays small.
        let cell = (span.x * span.y / 250_000.0).sqrt().max(1.0);
        let nx = ((span.x / cell).ceil() as usize).max(1);
        let ny = ((span.y / cell).ceil() as usize).max(1);
        let mut start = Vec::with_capacity(nx * ny + 1);
        let mut items = Vec::new();
        start.push(0);
        for j in 0..ny {
            for i in 0..nx {
                let c_lo = origin + Vec2::new(i as f64 * cell, j as f64 * cell);
                let c_hi = c_lo + Vec2::new(cell, cell);
                for (n, a, b) in &boxes {
                    let dx = (a.x - c_hi.x).max(c_lo.x - b.x).max(0.0);
                    let dy = (a.y - c_hi.y).max(c_lo.y - b.y).max(0.0);
                    if dx * dx + dy * dy <= reach * reach {
                        items.push(*n);
                    }
                }
                start.push(items.len() as u32);
            }
        }
        self.index = Some(CellIndex {
            origin,
            cell,
            nx,
            ny,
            reach,
            start,
            items,
        });
    }

    fn items(&self) -> impl Iterator<Item = Near> + '_ {
        (0..self.vertices.len())
            .map(Near::Edge)
            .chain((0..self.discs.len()).map(Near::Disc))
    }

    fn aabb(&self, n: Near) -> (Near, Vec2, Vec2) {
        match n {
            Near::Edge(i) => {
                let a = self.vertices[i].point;
                let b = self.vertices[self.vertices[i].next].point;
                (n, a.inf(&b), a.sup(&b))
            }
            Near::Disc(i) => {
                let d = self.discs[i];
                let r = Vec2::new(d.radius, d.radius);
                (n, d.center - r, d.center + r)
            }
        }
    }

    /// Appends to `out` every obstacle whose surface comes within `range` of `p` (edges only
    /// from their outer side), as `(gap, which)`; uses the cell index when it reaches that far.
    pub fn near(&self, p: Vec2, range: f64, out: &mut Vec<(f64, Near)>) {
        let mut consider = |n: Near| {
            if let Near::Edge(i) = n
                && !self.faces(i, p)
            {
                return;
            }
            let gap = self.gap(n, p);
            if gap < range {
                out.push((gap, n));
            }
        };
        match &self.index {
            Some(ix) if range <= ix.reach => {
                let rel = (p - ix.origin) / ix.cell;
                if rel.x < 0.0 || rel.y < 0.0 || rel.x >= ix.nx as f64 || rel.y >= ix.ny as f64 {
                    // Beyond the index, nothing is within its reach.
                    return;
                }
                let c = rel.y as usize * ix.nx + rel.x as usize;
                for &n in &ix.items[ix.start[c] as usize..ix.start[c + 1] as usize] {
                    consider(n);
                }
            }
            _ => self.items().for_each(consider),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shopfloor_core::scenario::Scenario;

    #[test]
    fn rectangles_are_convex_counter_clockwise_polygons() {
        let mut o = Obstacles::new();
        o.add_footprint(&Footprint::Rect {
            center: Vec2::new(1.0, 1.0),
            half: Vec2::new(1.0, 0.5),
            yaw: 0.3,
        });
        assert_eq!(o.vertices.len(), 4);
        assert!(o.vertices.iter().all(|v| v.convex));
        // Outside faces the edges; the centre faces none.
        assert!(!(0..4).any(|i| o.faces(i, Vec2::new(1.0, 1.0))));
        assert!((0..4).any(|i| o.faces(i, Vec2::new(5.0, 1.0))));
    }

    #[test]
    fn the_index_finds_what_a_full_scan_finds() {
        let s = Scenario::bundled("factory").unwrap();
        let map = FloorMap::from_scenario(&s);
        let indexed = Obstacles::from_floor_map(&map, true, 3.0);
        let mut plain = indexed.clone();
        plain.index = None;
        for xi in 0..42 {
            for yi in 0..30 {
                let p = Vec2::new(xi as f64 * 0.5 - 0.3, yi as f64 * 0.5 - 0.3);
                let (mut a, mut b) = (Vec::new(), Vec::new());
                indexed.near(p, 2.5, &mut a);
                plain.near(p, 2.5, &mut b);
                a.sort_by_key(|x| x.1);
                b.sort_by_key(|x| x.1);
                assert_eq!(a, b, "at {p}");
            }
        }
    }
}
