//! Step 1 of the column renderer: the prisms that may be in view, from rapier's broad phase
//! or from a prepared [`CameraScene`], each with the columns it can cover.

use rapier3d::prelude::*;
use shopfloor_core::components::Pose2;
use shopfloor_core::floor_map::SolidKind;
use shopfloor_core::person_look::BodyPart;
use shopfloor_core::physics::Physics;
use shopfloor_core::scenario::Rgb;

use super::cast::{BANDS, Caster, band};
use super::{Candidate, ColumnCamera, Look, PeopleBodies, Scratch};
use crate::camera::UNKNOWN_COLOUR;
use crate::camera::label::PixelLabel;
use crate::camera::prism::{Footprint2, Prism};
use crate::camera::scene::CameraScene;

/// The part of the floor plane that the columns' rays sweep within range, for culling prisms
/// by their bounding discs.
pub(super) struct ViewWedge {
    origin: [f64; 3],
    o: [f64; 2],
    fwd: [f64; 2],
    right: [f64; 2],
    /// The edge rays' lateral offsets per metre of depth (left, right) and the lengths of
    /// those rays per metre of depth.
    edges: [(f64, f64); 2],
    max_range: f64,
}

/// `v.floor()` without a call into libm (exact for every finite `v`; the x86-64 baseline has no
/// rounding instruction).
#[inline]
fn floor(v: f64) -> f64 {
    if v.abs() >= 4_503_599_627_370_496.0 || v.is_nan() {
        return v.floor();
    }
    let t = v as i64 as f64;
    if t > v { t - 1.0 } else { t }
}

/// Up to this many static solids, a frame considers each one rather than walking the grid.
const FEW_SOLIDS: usize = 64;

/// Distance by which a disc must clear the wedge to be culled, far beyond any rounding of a
/// ray's crossing.
const CULL_SLACK: f64 = 1e-4;

impl ViewWedge {
    fn new(
        o: [f64; 3],
        fwd: [f64; 2],
        right: [f64; 2],
        left_edge: f64,
        right_edge: f64,
        max_range: f64,
    ) -> Self {
        let edge = |x: f64| (x, (1.0 + x * x).sqrt());
        Self {
            origin: o,
            o: [o[0], o[1]],
            fwd,
            right,
            edges: [edge(left_edge), edge(right_edge)],
            max_range,
        }
    }

    /// Whether a column's ray may meet a disc within range: not when it lies beyond the range
    /// or wholly outside one of the wedge's edges. Gives the depth of its centre when it may.
    fn may_see_disc(&self, c: [f64; 2], radius: f64) -> Option<f64> {
        let d = [c[0] - self.o[0], c[1] - self.o[1]];
        let f = d[0] * self.fwd[0] + d[1] * self.fwd[1];
        let l = d[0] * self.right[0] + d[1] * self.right[1];
        let [(x0, n0), (x1, n1)] = self.edges;
        let clear = |outside: f64, n: f64| outside > radius * n + CULL_SLACK;
        let hidden = f - radius > self.max_range || clear(x0 * f - l, n0) || clear(l - x1 * f, n1);
        (!hidden).then_some(f)
    }
}

impl ColumnCamera {
    /// The view from `pose`: its wedge, and the box `[x0, y0, x1, y1]` around it.
    pub(super) fn view(&self, pose: Pose2) -> (ViewWedge, [f64; 4]) {
        let (o, fwd, right) = self.frame(pose);
        let r = self.max_range;
        let (xl, xr) = (self.cols[0], self.cols[self.width - 1]);
        let far = |x: f64| {
            [
                o[0] + r * (fwd[0] + x * right[0]),
                o[1] + r * (fwd[1] + x * right[1]),
            ]
        };
        let (a, b) = (far(xl), far(xr));
        let bounds = [
            o[0].min(a[0]).min(b[0]),
            o[1].min(a[1]).min(b[1]),
            o[0].max(a[0]).max(b[0]),
            o[1].max(a[1]).max(b[1]),
        ];
        (ViewWedge::new(o, fwd, right, xl, xr, r), bounds)
    }

