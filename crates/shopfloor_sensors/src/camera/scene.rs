//! The static part of what the camera sees, prepared once per world: the prisms of the walls,
//! obstacles, map solids and posts with their labels and colours, filed in a uniform grid on
//! the floor so that a frame looks only at the cells its view reaches.
//!
//! A frame of [`ColumnCamera::render_scene`](super::ColumnCamera::render_scene) takes the static
//! prisms from here and the people from the physics world, instead of asking rapier's broad
//! phase for every collider near the view and reading each one's shape again: on a 30 x 50 m
//! real map that query returns over a hundred map solids per frame, most of them out of the view
//! or behind the first rack.

use rapier3d::prelude::ColliderHandle;
use shopfloor_core::floor_map::SolidKind;
use shopfloor_core::physics::Physics;
use shopfloor_core::scenario::Rgb;

use super::label::PixelLabel;
use super::prism::{Footprint2, Prism};
use super::{SceneColours, UNKNOWN_COLOUR};

/// Side of a grid cell, metres: about the spacing of an occupancy map's solids, so a cell
/// holds a few. Floors too large for [`MAX_CELLS`] such cells get coarser ones.
const CELL: f64 = 1.0;

/// The most cells a scene's grid has (and [`MAX_SIDE`] along either axis), so a 10 km floor
/// does not need 10^8 of them.
const MAX_CELLS: f64 = 65_536.0;
const MAX_SIDE: f64 = 4_096.0;

/// One static prism as the camera shows it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SceneSolid {
    pub prism: Prism,
    pub label: u8,
    pub colour: Rgb,
}

/// The static prisms of one world and the grid that files them (see the module docs).
#[derive(bevy_ecs::prelude::Resource, Debug, Clone, PartialEq)]
pub struct CameraScene {
    solids: Vec<SceneSolid>,
    origin: [f64; 2],
    /// Side of a cell, metres; `None` when the solids' extent is not finite (no grid: every
    /// solid is listed).
    cell: Option<f64>,
    cols: usize,
    rows: usize,
    /// Per cell (row-major), the range of `items` that lists the solids touching it.
    starts: Vec<u32>,
    items: Vec<u32>,
    /// Per cell, the top of the highest solid filed in it (minus infinity for none).
    tops: Vec<f64>,
    /// How many colliders the physics world held when the scene was taken: a world that has
    /// gained or lost one since is not the world the scene describes.
    colliders: usize,
}

