//! The column renderer: one horizontal ray per image column, and every pixel of the column
//! filled from the prisms along it.
//!
//! The camera has no pitch or roll, so all pixels of column `u` look along one horizontal
//! direction `h_u` and differ only in their slope `s_v` (rise per metre of depth). With `h_u`'s
//! forward component 1, the ray `o + t h_u` reaches depth `t`.
//!
//! 1. **Cull** (once per frame, rapier): the broad phase's BVH gives the colliders whose boxes
//!    meet the box of the view wedge (camera to `max_range`); each one that is an upright
//!    cylinder or a box turned about z becomes a prism, and its footprint's projection gives
//!    the columns it can cover.
//! 2. **Cast** (once per column): the column's ray crosses each prism that may cover it,
//!    giving the exact interval `[t_in, t_out]` the ray spends over its footprint.
//! 3. **Fill**: pixel `v` hits prism `[z_lo, z_hi]` on its side at `t_in` when
//!    `z_lo <= cz + s_v t_in <= z_hi`, or its top (bottom) face where `cz + s_v t = z_hi`
//!    (`z_lo`) before `t_out`; the floor `z = 0` at `t = cz / -s_v`. Prisms are visited nearest
//!    first with a per-column depth buffer, so every pixel gets its nearest hit: exact for this
//!    world, for the cost of one BVH query per frame and a few operations per pixel.

use std::cell::RefCell;

use rapier3d::prelude::*;
use shopfloor_core::components::Pose2;
use shopfloor_core::floor_map::SolidKind;
use shopfloor_core::person_look::{BodyPart, PARTS};
use shopfloor_core::physics::Physics;
use shopfloor_core::scenario::{CameraConfig, Rgb, Scenario};

use super::CameraFrame;
use super::label::PixelLabel;
use super::prism::{Footprint2, Prism};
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
    floor_rgb: Vec<[u8; 3]>,
    /// `FLOOR` or `NONE` per row, the column's start.
    floor_src: Vec<u16>,
    /// Rows that miss the floor within range.
    sky_rows: usize,
}

/// Where a pixel's nearest hit came from.
const NONE: u16 = u16::MAX;
const FLOOR: u16 = u16::MAX - 1;
/// Span indices are stored doubled; the low bit marks a top or bottom face.
const CAP: u16 = 1;

/// One prism along a column's ray.
#[derive(Debug, Clone, Copy)]
struct Span {
    t_in: f64,
    t_out: f64,
    z_lo: f64,
    z_hi: f64,
    label: u8,
    colour: Rgb,
    side_rgb: [u8; 3],
}

/// A prism that may be in view, and the columns it can cover.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    prism: Prism,
    label: u8,
    colour: Rgb,
    u0: usize,
    u1: usize,
}