    /// Step 1 (from rapier): the prisms that may be in view, with the columns each can cover,
    /// in the order the broad phase lists their colliders.
    pub(super) fn cull(
        &self,
        physics: &Physics,
        colours: &impl Fn(SolidKind) -> Rgb,
        bodies: &PeopleBodies,
        pose: Pose2,
        s: &mut Scratch,
    ) {
        let (wedge, [x0, y0, x1, y1]) = self.view(pose);
        let lo = Vector::new(x0 as f32 - 1e-3, y0 as f32 - 1e-3, f32::MIN);
        let hi = Vector::new(x1 as f32 + 1e-3, y1 as f32 + 1e-3, f32::MAX);
        let filter = QueryFilter::default().exclude_collider(physics.robot);
        let qp = physics.world.query_pipeline_with_filter(filter);
        s.candidates.clear();
        for (_, co) in qp.intersect_aabb_conservative(Aabb::new(lo, hi)) {
            let kind = SolidKind::from_user_data(co.user_data);
            if let Some(SolidKind::Person(i)) = kind
                && let Some(parts) = bodies.get(i)
            {
                for part in parts {
                    let key = s.candidates.len() as u32;
                    self.consider(&wedge, Self::part_look(part, key), &mut s.candidates);
                }
                continue;
            }
            let key = s.candidates.len() as u32;
            if let Some(look) = Self::collider_look(co, colours, key) {
                self.consider(&wedge, look, &mut s.candidates);
            }
        }
    }

    /// Steps 1 and 2 from a scene: the people, then the scene's cells in view about nearest
    /// first, each cell skipped whole when nearer occluders hide it, its solids listed and
    /// (occluders) cast as they come (for a scene of few solids, every solid, then
    /// [`Self::cast`]). Static solids are keyed by their place in the scene,
    /// the people after them in index order.
    ///
    /// A span that remains enters its prism at a point of some cell the prism is filed in;
    /// that cell's disc covers the point, so the cell is in view and never hidden, and the
    /// prism is met there: skipping hidden cells loses nothing.
    pub(super) fn gather_and_cast(
        &self,
        scene: &CameraScene,
        physics: &Physics,
        colours: &impl Fn(SolidKind) -> Rgb,
        bodies: &PeopleBodies,
        pose: Pose2,
        s: &mut Scratch,
    ) {
        let (wedge, bounds) = self.view(pose);
        s.candidates.clear();
        let first_key = scene.len() as u32;
        self.consider_people(
            &wedge,
            physics,
            colours,
            bodies,
            first_key,
            &mut s.candidates,
        );
        let grid = scene.cell().filter(|_| scene.len() > FEW_SOLIDS);
        let Some((_, cell_radius)) = grid else {
            // A hall's few solids (cells would cost more than they cull), or no grid.
            for k in 0..scene.len() as u32 {
                self.consider(&wedge, Self::scene_look(scene, k), &mut s.candidates);
            }
            return self.cast(pose, s);
        };
        let people = s.candidates.len();
        let z_top = s
            .candidates
            .iter()
            .map(|c| c.prism.z_hi)
            .fold(f64::NEG_INFINITY, f64::max);
        let z_top = self.cells_in_view(scene, &wedge, (bounds, cell_radius), z_top, s);
        let caster = Caster::new(self, pose, z_top, s);
        for k in 0..people {
            let c = s.candidates[k];
            if caster.is_occluder(&c) {
                caster.occlude(&c, s);
            }
        }
        // A solid filed in several cells is met once per cell: stamp it with the frame.
        next_frame_stamp(s, scene.len());
        for i in 0..s.cell_order.len() {
            let (cell, centre, _) = s.cells[s.cell_order[i] as usize];
            self.cast_cell(scene, &wedge, &caster, (cell, centre, cell_radius), s);
        }
        caster.finish(s);
    }

