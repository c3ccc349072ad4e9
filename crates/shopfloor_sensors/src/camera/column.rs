//! The column renderer: one horizontal ray per image column, and every pixel of the column
//! filled from the prisms along it.
//!
//! The camera has no pitch or roll, so all pixels of column `u` look along one horizontal
//! direction `h_u` and differ only in their slope `s_v` (rise per metre of depth). With `h_u`'s
//! forward component 1, the ray `o + t h_u` reaches depth `t`.
//!
//! 1. **Cull** (once per frame, rapier): the broad phase's BVH gives the colliders whose boxes
//!    meet the box of the view wedge (camera to `max_range`); each one that is an upright
//!    cylinder or a box turned about z becomes a prism, and the projection of its footprint's
//!    part in front of the camera gives the columns it can cover (a long wall beside the robot
//!    covers only its side of the image).
//! 2. **Cast** (once per column): the column's ray crosses each prism that may cover it,
//!    giving the exact interval `[t_in, t_out]` the ray spends over its footprint.
//! 3. **Fill**: the frame starts as the background (the floor in the rows that reach it, sky
//!    above). Pixel `v` hits prism `[z_lo, z_hi]` on its side at `t_in` when
//!    `z_lo <= cz + s_v t_in <= z_hi`, or its top (bottom) face where `cz + s_v t = z_hi`
//!    (`z_lo`) before `t_out`; the floor `z = 0` at `t = cz / -s_v`. The side's rows are one
//!    run, found from the geometry and checked with the pixel test itself, so a column costs a
//!    few operations per pixel that sees a prism. Prisms are visited nearest first with a
//!    per-column depth buffer, so every pixel gets its nearest hit: exact for this world.

use std::cell::RefCell;

use rapier3d::prelude::*;
use shopfloor_core::components::Pose2;
use shopfloor_core::floor_map::SolidKind;
use shopfloor_core::person_look::{BodyPart, PARTS};

use super::scene::CameraScene;
use shopfloor_core::physics::Physics;
use shopfloor_core::scenario::{CameraConfig, Rgb, Scenario};

use super::CameraFrame;
use super::label::PixelLabel;
use super::prism::{Crossing, Footprint2, Prism};
use super::shading::{lighting, shade};

/// A pinhole RGB-D camera on the robot, rendering by columns. Also holds the geometry the
/// per-pixel reference renderer uses.
#[derive(Debug, Clone, PartialEq)]
pub struct ColumnCamera {
    width: usize,
    height: usize,
    fx: f64,
    mount: (f64, f64, f64),
    max_range: f64,
    floor: Rgb,
    /// Horizontal offset of each column's ray, per metre of depth (positive to the right).
    cols: Vec<f64>,
    /// Slope of each row's ray, rise per metre of depth (row 0 at the top).
    rows: Vec<f64>,
    /// Depth of the floor in each row; infinite when the row misses it within range.
    floor_depth: Vec<f64>,
    /// Whether `floor_depth` never grows down the image (so its farthest row from any row
    /// on is that row): true for every camera above the floor.
    floor_descends: bool,
    /// The image with no prism in view: the floor where rows reach it, nothing above.
    background: CameraFrame,
    /// Lighting of a top face (seen from above) and of a bottom face (from below).
    light_up: f32,
    light_down: f32,
}

/// One prism along a column's ray.
#[derive(Debug, Clone, Copy)]
struct Span {
    t_in: f64,
    t_out: f64,
    z_lo: f64,
    z_hi: f64,
    label: u8,
    colour: Rgb,
    /// Lighting of the side face where the ray enters (shaded only if a pixel shows it).
    side_light: f32,
    /// The index of its candidate: spans at the same depth are visited in candidate order.
    key: u32,
}

/// A prism that may be in view, and the columns it can cover.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    prism: Prism,
    label: u8,
    colour: Rgb,
    u0: usize,
    u1: usize,
    /// A lower bound on the depth at which a column's ray can meet it.
    nearest: f64,
    /// The depth of its footprint's centre.
    centre: f64,
    /// Its place in the order in which spans at equal depth are visited.
    key: u32,
}

/// A prism and how it looks, before culling.
struct Look {
    prism: Prism,
    label: u8,
    colour: Rgb,
    key: u32,
}