impl CameraScene {
    /// The static part of `physics`' world: every collider but the robot's and the people's
    /// that is a vertical prism, in the order of the collider set, coloured by `colours`.
    pub fn new(physics: &Physics, colours: &SceneColours) -> Self {
        let moving: Vec<ColliderHandle> = std::iter::once(physics.robot)
            .chain(physics.people.iter().copied())
            .collect();
        let solids: Vec<SceneSolid> = physics
            .world
            .colliders
            .iter()
            .filter(|(handle, _)| !moving.contains(handle))
            .filter_map(|(_, co)| {
                let prism = Prism::of(co)?;
                let (label, colour) = match SolidKind::from_user_data(co.user_data) {
                    Some(k) => (PixelLabel::of(k).to_u8(), colours.colour(k)),
                    None => (PixelLabel::Obstacle.to_u8(), UNKNOWN_COLOUR),
                };
                Some(SceneSolid {
                    prism,
                    label,
                    colour,
                })
            })
            .collect();
        let boxes: Vec<[f64; 4]> = solids.iter().map(|s| extent(&s.prism)).collect();
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for b in &boxes {
            lo = [lo[0].min(b[0]), lo[1].min(b[1])];
            hi = [hi[0].max(b[2]), hi[1].max(b[3])];
        }
        if boxes.is_empty() {
            (lo, hi) = ([0.0; 2], [0.0; 2]);
        }
        let (w, h) = (hi[0] - lo[0], hi[1] - lo[1]);
        let side = CELL
            .max((w * h / MAX_CELLS).sqrt())
            .max(w / MAX_SIDE)
            .max(h / MAX_SIDE);
        let finite = w.is_finite() && h.is_finite() && lo[0].is_finite() && lo[1].is_finite();
        let cell = finite.then_some(side);
        let span = |extent: f64| cell.map_or(1, |c| (extent / c).floor() as usize + 1);
        let (cols, rows) = (span(w), span(h));
        let mut scene = Self {
            solids,
            origin: lo,
            cell,
            cols,
            rows,
            starts: Vec::new(),
            items: Vec::new(),
            tops: Vec::new(),
            colliders: physics.world.colliders.len(),
        };
        // Counting sort of (cell, solid) pairs into one list per cell.
        let mut counts = vec![0u32; cols * rows + 1];
        let cells_of = |b: &[f64; 4]| {
            let (c0, r0) = scene.cell_at(b[0], b[1]);
            let (c1, r1) = scene.cell_at(b[2], b[3]);
            (r0..=r1).flat_map(move |r| (c0..=c1).map(move |c| r * cols + c))
        };
        for b in &boxes {
            for cell in cells_of(b) {
                counts[cell + 1] += 1;
            }
        }
        for i in 1..counts.len() {
            counts[i] += counts[i - 1];
        }
        let mut next = counts.clone();
        let mut items = vec![0u32; *counts.last().unwrap_or(&0) as usize];
        let mut tops = vec![f64::NEG_INFINITY; cols * rows];
        for (k, b) in boxes.iter().enumerate() {
            for cell in cells_of(b) {
                items[next[cell] as usize] = k as u32;
                next[cell] += 1;
                tops[cell] = tops[cell].max(scene.solids[k].prism.z_hi);
            }
        }
        scene.tops = tops;
        scene.starts = counts;
        scene.items = items;
        scene
    }

    /// Number of static prisms.
    pub fn len(&self) -> usize {
        self.solids.len()
    }

    /// Whether there is no static prism.
    pub fn is_empty(&self) -> bool {
        self.solids.is_empty()
    }

    /// Side of a grid cell, metres, and the radius of a cell's bounding disc (half its
    /// diagonal); `None` when the scene has no grid (every solid is to be listed).
    pub(crate) fn cell(&self) -> Option<(f64, f64)> {
        self.cell.map(|c| (c, c * std::f64::consts::FRAC_1_SQRT_2))
    }

    /// Whether the scene still describes `physics`' world (no collider added or removed).
    pub fn describes(&self, physics: &Physics) -> bool {
        physics.world.colliders.len() == self.colliders
    }

    pub(crate) fn solid(&self, k: u32) -> &SceneSolid {
        &self.solids[k as usize]
    }

    /// The cell holding a point, clamped to the grid.
    fn cell_at(&self, x: f64, y: f64) -> (usize, usize) {
        let Some(cell) = self.cell else {
            return (0, 0);
        };
        let at = |v: f64, o: f64, n: usize| (((v - o) / cell).floor().max(0.0) as usize).min(n - 1);
        (
            at(x, self.origin[0], self.cols),
            at(y, self.origin[1], self.rows),
        )
    }

    /// Calls `each` with every cell that meets the box `[x0, y0, x1, y1]`: its index and
    /// the centre of its bounding disc, of radius [`CELL_RADIUS`].
    pub(crate) fn for_each_cell(
        &self,
        [x0, y0, x1, y1]: [f64; 4],
        mut each: impl FnMut(u32, [f64; 2]),
    ) {
        let Some(cell) = self.cell.filter(|_| !self.solids.is_empty()) else {
            return;
        };
        let (c0, r0) = self.cell_at(x0, y0);
        let (c1, r1) = self.cell_at(x1, y1);
        for r in r0..=r1 {
            for c in c0..=c1 {
                let centre = [
                    self.origin[0] + (c as f64 + 0.5) * cell,
                    self.origin[1] + (r as f64 + 0.5) * cell,
                ];
                each((r * self.cols + c) as u32, centre);
            }
        }
    }