/// Buffers reused from frame to frame (per thread), so rendering does not allocate.
#[derive(Default)]
struct Scratch {
    candidates: Vec<Candidate>,
    columns: Vec<Vec<Span>>,
    depth: Vec<f64>,
    src: Vec<u16>,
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
        let up = lighting([0.0, 0.0, 1.0]);
        let floor_rgb = floor_depth
            .iter()
            .map(|&t| {
                if t.is_finite() {
                    shade(floor_colour, up, t as f32, cfg.max_range as f32)
                } else {
                    [0, 0, 0]
                }
            })
            .collect();
        let floor_src: Vec<u16> = floor_depth
            .iter()
            .map(|t| if t.is_finite() { FLOOR } else { NONE })
            .collect();
        let sky_rows = floor_src.iter().filter(|&&s| s == NONE).count();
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
            floor_rgb,
            floor_src,
            sky_rows,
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
        out.resize(self.width as u32, self.height as u32);
        SCRATCH.with(|s| {
            let s = &mut *s.borrow_mut();
            self.cull(physics, colours, bodies, pose, s);
            self.cast(pose, s);
            let cz = self.mount.2;
            for u in 0..self.width {
                let mut spans = std::mem::take(&mut s.columns[u]);
                self.fill(u, cz, &mut spans, &mut s.depth, &mut s.src, out);
                s.columns[u] = spans;
            }
        });
    }

    /// Step 1: the prisms that may be in view, with the columns each can cover.
    fn cull(
        &self,
        physics: &Physics,
        colours: &impl Fn(SolidKind) -> Rgb,
        bodies: &PeopleBodies,
        pose: Pose2,
        s: &mut Scratch,
    ) {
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
        let lo = Vector::new(
            o[0].min(a[0]).min(b[0]) as f32 - 1e-3,
            o[1].min(a[1]).min(b[1]) as f32 - 1e-3,
            f32::MIN,
        );
        let hi = Vector::new(
            o[0].max(a[0]).max(b[0]) as f32 + 1e-3,
            o[1].max(a[1]).max(b[1]) as f32 + 1e-3,
            f32::MAX,
        );
        let filter = QueryFilter::default().exclude_collider(physics.robot);
        let qp = physics.world.query_pipeline_with_filter(filter);
        s.candidates.clear();
        for (_, co) in qp.intersect_aabb_conservative(Aabb::new(lo, hi)) {
            let kind = SolidKind::from_user_data(co.user_data);
            if let Some(SolidKind::Person(i)) = kind
                && let Some(parts) = bodies.get(i)
            {
                for part in parts {
                    let prism = Prism::of_part(part);
                    if let Some((u0, u1)) = self.columns_of(&prism, o, fwd, right) {
                        s.candidates.push(Candidate {
                            prism,
                            label: PixelLabel::Person.to_u8(),
                            colour: part.colour,
                            u0,
                            u1,
                        });
                    }
                }
                continue;
            }
            let Some(prism) = Prism::of(co) else {
                continue;
            };
            let Some((u0, u1)) = self.columns_of(&prism, o, fwd, right) else {
                continue;
            };
            let (label, colour) = match kind {
                Some(k) => (PixelLabel::of(k).to_u8(), colours(k)),
                None => (PixelLabel::Obstacle.to_u8(), UNKNOWN_COLOUR),
            };
            s.candidates.push(Candidate {
                prism,
                label,
                colour,
                u0,
                u1,
            });
        }
    }

    /// The columns a prism's footprint can cover (a conservative range), `None` when it is
    /// entirely behind the camera.
    fn columns_of(
        &self,
        prism: &Prism,
        o: [f64; 3],
        fwd: [f64; 2],
        right: [f64; 2],
    ) -> Option<(usize, usize)> {
        let all = Some((0, self.width - 1));
        let to_cam = |p: [f64; 2]| {
            let d = [p[0] - o[0], p[1] - o[1]];
            (
                d[0] * fwd[0] + d[1] * fwd[1],
                d[0] * right[0] + d[1] * right[1],
            )
        };
        const NEAR: f64 = 1e-6;
        let (x0, x1) = match prism.fp {
            Footprint2::Circle { c, r } => {
                let (f, l) = to_cam(c);
                if f + r <= NEAR {
                    return None;
                }
                let d = (f * f + l * l).sqrt();
                if f - r <= NEAR || d <= r * (1.0 + 1e-9) {
                    return all;
                }
                let centre = l.atan2(f);
                let half = (r / d).asin();
                ((centre - half).tan(), (centre + half).tan())
            }
            Footprint2::Rect { c, ux, uy, hx, hy } => {
                let mut x0 = f64::INFINITY;
                let mut x1 = f64::NEG_INFINITY;
                let mut behind = 0;
                for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                    let p = [
                        c[0] + sx * hx * ux[0] + sy * hy * uy[0],
                        c[1] + sx * hx * ux[1] + sy * hy * uy[1],
                    ];
                    let (f, l) = to_cam(p);
                    if f <= NEAR {
                        behind += 1;
                    } else {
                        x0 = x0.min(l / f);
                        x1 = x1.max(l / f);
                    }
                }
                match behind {
                    0 => (x0, x1),
                    4 => return None,
                    _ => return all,
                }
            }
        };
        // Column u looks along x = (u + 0.5 - W / 2) / fx; widen by a column for rounding.
        let centre = self.width as f64 * 0.5 - 0.5;
        let u0 = (x0 * self.fx + centre).floor() - 1.0;
        let u1 = (x1 * self.fx + centre).ceil() + 1.0;
        if u1 < 0.0 || u0 > (self.width - 1) as f64 {
            return None;
        }
        Some((
            u0.max(0.0) as usize,
            u1.min((self.width - 1) as f64) as usize,
        ))
    }

    /// Step 2: each column's ray against the prisms that may cover it.
    fn cast(&self, pose: Pose2, s: &mut Scratch) {
        let (o, fwd, right) = self.frame(pose);
        let o2 = [o[0], o[1]];
        s.columns.resize_with(self.width, Vec::new);
        for col in &mut s.columns {
            col.clear();
        }
        for c in &s.candidates {
            for u in c.u0..=c.u1 {
                let x = self.cols[u];
                let h = [fwd[0] + x * right[0], fwd[1] + x * right[1]];
                let Some(cross) = c.prism.crossing(o2, h) else {
                    continue;
                };
                if cross.t_in > self.max_range {
                    continue;
                }
                let k = lighting([cross.normal[0] as f32, cross.normal[1] as f32, 0.0]);
                s.columns[u].push(Span {
                    t_in: cross.t_in,
                    t_out: cross.t_out,
                    z_lo: c.prism.z_lo,
                    z_hi: c.prism.z_hi,
                    label: c.label,
                    colour: c.colour,
                    side_rgb: shade(c.colour, k, cross.t_in as f32, self.max_range as f32),
                });
            }
        }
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
        let centre = self.height as f64 * 0.5 - 0.5;
        let v0 = (centre - s_max * self.fx).floor() - 1.0;
        let v1 = (centre - s_min * self.fx).ceil() + 2.0;
        let clamp = |v: f64| v.clamp(0.0, self.height as f64) as usize;
        (clamp(v0), clamp(v1))
    }

    /// Step 3: the nearest hit of every pixel of column `u`.
    fn fill(
        &self,
        u: usize,
        cz: f64,
        spans: &mut [Span],
        depth: &mut Vec<f64>,
        src: &mut Vec<u16>,
        out: &mut CameraFrame,
    ) {
        // Nearest first (insertion sort: a handful of spans, often nearly sorted).
        for i in 1..spans.len() {
            let mut j = i;
            while j > 0 && spans[j - 1].t_in > spans[j].t_in {
                spans.swap(j - 1, j);
                j -= 1;
            }
        }
        depth.clear();
        depth.extend_from_slice(&self.floor_depth);
        src.clear();
        src.extend_from_slice(&self.floor_src);
        // Rows that see nothing yet; while there are some, no prism can be skipped.
        let mut open = self.sky_rows;
        for (i, sp) in spans.iter().enumerate() {
            if open == 0 && sp.t_in >= depth.iter().copied().fold(0.0, f64::max) {
                break;
            }
            let (v0, v1) = self.rows_of(sp, cz);
            for v in v0..v1 {
                // Every hit on this prism is at `t >= t_in`: a pixel already this near is final.
                if depth[v] <= sp.t_in {
                    continue;
                }
                let sv = self.rows[v];
                let z_in = cz + sv * sp.t_in;
                let (t, cap) = if z_in >= sp.z_lo && z_in <= sp.z_hi {
                    (sp.t_in, 0)
                } else if z_in > sp.z_hi && sv < 0.0 {
                    ((sp.z_hi - cz) / sv, CAP)
                } else if z_in < sp.z_lo && sv > 0.0 {
                    ((sp.z_lo - cz) / sv, CAP)
                } else {
                    continue;
                };
                if t <= sp.t_out && t < depth[v] && t <= self.max_range {
                    if src[v] == NONE {
                        open -= 1;
                    }
                    depth[v] = t;
                    src[v] = ((i as u16) << 1) | cap;
                }
            }
        }
        let w = self.width;
        let up = lighting([0.0, 0.0, 1.0]);
        let down = lighting([0.0, 0.0, -1.0]);
        let max_range = self.max_range as f32;
        for v in 0..self.height {
            let idx = v * w + u;
            let (d, rgb, label) = match src[v] {
                NONE => (0.0, [0, 0, 0], PixelLabel::Nothing.to_u8()),
                FLOOR => (
                    self.floor_depth[v] as f32,
                    self.floor_rgb[v],
                    PixelLabel::Floor.to_u8(),
                ),
                code => {
                    let sp = &spans[(code >> 1) as usize];
                    if code & CAP == 0 {
                        (sp.t_in as f32, sp.side_rgb, sp.label)
                    } else {
                        let d = depth[v] as f32;
                        let k = if self.rows[v] < 0.0 { up } else { down };
                        (d, shade(sp.colour, k, d, max_range), sp.label)
                    }
                }
            };
            out.depth[idx] = d;
            out.rgb[3 * idx] = rgb[0];
            out.rgb[3 * idx + 1] = rgb[1];
            out.rgb[3 * idx + 2] = rgb[2];
            out.label[idx] = label;
        }
    }
}