    /// Lists the people as candidates, keyed from `key` on in index order: each body part of
    /// a person with a body, else its collider.
    fn consider_people(
        &self,
        wedge: &ViewWedge,
        physics: &Physics,
        colours: &impl Fn(SolidKind) -> Rgb,
        bodies: &PeopleBodies,
        mut key: u32,
        candidates: &mut Vec<Candidate>,
    ) {
        for (i, &handle) in physics.people.iter().enumerate() {
            if let Some(parts) = bodies.get(i) {
                for part in parts {
                    self.consider(wedge, Self::part_look(part, key), candidates);
                    key += 1;
                }
            } else if let Some(co) = physics.world.colliders.get(handle)
                && let Some(look) = Self::collider_look(co, colours, key)
            {
                self.consider(wedge, look, candidates);
                key += 1;
            }
        }
    }

    /// Lists in `s.cells` the scene's non-empty cells within `bounds` whose discs (radius
    /// `cell_radius`) may be in view, and orders them in `s.cell_order` by bands of their
    /// centre's depth. Returns `z_top` raised to the tops of those cells.
    fn cells_in_view(
        &self,
        scene: &CameraScene,
        wedge: &ViewWedge,
        (bounds, cell_radius): ([f64; 4], f64),
        mut z_top: f64,
        s: &mut Scratch,
    ) -> f64 {
        // The cells in view by bands of their centre's depth (a counting sort).
        let mut starts = [0u32; BANDS + 1];
        let cells = &mut s.cells;
        cells.clear();
        scene.for_each_cell(bounds, |cell, centre| {
            if scene.items(cell).is_empty() {
                return;
            }
            let Some(depth) = wedge.may_see_disc(centre, cell_radius) else {
                return;
            };
            z_top = z_top.max(scene.top(cell));
            let b = band(depth, self.max_range);
            starts[b + 1] += 1;
            cells.push((cell, centre, b as u32));
        });
        order_by_band(&mut starts, cells, &mut s.cell_order);
        z_top
    }

    /// Step 2 for one cell in view (index, centre and disc radius): unless nearer occluders
    /// hide its disc, lists the solids filed in it not yet met this frame, casting each
    /// occluder as it comes.
    #[inline]
    fn cast_cell(
        &self,
        scene: &CameraScene,
        wedge: &ViewWedge,
        caster: &Caster<'_>,
        (cell, centre, cell_radius): (u32, [f64; 2], f64),
        s: &mut Scratch,
    ) {
        let (o, fwd, right) = (wedge.origin, wedge.fwd, wedge.right);
        let disc = Prism {
            fp: Footprint2::Circle {
                c: centre,
                r: cell_radius,
            },
            z_lo: 0.0,
            z_hi: 0.0,
        };
        let Some((u0, u1, nearest)) = self.columns_of(&disc, o, fwd, right) else {
            return;
        };
        if caster.region_hidden(nearest, u0, u1, s) {
            return;
        }
        for &k in scene.items(cell) {
            if std::mem::replace(&mut s.stamps[k as usize], s.frame_stamp) == s.frame_stamp {
                continue;
            }
            let listed = s.candidates.len();
            self.consider(wedge, Self::scene_look(scene, k), &mut s.candidates);
            if let Some(&c) = s.candidates.get(listed)
                && caster.is_occluder(&c)
            {
                caster.occlude(&c, s);
            }
        }
    }

    /// Static solid `k` of a scene as the camera shows it, keyed by its place.
    fn scene_look(scene: &CameraScene, k: u32) -> Look {
        let solid = scene.solid(k);
        Look {
            prism: solid.prism,
            label: solid.label,
            colour: solid.colour,
            key: k,
        }
    }

    /// A body part as the camera shows it.
    fn part_look(part: &BodyPart, key: u32) -> Look {
        Look {
            prism: Prism::of_part(part),
            label: PixelLabel::Person.to_u8(),
            colour: part.colour,
            key,
        }
    }