    /// The solids filed in a cell (each touches it).
    pub(crate) fn items(&self, cell: u32) -> &[u32] {
        let cell = cell as usize;
        &self.items[self.starts[cell] as usize..self.starts[cell + 1] as usize]
    }

    /// The top of the highest solid filed in a cell (minus infinity for none).
    pub(crate) fn top(&self, cell: u32) -> f64 {
        self.tops[cell as usize]
    }
}

/// The box `[x0, y0, x1, y1]` around a prism's footprint.
fn extent(prism: &Prism) -> [f64; 4] {
    match prism.fp {
        Footprint2::Circle { c, r } => [c[0] - r, c[1] - r, c[0] + r, c[1] + r],
        Footprint2::Rect { c, ux, uy, hx, hy } => {
            let ex = ux[0].abs() * hx + uy[0].abs() * hy;
            let ey = ux[1].abs() * hx + uy[1].abs() * hy;
            [c[0] - ex, c[1] - ey, c[0] + ex, c[1] + ey]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shopfloor_core::floor_map::FloorMap;
    use shopfloor_core::scenario::Scenario;

    /// A square floor of `side` metres with its perimeter and `n` pillars in a row.
    fn scene_of(side: f64, n: usize) -> CameraScene {
        let pillars: Vec<String> = (0..n)
            .map(|k| {
                format!(
                    "(shape: Box(center: ({}, 5.0), size: (0.4, 0.4)), height: 2.0)",
                    3.0 + k as f64 * 0.9
                )
            })
            .collect();
        let text = format!(
            r#"(
            floor: (size: ({side}, {side}), perimeter: Some(())),
            obstacles: [{}],
            gates: [(posts: ((40.0, 30.0), (43.0, 30.0)), colour: (0.0, 1.0, 0.0))],
            robot: (start: Pose(position: (10.0, 25.0), heading_deg: 0.0)),
        )"#,
            pillars.join(", ")
        );
        let s = Scenario::from_ron_str(&text, "scene test").unwrap();
        let map = FloorMap::from_scenario(&s);
        let physics = Physics::new(&map, 0.25, 0.3, &[]);
        CameraScene::new(&physics, &SceneColours::new(&s, &map))
    }

    #[test]
    fn a_huge_floor_gets_coarser_cells_not_more_of_them() {
        let small = scene_of(100.0, 80);
        assert_eq!(small.cell().unwrap().0, CELL);
        let huge = scene_of(1_000.0, 80);
        let (cell, _) = huge.cell().unwrap();
        assert!(cell > 3.8, "cells of {cell} m on a 1 km floor");
        assert!((huge.cols * huge.rows) as f64 <= MAX_CELLS * 1.01);
    }

    #[test]
    fn every_solid_is_filed_in_every_cell_its_box_meets() {
        let scene = scene_of(100.0, 80);
        let (cell, _) = scene.cell().unwrap();
        for (k, solid) in scene.solids.iter().enumerate() {
            let b = extent(&solid.prism);
            // Points of the box, including its corners, lie in cells that list the solid.
            for (fx, fy) in [(0.0, 0.0), (1.0, 1.0), (0.5, 0.5), (0.0, 1.0), (1.0, 0.0)] {
                let (x, y) = (b[0] + fx * (b[2] - b[0]), b[1] + fy * (b[3] - b[1]));
                let (c, r) = scene.cell_at(x, y);
                let listed = scene.items((r * scene.cols + c) as u32);
                assert!(
                    listed.contains(&(k as u32)),
                    "solid {k} missing at ({x}, {y})"
                );
                // And the cell's disc holds the point.
                let centre = [
                    scene.origin[0] + (c as f64 + 0.5) * cell,
                    scene.origin[1] + (r as f64 + 0.5) * cell,
                ];
                let d = ((x - centre[0]).powi(2) + (y - centre[1]).powi(2)).sqrt();
                assert!(d <= cell * std::f64::consts::FRAC_1_SQRT_2 + 1e-9);
            }
        }
    }
}