/// Buffers reused from frame to frame (per thread), so rendering does not allocate.
#[derive(Default)]
struct Scratch {
    candidates: Vec<Candidate>,
    columns: Vec<Vec<Span>>,
    /// Per column, a depth beyond which nothing is seen (see [`ColumnCamera::cast`]).
    hidden_beyond: Vec<f64>,
    /// Indices of the occluding candidates, nearest first.
    near_first: Vec<u32>,
    /// Per static prism of a scene, the last frame that met it; and this frame's stamp.
    stamps: Vec<u32>,
    frame_stamp: u32,
    fill: FillScratch,
}

/// One column's working buffers.
#[derive(Default)]
struct FillScratch {
    /// Nearest hit so far per row.
    depth: Vec<f64>,
    /// Span indices, nearest first.
    order: Vec<u32>,
    /// The top of the highest prism in view.
    z_top: f64,
}

thread_local! {
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
}

/// The bodies the camera shows for people, by person index (see
/// [`shopfloor_core::person_look`]); a person without one is seen as its collider.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PeopleBodies {
    bodies: Vec<Option<[BodyPart; PARTS]>>,
}

impl PeopleBodies {
    /// No bodies (everyone is seen as a collider).
    pub fn clear(&mut self) {
        self.bodies.clear();
    }

    /// Person `index` is seen as `parts`.
    pub fn set(&mut self, index: usize, parts: [BodyPart; PARTS]) {
        if self.bodies.len() <= index {
            self.bodies.resize(index + 1, None);
        }
        self.bodies[index] = Some(parts);
    }

    /// The parts of person `index`, if it has a body.
    pub fn get(&self, index: usize) -> Option<&[BodyPart; PARTS]> {
        self.bodies.get(index).and_then(Option::as_ref)
    }

    /// Whether no person has a body.
    pub fn is_empty(&self) -> bool {
        self.bodies.iter().all(Option::is_none)
    }
}

/// The part of the floor plane that the columns' rays sweep within range, for culling prisms
/// by their bounding discs.
struct ViewWedge {
    origin: [f64; 3],
    o: [f64; 2],
    fwd: [f64; 2],
    right: [f64; 2],
    /// The edge rays' lateral offsets per metre of depth (left, right) and the lengths of
    /// those rays per metre of depth.
    edges: [(f64, f64); 2],
    max_range: f64,
}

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

    /// Whether a column's ray may meet the prism within range: not when its bounding disc
    /// lies beyond the range or wholly outside one of the wedge's edges.
    fn may_see(&self, prism: &Prism) -> bool {
        let (c, radius) = prism.bounding_disc();
        self.may_see_disc(c, radius)
    }

    /// [`Self::may_see`] for a disc.
    fn may_see_disc(&self, c: [f64; 2], radius: f64) -> bool {
        let d = [c[0] - self.o[0], c[1] - self.o[1]];
        let f = d[0] * self.fwd[0] + d[1] * self.fwd[1];
        let l = d[0] * self.right[0] + d[1] * self.right[1];
        let [(x0, n0), (x1, n1)] = self.edges;
        let clear = |outside: f64, n: f64| outside > radius * n + CULL_SLACK;
        !(f - radius > self.max_range || clear(x0 * f - l, n0) || clear(l - x1 * f, n1))
    }
}

/// Colour of colliders whose `user_data` names no solid.
pub const UNKNOWN_COLOUR: Rgb = Rgb(0.5, 0.5, 0.5);

