//! Step 2 of the column renderer: each column's ray against the candidates that may cover
//! it, leaving out what a nearer wall hides.
//!
//! An *occluder* stands on the floor and is as tall as the tallest prism that may be in view
//! (`z_top`), with the camera no higher than its top. Once [`ColumnCamera::fill`] has drawn
//! the nearest occluder of a column, at depth `t`, every row that can still change holds `t`
//! or, below its side, the floor nearer than `t` (up to rounding, hence the margin), so `fill`
//! stops at the first prism entered beyond that. Those prisms are left out here: per column
//! once their crossing is known, and whole (before any crossing) when their nearest possible
//! depth is beyond the bound in every column they cover. Occluders are cast about nearest
//! first so that far ones are mostly skipped whole; the order changes only the work, not the
//! spans that remain, so the images are those of casting everything.

use shopfloor_core::components::Pose2;

use super::{Candidate, ColumnCamera, Scratch, Span};
use crate::camera::prism::Crossing;
use crate::camera::shading::lighting;

/// Bands of depth (over the camera's range) by which occluders are ordered.
pub(super) const BANDS: usize = 32;

/// Whether something whose nearest possible depth is `nearest` lies beyond a column's bound
/// `b`, with room for rounding.
#[inline]
pub(super) fn hidden(nearest: f64, b: f64) -> bool {
    nearest > b * (1.0 + 1e-9) + 1e-12
}

/// One frame's casting: the camera's rays from a pose, and what counts as an occluder.
pub(super) struct Caster<'a> {
    camera: &'a ColumnCamera,
    o: [f64; 2],
    fwd: [f64; 2],
    right: [f64; 2],
    z_top: f64,
    /// Occluders entered beyond this depth bound nothing (their floor rows may reach range).
    occluding_range: f64,
}

impl<'a> Caster<'a> {
    /// Casting from `pose` among prisms no taller than `z_top`; clears the columns' spans and
    /// bounds in `s`.
    pub fn new(camera: &'a ColumnCamera, pose: Pose2, z_top: f64, s: &mut Scratch) -> Self {
        let (o, fwd, right) = camera.frame(pose);
        s.columns.resize_with(camera.width, Vec::new);
        for col in &mut s.columns {
            col.clear();
        }
        s.hidden_beyond.clear();
        s.hidden_beyond.resize(camera.width, f64::INFINITY);
        s.fill.z_top = z_top;
        Self {
            camera,
            o: [o[0], o[1]],
            fwd,
            right,
            z_top,
            occluding_range: camera.max_range * (1.0 - 1e-6),
        }
    }

    /// Whether `c` hides what lies behind it in the columns it covers.
    #[inline]
    pub fn is_occluder(&self, c: &Candidate) -> bool {
        self.camera.mount.2 <= self.z_top && c.prism.z_lo <= 0.0 && c.prism.z_hi >= self.z_top
    }

    /// Whether a region whose nearest possible depth is `nearest` and that covers columns
    /// `u0..=u1` is hidden in all of them.
    #[inline]
    pub fn region_hidden(&self, nearest: f64, u0: usize, u1: usize, s: &Scratch) -> bool {
        s.hidden_beyond[u0..=u1].iter().all(|&b| hidden(nearest, b))
    }

    /// The horizontal direction of column `u`'s ray (forward component 1).
    #[inline]
    fn ray(&self, u: usize) -> [f64; 2] {
        let x = self.camera.cols[u];
        [
            self.fwd[0] + x * self.right[0],
            self.fwd[1] + x * self.right[1],
        ]
    }

    fn span(c: &Candidate, cross: Crossing) -> Span {
        Span {
            t_in: cross.t_in,
            t_out: cross.t_out,
            z_lo: c.prism.z_lo,
            z_hi: c.prism.z_hi,
            label: c.label,
            colour: c.colour,
            side_light: lighting([cross.normal[0] as f32, cross.normal[1] as f32, 0.0]),
            key: c.key,
        }
    }

    /// Casts occluder `c` in the columns where nearer occluders do not hide it, lowering
    /// their bounds.
    pub fn occlude(&self, c: &Candidate, s: &mut Scratch) {
        if self.region_hidden(c.nearest, c.u0, c.u1, s) {
            return;
        }
        let footprint = c.prism.seen_from(self.o);
        let bound = &mut s.hidden_beyond;
        for (u, b) in bound.iter_mut().enumerate().take(c.u1 + 1).skip(c.u0) {
            if hidden(c.nearest, *b) {
                continue;
            }
            let Some(cross) = footprint.crossing(self.ray(u)) else {
                continue;
            };
            if cross.t_in > self.camera.max_range || hidden(cross.t_in, *b) {
                continue;
            }
            if cross.t_in <= self.occluding_range {
                *b = b.min(cross.t_in);
            }
            s.columns[u].push(Self::span(c, cross));
        }
    }

    /// Casts the candidates that are not occluders where the occluders cast so far do not
    /// hide them, then drops the spans that nearer occluders hide. Call once, after every
    /// occluder.
    pub fn finish(&self, s: &mut Scratch) {
        for b in s.hidden_beyond.iter_mut() {
            *b = *b * (1.0 + 1e-9) + 1e-12;
        }
        let bound = &s.hidden_beyond;
        for c in &s.candidates {
            if self.is_occluder(c) || bound[c.u0..=c.u1].iter().all(|&b| c.nearest > b) {
                continue;
            }
            let footprint = c.prism.seen_from(self.o);
            for (u, &b) in bound.iter().enumerate().take(c.u1 + 1).skip(c.u0) {
                if c.nearest > b {
                    continue;
                }
                let Some(cross) = footprint.crossing(self.ray(u)) else {
                    continue;
                };
                if cross.t_in > self.camera.max_range || cross.t_in > b {
                    continue;
                }
                s.columns[u].push(Self::span(c, cross));
            }
        }
        for (col, &b) in s.columns.iter_mut().zip(bound.iter()) {
            col.retain(|sp| sp.t_in <= b);
        }
    }
}

impl ColumnCamera {
    /// Step 2 for candidates listed beforehand: occluders about nearest first (by bands of
    /// their centre's depth, a counting sort), then the rest.
    pub(super) fn cast(&self, pose: Pose2, s: &mut Scratch) {
        let z_top = s
            .candidates
            .iter()
            .map(|c| c.prism.z_hi)
            .fold(f64::NEG_INFINITY, f64::max);
        let caster = Caster::new(self, pose, z_top, s);
        let band_of = |c: &Candidate| band(c.centre, self.max_range);
        let mut starts = [0u32; BANDS + 1];
        for c in s.candidates.iter().filter(|c| caster.is_occluder(c)) {
            starts[band_of(c) + 1] += 1;
        }
        for b in 1..=BANDS {
            starts[b] += starts[b - 1];
        }
        let mut near_first = std::mem::take(&mut s.near_first);
        near_first.clear();
        near_first.resize(starts[BANDS] as usize, 0);
        for (k, c) in s.candidates.iter().enumerate() {
            if caster.is_occluder(c) {
                let slot = &mut starts[band_of(c)];
                near_first[*slot as usize] = k as u32;
                *slot += 1;
            }
        }
        for &k in &near_first {
            let c = s.candidates[k as usize];
            caster.occlude(&c, s);
        }
        s.near_first = near_first;
        caster.finish(s);
    }
}

/// The band of a depth, for ordering things about nearest first.
#[inline]
pub(super) fn band(depth: f64, max_range: f64) -> usize {
    ((depth / max_range * BANDS as f64).max(0.0) as usize).min(BANDS - 1)
}