    /// A collider as the camera shows it, when it is a vertical prism.
    fn collider_look(co: &Collider, colours: &impl Fn(SolidKind) -> Rgb, key: u32) -> Option<Look> {
        let prism = Prism::of(co)?;
        let (label, colour) = match SolidKind::from_user_data(co.user_data) {
            Some(k) => (PixelLabel::of(k).to_u8(), colours(k)),
            None => (PixelLabel::Obstacle.to_u8(), UNKNOWN_COLOUR),
        };
        Some(Look {
            prism,
            label,
            colour,
            key,
        })
    }

    /// Lists `look` as a candidate when a column's ray may meet it within range.
    pub(super) fn consider(&self, wedge: &ViewWedge, look: Look, candidates: &mut Vec<Candidate>) {
        let (c, radius) = look.prism.bounding_disc();
        let Some(centre) = wedge.may_see_disc(c, radius) else {
            return;
        };
        let (o, fwd, right) = (wedge.origin, wedge.fwd, wedge.right);
        if let Some((u0, u1, nearest)) = self.columns_of(&look.prism, o, fwd, right) {
            candidates.push(Candidate {
                prism: look.prism,
                label: look.label,
                colour: look.colour,
                u0,
                u1,
                nearest,
                centre,
                key: look.key,
            });
        }
    }

    /// The columns a prism's footprint can cover (a conservative range) and a lower bound on
    /// the depth at which their rays can meet it; `None` when it is entirely behind the
    /// camera.
    pub(super) fn columns_of(
        &self,
        prism: &Prism,
        o: [f64; 3],
        fwd: [f64; 2],
        right: [f64; 2],
    ) -> Option<(usize, usize, f64)> {
        let to_cam = |p: [f64; 2]| {
            let d = [p[0] - o[0], p[1] - o[1]];
            (
                d[0] * fwd[0] + d[1] * fwd[1],
                d[0] * right[0] + d[1] * right[1],
            )
        };
        const NEAR: f64 = 1e-6;
        let ((x0, x1), nearest) = match prism.fp {
            Footprint2::Circle { c, r } => {
                let (f, l) = to_cam(c);
                if f + r <= NEAR {
                    return None;
                }
                let d = (f * f + l * l).sqrt();
                if f - r <= NEAR || d <= r * (1.0 + 1e-9) {
                    return Some((0, self.width - 1, f - r));
                }
                // The tangents from the camera, `tan(centre -+ half)` with `tan centre = l / f`
                // and `tan half = r / sqrt(d^2 - r^2)`, without trigonometry (the disc lies in
                // front of the camera, so both angles are within a right angle of the axis).
                let (tc, th) = (l / f, r / (d * d - r * r).sqrt());
                (
                    ((tc - th) / (1.0 + tc * th), (tc + th) / (1.0 - tc * th)),
                    f - r,
                )
            }
            Footprint2::Rect { c, ux, uy, hx, hy } => {
                // The columns of the rectangle's part in front of the camera (`f > 0`): its
                // corners there, and where an edge crosses the camera's plane a point seen at
                // the side's infinite offset (both sides if it passes through the camera).
                // A long wall beside the robot so covers only its side of the image.
                let corners =
                    [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(sx, sy)| {
                        to_cam([
                            c[0] + sx * hx * ux[0] + sy * hy * uy[0],
                            c[1] + sx * hx * ux[1] + sy * hy * uy[1],
                        ])
                    });
                let mut x0 = f64::INFINITY;
                let mut x1 = f64::NEG_INFINITY;
                for k in 0..4 {
                    let (f, l) = corners[k];
                    let (g, m) = corners[(k + 1) % 4];
                    if f > 0.0 {
                        x0 = x0.min(l / f);
                        x1 = x1.max(l / f);
                    }
                    if (f > 0.0) != (g > 0.0) {
                        let l_plane = l + (m - l) * (f / (f - g));
                        if l_plane >= 0.0 {
                            x1 = f64::INFINITY;
                        }
                        if l_plane <= 0.0 {
                            x0 = f64::NEG_INFINITY;
                        }
                    }
                }
                if x0 > x1 {
                    return None;
                }
                let nearest = corners.iter().map(|c| c.0).fold(f64::INFINITY, f64::min);
                ((x0, x1), nearest)
            }
        };
        self.column_range(x0, x1).map(|(u0, u1)| (u0, u1, nearest))
    }