impl ColumnCamera {
    /// A camera as configured, seeing the floor in `floor_colour`.
    pub fn new(cfg: &CameraConfig, floor_colour: Rgb) -> Self {
        let width = cfg.width.max(1) as usize;
        let height = cfg.height.max(1) as usize;
        let fx = (width as f64 * 0.5) / (cfg.hfov_deg.to_radians() * 0.5).tan();
        let cols = (0..width)
            .map(|u| (u as f64 + 0.5 - width as f64 * 0.5) / fx)
            .collect();
        let rows: Vec<f64> = (0..height)
            .map(|v| -(v as f64 + 0.5 - height as f64 * 0.5) / fx)
            .collect();
        let cz = cfg.mount.2;
        let floor_depth: Vec<f64> = rows
            .iter()
            .map(|&s| {
                let t = if s < 0.0 { cz / -s } else { f64::INFINITY };
                if t <= cfg.max_range { t } else { f64::INFINITY }
            })
            .collect();
        let floor_descends = floor_depth.windows(2).all(|p| p[1] <= p[0]);
        let up = lighting([0.0, 0.0, 1.0]);
        let floor_rgb: Vec<[u8; 3]> = floor_depth
            .iter()
            .map(|&t| {
                if t.is_finite() {
                    shade(floor_colour, up, t as f32, cfg.max_range as f32)
                } else {
                    [0, 0, 0]
                }
            })
            .collect();
        let mut background = CameraFrame::new(width as u32, height as u32);
        for v in 0..height {
            let (d, c, l) = if floor_depth[v].is_finite() {
                (floor_depth[v] as f32, floor_rgb[v], PixelLabel::Floor)
            } else {
                (0.0, [0, 0, 0], PixelLabel::Nothing)
            };
            for u in 0..width {
                let i = background.index(u, v);
                background.depth[i] = d;
                background.rgb[3 * i..3 * i + 3].copy_from_slice(&c);
                background.label[i] = l.to_u8();
            }
        }
        Self {
            width,
            height,
            fx,
            mount: cfg.mount,
            max_range: cfg.max_range,
            floor: floor_colour,
            cols,
            rows,
            floor_depth,
            floor_descends,
            background,
            light_up: up,
            light_down: lighting([0.0, 0.0, -1.0]),
        }
    }

    /// The camera a scenario describes (`sensors.camera`, `floor.colour`).
    pub fn from_scenario(s: &Scenario) -> Self {
        Self::new(&s.sensors.camera, s.floor.colour)
    }

    /// Image width, pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Image height, pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Focal length in pixels (`fx = fy`).
    pub fn focal_length(&self) -> f64 {
        self.fx
    }

    /// The tangent of half the horizontal field of view (the view's edge rays lie at this
    /// lateral offset per metre forward).
    pub fn half_fov_tan(&self) -> f64 {
        self.width as f64 * 0.5 / self.fx
    }

    /// Range beyond which the camera sees nothing, metres of depth.
    pub fn max_range(&self) -> f64 {
        self.max_range
    }

    /// The floor colour.
    pub fn floor_colour(&self) -> Rgb {
        self.floor
    }

    /// A black frame of this camera's size.
    pub fn new_frame(&self) -> CameraFrame {
        CameraFrame::new(self.width as u32, self.height as u32)
    }

    /// The camera centre in the world `(x, y, z)` and its forward and right unit vectors on
    /// the floor plane, for a robot at `pose`.
    pub fn frame(&self, pose: Pose2) -> ([f64; 3], [f64; 2], [f64; 2]) {
        let (s, c) = pose.theta.sin_cos();
        let (f, l, u) = self.mount;
        (
            [pose.x + f * c - l * s, pose.y + f * s + l * c, u],
            [c, s],
            [s, -c],
        )
    }

    /// The direction of pixel `(u, v)`'s ray, scaled so its forward component is 1 (so a hit
    /// at ray parameter `t` has depth `t`).
    pub fn pixel_direction(&self, pose: Pose2, u: usize, v: usize) -> [f64; 3] {
        let (_, fwd, right) = self.frame(pose);
        let x = self.cols[u];
        [fwd[0] + x * right[0], fwd[1] + x * right[1], self.rows[v]]
    }

    /// Renders the view from a robot at `pose` into `out` (resized as needed). The robot's
    /// own collider is not seen; `colours` gives the material colour of solids and people.
    /// People are seen as their colliders (plain cylinders); [`Self::render_with_bodies`] shows
    /// human bodies instead.
    pub fn render(
        &self,
        physics: &Physics,
        colours: &impl Fn(SolidKind) -> Rgb,
        pose: Pose2,
        out: &mut CameraFrame,
    ) {
        self.render_with_bodies(physics, colours, &PeopleBodies::default(), pose, out);
    }

    /// [`Self::render`], with the person of index `i` seen as `bodies`' parts where it has them
    /// (its collider where it has none).
    pub fn render_with_bodies(
        &self,
        physics: &Physics,
        colours: &impl Fn(SolidKind) -> Rgb,
        bodies: &PeopleBodies,
        pose: Pose2,
        out: &mut CameraFrame,
    ) {
        self.render_from(out, pose, |s| self.cull(physics, colours, bodies, pose, s));
    }

