//! The column renderer: one horizontal ray per image column through rapier's query pipeline,
//! and every pixel of the column filled from the prisms along it.
//!
//! The camera has no pitch or roll, so all pixels of column `u` look along one horizontal
//! direction `h_u` and differ only in their slope `s_v` (rise per metre of depth). The ray
//! `o + t h_u` (with `h_u`'s forward component 1, so `t` is the depth) is traced through the
//! broad phase's BVH with a footprint test that ignores height, which finds every collider
//! whose prism the column can see; each collider's footprint (upright cylinder or box turned
//! about z) gives the exact interval `[t_in, t_out]` the ray spends above it. Pixel `v` then
//! hits prism `[z_lo, z_hi]` on its side at `t_in` when `z_lo <= cz + s_v t_in <= z_hi`,
//! or its top (bottom) face where `cz + s_v t = z_hi` (`z_lo`) before `t_out`; the floor
//! `z = 0` at `t = cz / -s_v`. Prisms are visited nearest first with a per-column depth
//! buffer, so the result is the nearest hit for every pixel, exact for this world, at the cost
//! of one BVH walk per column and a few operations per pixel.

use std::cell::RefCell;

use rapier3d::prelude::*;
use shopfloor_core::components::Pose2;
use shopfloor_core::floor_map::SolidKind;
use shopfloor_core::physics::Physics;
use shopfloor_core::scenario::{CameraConfig, Rgb, Scenario};

use super::label::PixelLabel;
use super::prism::Prism;
use super::shading::{lighting, shade};
use super::CameraFrame;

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

#[derive(Default)]
struct Scratch {
    spans: Vec<Span>,
    depth: Vec<f64>,
    src: Vec<u16>,
}

thread_local! {
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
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
    pub fn render(
        &self,
        physics: &Physics,
        colours: &impl Fn(SolidKind) -> Rgb,
        pose: Pose2,
        out: &mut CameraFrame,
    ) {
        out.resize(self.width as u32, self.height as u32);
        let (o, fwd, right) = self.frame(pose);
        let filter = QueryFilter::default().exclude_collider(physics.robot);
        let qp = physics.world.query_pipeline_with_filter(filter);
        SCRATCH.with(|s| {
            let s = &mut *s.borrow_mut();
            for (u, &x) in self.cols.iter().enumerate() {
                let h = [fwd[0] + x * right[0], fwd[1] + x * right[1]];
                self.column(&qp, colours, o, h, u, s, out);
            }
        });
    }

    fn gather(
        &self,
        qp: &QueryPipeline<'_>,
        colours: &impl Fn(SolidKind) -> Rgb,
        o: [f64; 3],
        h: [f64; 2],
        spans: &mut Vec<Span>,
    ) {
        spans.clear();
        let max_t = self.max_range;
        let (ox, oy) = (o[0] as f32, o[1] as f32);
        let (hx, hy) = (h[0] as f32, h[1] as f32);
        let (ix, iy) = (1.0 / hx, 1.0 / hy);
        let mt = max_t as f32;
        // Slack for f32 rounding: the BVH boxes are conservative, this keeps the test so.
        const EPS: f32 = 1e-3;
        let hits_box = move |node: &rapier3d::parry::partitioning::BvhNode| {
            let (lo, hi) = (node.mins(), node.maxs());
            let mut t0 = 0.0f32;
            let mut t1 = mt;
            for (p, d, inv, lo, hi) in [(ox, hx, ix, lo.x, hi.x), (oy, hy, iy, lo.y, hi.y)] {
                if d == 0.0 {
                    if p < lo - EPS || p > hi + EPS {
                        return false;
                    }
                } else {
                    let ta = (lo - EPS - p) * inv;
                    let tb = (hi + EPS - p) * inv;
                    t0 = t0.max(ta.min(tb));
                    t1 = t1.min(ta.max(tb));
                }
            }
            t0 <= t1
        };
        let o2 = [o[0], o[1]];
        for leaf in qp.bvh.leaves(hits_box) {
            let Some((co, handle)) = qp.colliders.get_unknown_gen(leaf) else {
                continue;
            };
            if !qp.filter.test(qp.bodies, handle, co) {
                continue;
            }
            let Some(prism) = Prism::of(co) else {
                continue;
            };
            let Some(x) = prism.crossing(o2, h) else {
                continue;
            };
            if x.t_in > max_t {
                continue;
            }
            let kind = SolidKind::from_user_data(co.user_data);
            let (label, colour) = match kind {
                Some(k) => (PixelLabel::of(k).to_u8(), colours(k)),
                None => (PixelLabel::Obstacle.to_u8(), UNKNOWN_COLOUR),
            };
            let k = lighting([x.normal[0] as f32, x.normal[1] as f32, 0.0]);
            spans.push(Span {
                t_in: x.t_in,
                t_out: x.t_out,
                z_lo: prism.z_lo,
                z_hi: prism.z_hi,
                label,
                colour,
                side_rgb: shade(colour, k, x.t_in as f32, self.max_range as f32),
            });
        }
        // Nearest first (insertion sort: a handful of spans, often nearly sorted).
        for i in 1..spans.len() {
            let mut j = i;
            while j > 0 && spans[j - 1].t_in > spans[j].t_in {
                spans.swap(j - 1, j);
                j -= 1;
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

    #[allow(clippy::needless_range_loop)]
    fn column(
        &self,
        qp: &QueryPipeline<'_>,
        colours: &impl Fn(SolidKind) -> Rgb,
        o: [f64; 3],
        h: [f64; 2],
        u: usize,
        s: &mut Scratch,
        out: &mut CameraFrame,
    ) {
        self.gather(qp, colours, o, h, &mut s.spans);
        let hgt = self.height;
        let cz = o[2];
        s.depth.clear();
        s.depth.extend_from_slice(&self.floor_depth);
        s.src.clear();
        s.src.extend(
            self.floor_depth
                .iter()
                .map(|t| if t.is_finite() { FLOOR } else { NONE }),
        );
        let mut far = s.depth.iter().copied().fold(0.0, f64::max);
        for (i, sp) in s.spans.iter().enumerate() {
            if sp.t_in >= far {
                break;
            }
            let (v0, v1) = self.rows_of(sp, cz);
            for v in v0..v1 {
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
                if t <= sp.t_out && t < s.depth[v] && t <= self.max_range {
                    s.depth[v] = t;
                    s.src[v] = (i as u16) << 1 | cap;
                }
            }
            far = s.depth.iter().copied().fold(0.0, f64::max);
        }
        let w = self.width;
        let up = lighting([0.0, 0.0, 1.0]);
        let down = lighting([0.0, 0.0, -1.0]);
        for v in 0..hgt {
            let idx = v * w + u;
            let (depth, rgb, label) = match s.src[v] {
                NONE => (0.0, [0, 0, 0], PixelLabel::Nothing.to_u8()),
                FLOOR => (
                    self.floor_depth[v] as f32,
                    self.floor_rgb[v],
                    PixelLabel::Floor.to_u8(),
                ),
                code => {
                    let sp = &s.spans[(code >> 1) as usize];
                    if code & CAP == 0 {
                        (sp.t_in as f32, sp.side_rgb, sp.label)
                    } else {
                        let d = s.depth[v] as f32;
                        let k = if self.rows[v] < 0.0 { up } else { down };
                        (d, shade(sp.colour, k, d, self.max_range as f32), sp.label)
                    }
                }
            };
            out.depth[idx] = depth;
            out.rgb[idx * 3..idx * 3 + 3].copy_from_slice(&rgb);
            out.label[idx] = label;
        }
    }
}