    /// The columns whose rays' lateral offsets (per metre of depth) may lie in `[x0, x1]`,
    /// widened by a column for rounding; `None` when no column's may.
    #[inline]
    fn column_range(&self, x0: f64, x1: f64) -> Option<(usize, usize)> {
        // Column u looks along x = (u + 0.5 - W / 2) / fx.
        let centre = self.width as f64 * 0.5 - 0.5;
        let u0 = floor(x0 * self.fx + centre) - 1.0;
        let u1 = -floor(-(x1 * self.fx + centre)) + 1.0;
        let last = self.width as f64 - 1.0;
        (u1 >= 0.0 && u0 <= last).then(|| (u0.max(0.0) as usize, u1.min(last) as usize))
    }
}

/// The counting sort's second half: turns the per-band counts in `starts` (band `b` counted
/// at `b + 1`) into offsets and fills `order` with the indices of `cells` by band.
fn order_by_band(
    starts: &mut [u32; BANDS + 1],
    cells: &[(u32, [f64; 2], u32)],
    order: &mut Vec<u32>,
) {
    for b in 1..=BANDS {
        starts[b] += starts[b - 1];
    }
    order.clear();
    order.resize(cells.len(), 0);
    for (i, &(_, _, b)) in cells.iter().enumerate() {
        let slot = &mut starts[b as usize];
        order[*slot as usize] = i as u32;
        *slot += 1;
    }
}

/// Advances the frame stamp (clearing the stamps when it wraps) and sizes the stamps for a
/// scene of `solids` static solids.
fn next_frame_stamp(s: &mut Scratch, solids: usize) {
    s.frame_stamp = s.frame_stamp.wrapping_add(1);
    if s.frame_stamp == 0 {
        s.stamps.fill(0);
        s.frame_stamp = 1;
    }
    s.stamps.resize(solids, 0);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::prism::Footprint2;
    use shopfloor_core::scenario::CameraConfig;

    fn wall(c: [f64; 2], hx: f64) -> Prism {
        Prism {
            fp: Footprint2::Rect {
                c,
                ux: [1.0, 0.0],
                uy: [0.0, 1.0],
                hx,
                hy: 0.1,
            },
            z_lo: 0.0,
            z_hi: 2.0,
        }
    }

    #[test]
    fn a_wall_beside_the_robot_covers_only_its_side_of_the_image() {
        let camera = ColumnCamera::new(&CameraConfig::default(), Rgb(0.5, 0.5, 0.5));
        let w = camera.width();
        let pose = Pose2 {
            x: 0.0,
            y: 0.0,
            theta: 0.0,
        };
        let (o, fwd, right) = camera.frame(pose);
        // From 5 m behind to 5 m ahead, 1 m to the left (+y is left when facing +x).
        let (u0, u1, _) = camera
            .columns_of(&wall([0.0, 1.0], 5.0), o, fwd, right)
            .unwrap();
        assert_eq!(u0, 0);
        assert!(u1 < w / 2, "the left wall reaches column {u1}");
        let (u0, u1, _) = camera
            .columns_of(&wall([0.0, -1.0], 5.0), o, fwd, right)
            .unwrap();
        assert!(u0 > w / 2 && u1 == w - 1, "the right wall spans {u0}..{u1}");
        // Entirely behind: nothing; through the camera: every column.
        assert!(
            camera
                .columns_of(&wall([-3.0, 0.0], 1.0), o, fwd, right)
                .is_none()
        );
        let (u0, u1, nearest) = camera
            .columns_of(&wall([0.0, 0.0], 1.0), o, fwd, right)
            .unwrap();
        assert_eq!((u0, u1), (0, w - 1));
        assert!(
            nearest < 0.0,
            "the wall around the camera starts at {nearest}"
        );
    }
}