    /// [`Self::render_with_bodies`] with the static prisms taken from `scene` (prepared once for
    /// this world) and only the people from `physics`: the same images, faster on large maps.
    /// Falls back to [`Self::render_with_bodies`] when colliders were added to or removed
    /// from the world since the scene was taken.
    pub fn render_scene(
        &self,
        scene: &CameraScene,
        physics: &Physics,
        colours: &impl Fn(SolidKind) -> Rgb,
        bodies: &PeopleBodies,
        pose: Pose2,
        out: &mut CameraFrame,
    ) {
        if !scene.describes(physics) {
            return self.render_with_bodies(physics, colours, bodies, pose, out);
        }
        self.render_from(out, pose, |s| {
            self.gather(scene, physics, colours, bodies, pose, s)
        });
    }

    /// Renders with the candidates `gather` lists: cast, then fill every column.
    fn render_from(&self, out: &mut CameraFrame, pose: Pose2, gather: impl FnOnce(&mut Scratch)) {
        out.resize(self.width as u32, self.height as u32);
        self.background(out);
        SCRATCH.with(|s| {
            let s = &mut *s.borrow_mut();
            gather(s);
            self.cast(pose, s);
            let cz = self.mount.2;
            for (u, spans) in s.columns.iter_mut().enumerate() {
                self.fill(u, cz, spans, &mut s.fill, out);
            }
        });
    }

    /// Fills `out` (of this camera's size) with what the camera sees where no prism is in
    /// the way: the floor in the rows that reach it within range, nothing above.
    fn background(&self, out: &mut CameraFrame) {
        out.depth.copy_from_slice(&self.background.depth);
        out.rgb.copy_from_slice(&self.background.rgb);
        out.label.copy_from_slice(&self.background.label);
    }

