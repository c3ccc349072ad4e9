//! The column renderer: one horizontal ray per image column, and every pixel of the column
//! filled from the prisms along it.
//!
//! The camera has no pitch or roll, so all pixels of column `u` look along one horizontal
//! direction `h_u` and differ only in their slope `s_v` (rise per metre of depth). With `h_u`'s
//! forward component 1, the ray `o + t h_u` reaches depth `t`.
//!
//! 1. **Cull** (once per frame, [`gather`]): the prisms whose bounding discs meet the view wedge
//!    (camera to `max_range`), from rapier's broad phase or from a prepared
//!    [`CameraScene`]; the projection of each footprint's part in front of the camera gives the
//!    columns it can cover (a long wall beside the robot covers only its side of the image).
//! 2. **Cast** (once per column, [`cast`]): the column's ray crosses each prism that may cover
//!    it, giving the exact interval `[t_in, t_out]` the ray spends over its footprint; what a
//!    nearer floor-to-top prism hides is never cast.
//! 3. **Fill**: the frame starts as the background (the floor in the rows that reach it, sky
//!    above). Pixel `v` hits prism `[z_lo, z_hi]` on its side at `t_in` when
//!    `z_lo <= cz + s_v t_in <= z_hi`, or its top (bottom) face where `cz + s_v t = z_hi`
//!    (`z_lo`) before `t_out`; the floor `z = 0` at `t = cz / -s_v`. The side's rows are one
//!    run, found from the geometry and checked with the pixel test itself, so a column costs a
//!    few operations per pixel that sees a prism. Prisms are visited nearest first with a
//!    per-column depth buffer, so every pixel gets its nearest hit: exact for this world
//!    ([`fill`]).

use std::cell::RefCell;

use shopfloor_core::components::Pose2;
use shopfloor_core::floor_map::SolidKind;
use shopfloor_core::person_look::{BodyPart, PARTS};
use shopfloor_core::physics::Physics;
use shopfloor_core::scenario::{CameraConfig, Rgb, Scenario};

use super::CameraFrame;
use super::label::PixelLabel;
use super::prism::Prism;
use super::scene::CameraScene;
use super::shading::{lighting, shade};

mod cast;
mod fill;
mod gather;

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
    /// A scene's cells in view: index, centre and depth band; and their order, nearest first.
    cells: Vec<(u32, [f64; 2], u32)>,
    cell_order: Vec<u32>,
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
        self.render_from(out, |s| {
            self.cull(physics, colours, bodies, pose, s);
            self.cast(pose, s);
        });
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
        self.render_from(out, |s| {
            self.gather_and_cast(scene, physics, colours, bodies, pose, s)
        });
    }

    /// Renders with the spans `spans` casts into the scratch's columns: fill every column.
    fn render_from(&self, out: &mut CameraFrame, spans: impl FnOnce(&mut Scratch)) {
        out.resize(self.width as u32, self.height as u32);
        self.background(out);
        SCRATCH.with(|s| {
            let s = &mut *s.borrow_mut();
            spans(s);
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
}