    /// The view from `pose`: its wedge, and the box `[x0, y0, x1, y1]` around it.
    fn view(&self, pose: Pose2) -> (ViewWedge, [f64; 4]) {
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
    fn cull(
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

    /// Step 1 (from a scene): the static prisms that may be in view, keyed by their place in
    /// the scene, then the people, keyed after them in index order.
    fn gather(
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
        // A solid filed in several cells is met once per cell: stamp it with the frame.
        s.frame_stamp = s.frame_stamp.wrapping_add(1);
        if s.frame_stamp == 0 {
            s.stamps.fill(0);
            s.frame_stamp = 1;
        }
        s.stamps.resize(scene.len(), 0);
        let (stamp, stamps, candidates) = (s.frame_stamp, &mut s.stamps, &mut s.candidates);
        scene.for_each_near(
            bounds,
            |c, r| wedge.may_see_disc(c, r),
            |k| {
                if std::mem::replace(&mut stamps[k as usize], stamp) == stamp {
                    return;
                }
                let solid = scene.solid(k);
                let look = Look {
                    prism: solid.prism,
                    label: solid.label,
                    colour: solid.colour,
                    key: k,
                };
                self.consider(&wedge, look, candidates);
            },
        );
        let mut key = scene.len() as u32;
        for (i, &handle) in physics.people.iter().enumerate() {
            if let Some(parts) = bodies.get(i) {
                for part in parts {
                    self.consider(&wedge, Self::part_look(part, key), candidates);
                    key += 1;
                }
            } else if let Some(co) = physics.world.colliders.get(handle)
                && let Some(look) = Self::collider_look(co, colours, key)
            {
                self.consider(&wedge, look, candidates);
                key += 1;
            }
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
    fn consider(&self, wedge: &ViewWedge, look: Look, candidates: &mut Vec<Candidate>) {
        if !wedge.may_see(&look.prism) {
            return;
        }
        let (o, fwd, right) = (wedge.origin, wedge.fwd, wedge.right);
        if let Some((u0, u1, nearest)) = self.columns_of(&look.prism, o, fwd, right) {
            let (c, _) = look.prism.bounding_disc();
            let centre = (c[0] - o[0]) * fwd[0] + (c[1] - o[1]) * fwd[1];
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
    fn columns_of(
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
        // Column u looks along x = (u + 0.5 - W / 2) / fx; widen by a column for rounding.
        let centre = self.width as f64 * 0.5 - 0.5;
        let u0 = (x0 * self.fx + centre).floor() - 1.0;
        let u1 = (x1 * self.fx + centre).ceil() + 1.0;
        let last = self.width as f64 - 1.0;
        (u1 >= 0.0 && u0 <= last).then(|| (u0.max(0.0) as usize, u1.min(last) as usize, nearest))
    }

    /// Step 2: each column's ray against the prisms that may cover it, leaving out what a
    /// nearer wall hides.
    ///
    /// An *occluder* stands on the floor and is as tall as the tallest prism in view, with the
    /// camera no higher than its top. Once [`Self::fill`] has drawn the nearest occluder of a
    /// column, at depth `t`, every row that can still change holds `t` or, below its side,
    /// the floor nearer than `t` (up to rounding, hence the margin), so `fill` stops at the
    /// first prism entered beyond that: those are left out here, whole candidates when their
    /// footprint's nearest possible depth is beyond that bound in every column they cover.
    /// The images are those of casting everything.
    fn cast(&self, pose: Pose2, s: &mut Scratch) {
        let (o, fwd, right) = self.frame(pose);
        let o2 = [o[0], o[1]];
        let cz = self.mount.2;
        s.columns.resize_with(self.width, Vec::new);
        for col in &mut s.columns {
            col.clear();
        }
        let z_top = s
            .candidates
            .iter()
            .map(|c| c.prism.z_hi)
            .fold(f64::NEG_INFINITY, f64::max);
        s.fill.z_top = z_top;
        let is_occluder =
            |c: &Candidate| cz <= z_top && c.prism.z_lo <= 0.0 && c.prism.z_hi >= z_top;
        let bound = &mut s.hidden_beyond;
        bound.clear();
        bound.resize(self.width, f64::INFINITY);
        let occluding_range = self.max_range * (1.0 - 1e-6);
        let ray = |u: usize| {
            let x = self.cols[u];
            [fwd[0] + x * right[0], fwd[1] + x * right[1]]
        };
        let span = |c: &Candidate, cross: Crossing| Span {
            t_in: cross.t_in,
            t_out: cross.t_out,
            z_lo: c.prism.z_lo,
            z_hi: c.prism.z_hi,
            label: c.label,
            colour: c.colour,
            side_light: lighting([cross.normal[0] as f32, cross.normal[1] as f32, 0.0]),
            key: c.key,
        };
        // Occluders about nearest first (by half-metre bands of their nearest depth, a
        // counting sort), so that one hidden behind nearer ones is mostly skipped whole.
        const BANDS: usize = 32;
        let band_of = |c: &Candidate| {
            let b = c.centre / self.max_range * BANDS as f64;
            (b.max(0.0) as usize).min(BANDS - 1)
        };
        let mut starts = [0u32; BANDS + 1];
        for c in s.candidates.iter().filter(|c| is_occluder(c)) {
            starts[band_of(c) + 1] += 1;
        }
        for b in 1..=BANDS {
            starts[b] += starts[b - 1];
        }
        let near_first = &mut s.near_first;
        near_first.clear();
        near_first.resize(starts[BANDS] as usize, 0);
        for (k, c) in s.candidates.iter().enumerate() {
            if is_occluder(c) {
                let slot = &mut starts[band_of(c)];
                near_first[*slot as usize] = k as u32;
                *slot += 1;
            }
        }
        let hidden = |nearest: f64, b: f64| nearest > b * (1.0 + 1e-9) + 1e-12;
        for &k in near_first.iter() {
            let c = &s.candidates[k as usize];
            if bound[c.u0..=c.u1].iter().all(|&b| hidden(c.nearest, b)) {
                continue;
            }
            let footprint = c.prism.seen_from(o2);
            for u in c.u0..=c.u1 {
                if hidden(c.nearest, bound[u]) {
                    continue;
                }
                let Some(cross) = footprint.crossing(ray(u)) else {
                    continue;
                };
                if cross.t_in > self.max_range || hidden(cross.t_in, bound[u]) {
                    continue;
                }
                if cross.t_in <= occluding_range {
                    bound[u] = bound[u].min(cross.t_in);
                }
                s.columns[u].push(span(c, cross));
            }
        }
        for b in bound.iter_mut() {
            *b = *b * (1.0 + 1e-9) + 1e-12;
        }
        for c in &s.candidates {
            if is_occluder(c) {
                continue;
            }
            if bound[c.u0..=c.u1].iter().all(|&b| c.nearest > b) {
                continue;
            }
            let footprint = c.prism.seen_from(o2);
            for u in c.u0..=c.u1 {
                if c.nearest > bound[u] {
                    continue;
                }
                let Some(cross) = footprint.crossing(ray(u)) else {
                    continue;
                };
                if cross.t_in > self.max_range || cross.t_in > bound[u] {
                    continue;
                }
                s.columns[u].push(span(c, cross));
            }
        }
        for (col, &b) in s.columns.iter_mut().zip(bound.iter()) {
            col.retain(|sp| sp.t_in <= b);
        }
    }

    /// About the row whose ray has `slope` (any row where the slope is not finite).
    fn row_at(&self, slope: f64) -> usize {
        let v = self.height as f64 * 0.5 - 0.5 - slope * self.fx;
        // Saturating, and 0 for NaN: an estimate that `first_not` corrects.
        v.max(0.0) as usize
    }

    /// Rows whose rays may meet the rectangle `[t_in, t_out] x [z_lo, z_hi]` of the column's
    /// vertical plane (a contiguous range, widened by one row for rounding).
    fn rows_of(&self, sp: &Span, cz: f64) -> (usize, usize) {
        if sp.t_in <= 1e-9 {
            return (0, self.height);
        }
        let a = (sp.z_lo - cz) / sp.t_in;
        let b = (sp.z_lo - cz) / sp.t_out;
        let c = (sp.z_hi - cz) / sp.t_in;
        let d = (sp.z_hi - cz) / sp.t_out;
        let s_min = a.min(b);
        let s_max = c.max(d);
        // Truncation (cheaper than floor and ceil) widened by one row more on each side.
        let centre = self.height as f64 * 0.5 - 0.5;
        let v0 = (centre - s_max * self.fx) as isize - 2;
        let v1 = (centre - s_min * self.fx) as isize + 3;
        let clamp = |v: isize| v.clamp(0, self.height as isize) as usize;
        (clamp(v0), clamp(v1))
    }

    /// Step 3: the nearest hit of every pixel of column `u`. `out` already holds the
    /// background (floor and sky), so only pixels that see a prism are written.
    ///
    /// Prisms are visited nearest first by `t_in` and a pixel takes a hit only when it is
    /// strictly nearer than what it holds, so the pixel ends with its nearest hit (the first
    /// in that order on ties). A hit on a prism's side lies at its `t_in`, which no later prism
    /// can undercut, so it is final when written; a hit on a top or bottom face may still be
    /// overwritten by a nearer side further down the list.
    fn fill(&self, u: usize, cz: f64, spans: &[Span], s: &mut FillScratch, out: &mut CameraFrame) {
        if spans.is_empty() {
            return;
        }
        // Nearest first, ties in the order the spans came (a stable insertion sort of their
        // indices: a handful of spans, and moving indices costs less than moving spans).
        let order = &mut s.order;
        order.clear();
        order.extend(0..spans.len() as u32);
        let after = |a: &Span, b: &Span| a.t_in > b.t_in || (a.t_in == b.t_in && a.key > b.key);
        for i in 1..order.len() {
            let mut j = i;
            while j > 0 && after(&spans[order[j - 1] as usize], &spans[order[j] as usize]) {
                order.swap(j - 1, j);
                j -= 1;
            }
        }
        let depth = &mut s.depth;
        depth.resize(self.height, 0.0);
        depth.copy_from_slice(&self.floor_depth);
        // A prism entered at `t_in` or later can change only a pixel that holds something
        // beyond `t_in`, and not one of the rows that look up over the top of every prism
        // at that depth (`cz + s_v t > z_top`, with `s_v >= 0`): those rows are the prefix
        // `..reach`, which only grows as `t_in` does. Once no row from `reach` on holds a
        // depth beyond `t_in` (their farthest is `far`, recomputed only after pixels changed
        // or `reach` moved), the column is final.
        let z_top = s.z_top;
        let mut reach = 0;
        let mut far = f64::INFINITY;
        let mut changed = true;
        let mut drawn = false;
        let w = self.width;
        let max_range = self.max_range as f32;
        for sp in order.iter().map(|&i| &spans[i as usize]) {
            let reach_before = reach;
            while reach < self.height
                && self.rows[reach] >= 0.0
                && cz + self.rows[reach] * sp.t_in > z_top
            {
                reach += 1;
            }
            if changed || reach != reach_before {
                // Until a pixel changes the column is the floor, whose depth never grows
                // down the image: its farthest row from `reach` on is the first.
                far = if drawn || !self.floor_descends {
                    farthest(&depth[reach..])
                } else {
                    self.floor_depth.get(reach).copied().unwrap_or(0.0)
                };
                changed = false;
            }
            if sp.t_in >= far {
                break;
            }
            let (v0, v1) = self.rows_of(sp, cz);
            // The height where row v's ray reaches the side, `cz + s_v t_in`, never rises
            // with v, so the rows above the side (over its top), on it, and below it (under
            // its bottom) are three runs, found with the very comparisons a pixel test makes.
            let above = |v: usize| cz + self.rows[v] * sp.t_in > sp.z_hi;
            let on = |v: usize| cz + self.rows[v] * sp.t_in >= sp.z_lo;
            let a = first_not(above, self.row_at((sp.z_hi - cz) / sp.t_in), v0, v1);
            let b = first_not(on, self.row_at((sp.z_lo - cz) / sp.t_in), a, v1);
            // A face hit at `t` is taken when it lies within the prism's extent and range,
            // and nearer than what the pixel holds; a top face is seen from above only.
            let mut cap = |v: usize, z: f64, k: f32, depth: &mut [f64]| {
                let t = (z - cz) / self.rows[v];
                if t <= sp.t_out && t < depth[v] && t <= self.max_range {
                    changed = true;
                    drawn = true;
                    depth[v] = t;
                    let rgb = shade(sp.colour, k, t as f32, max_range);
                    out.put(v * w + u, t as f32, rgb, sp.label);
                }
            };
            for v in v0..a {
                if depth[v] > sp.t_in && self.rows[v] < 0.0 {
                    cap(v, sp.z_hi, self.light_up, depth);
                }
            }
            for v in b..v1 {
                if depth[v] > sp.t_in && self.rows[v] > 0.0 {
                    cap(v, sp.z_lo, self.light_down, depth);
                }
            }
            if a < b && sp.t_in <= sp.t_out && sp.t_in <= self.max_range {
                let rgb = shade(sp.colour, sp.side_light, sp.t_in as f32, max_range);
                let t32 = sp.t_in as f32;
                for (v, d) in (a..b).zip(&mut depth[a..b]) {
                    if *d > sp.t_in {
                        changed = true;
                        drawn = true;
                        *d = sp.t_in;
                        out.put(v * w + u, t32, rgb, sp.label);
                    }
                }
            }
        }
    }
}

/// The largest of `depths` (0 for none): four running maxima, so the comparisons need not
/// wait for one another.
fn farthest(depths: &[f64]) -> f64 {
    let mut m = [0.0f64; 4];
    let chunks = depths.chunks_exact(4);
    let rest = chunks.remainder();
    for c in chunks {
        for k in 0..4 {
            m[k] = if c[k] > m[k] { c[k] } else { m[k] };
        }
    }
    for &d in rest {
        m[0] = if d > m[0] { d } else { m[0] };
    }
    let a = if m[1] > m[0] { m[1] } else { m[0] };
    let b = if m[3] > m[2] { m[3] } else { m[2] };
    if b > a { b } else { a }
}

/// The first row of `lo..hi` where `holds` (true on a prefix of the range, then false)
/// is false, searched from the estimate `guess`: a step or two where the guess comes
/// from the same geometry (a binary search's dependent chain costs far more).
fn first_not(holds: impl Fn(usize) -> bool, guess: usize, lo: usize, hi: usize) -> usize {
    let mut v = guess.clamp(lo, hi);
    while v > lo && !holds(v - 1) {
        v -= 1;
    }
    while v < hi && holds(v) {
        v += 1;
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn the_row_search_finds_the_first_row_that_fails() {
        let holds = |v: usize| v < 17;
        for guess in [0, 5, 16, 17, 18, 40, 64, 500] {
            assert_eq!(first_not(holds, guess, 3, 60), 17, "from {guess}");
        }
        assert_eq!(first_not(|_| true, 10, 3, 60), 60);
        assert_eq!(first_not(|_| false, 10, 3, 60), 3);
    }
}
