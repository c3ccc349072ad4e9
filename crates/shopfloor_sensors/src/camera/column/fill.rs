//! Step 3 of the column renderer: every pixel of a column from the spans along its ray,
//! nearest first.

use super::{CameraFrame, ColumnCamera, FillScratch, Span};
use crate::camera::shading::shade;

impl ColumnCamera {
    /// About the row whose ray has `slope` (any row where the slope is not finite).
    #[inline]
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
    pub(super) fn fill(
        &self,
        u: usize,
        cz: f64,
        spans: &[Span],
        s: &mut FillScratch,
        out: &mut CameraFrame,
    ) {
        if spans.is_empty() {
            return;
        }
        let order = &mut s.order;
        sort_nearest_first(order, spans);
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
        for sp in order.iter().map(|&i| &spans[i as usize]) {
            let reach_before = reach;
            let over_all = |v: usize| self.rows[v] >= 0.0 && cz + self.rows[v] * sp.t_in > z_top;
            reach = first_not(
                over_all,
                self.row_at((z_top - cz) / sp.t_in),
                reach,
                self.height,
            );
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
            let wrote = self.draw_span(u, cz, sp, depth, out);
            changed |= wrote;
            drawn |= wrote;
        }
    }

    /// Draws span `sp` into column `u` (camera height `cz`) wherever it is nearer than what
    /// `depth` holds: its top and bottom faces, then its side. Returns whether a pixel changed.
    #[inline]
    fn draw_span(
        &self,
        u: usize,
        cz: f64,
        sp: &Span,
        depth: &mut [f64],
        out: &mut CameraFrame,
    ) -> bool {
        let (v0, v1) = self.rows_of(sp, cz);
        // The height where row v's ray reaches the side, `cz + s_v t_in`, never rises
        // with v, so the rows above the side (over its top), on it, and below it (under
        // its bottom) are three runs, found with the very comparisons a pixel test makes.
        let above = |v: usize| cz + self.rows[v] * sp.t_in > sp.z_hi;
        let on = |v: usize| cz + self.rows[v] * sp.t_in >= sp.z_lo;
        let a = first_not(above, self.row_at((sp.z_hi - cz) / sp.t_in), v0, v1);
        let b = first_not(on, self.row_at((sp.z_lo - cz) / sp.t_in), a, v1);
        let mut wrote = false;
        for v in v0..a {
            if depth[v] > sp.t_in && self.rows[v] < 0.0 {
                wrote |= self.cap((u, v), cz, sp, (sp.z_hi, self.light_up), depth, out);
            }
        }
        for v in b..v1 {
            if depth[v] > sp.t_in && self.rows[v] > 0.0 {
                wrote |= self.cap((u, v), cz, sp, (sp.z_lo, self.light_down), depth, out);
            }
        }
        let side = self.draw_side(u, sp, (a, b), depth, out);
        wrote | side
    }

    /// The face hit of pixel `(u, v)` on span `sp`'s top or bottom face at height `z`, lit
    /// by `k`, seen from camera height `cz`. Returns whether it was taken.
    #[inline]
    fn cap(
        &self,
        (u, v): (usize, usize),
        cz: f64,
        sp: &Span,
        (z, k): (f64, f32),
        depth: &mut [f64],
        out: &mut CameraFrame,
    ) -> bool {
        // A face hit at `t` is taken when it lies within the prism's extent and range,
        // and nearer than what the pixel holds; a top face is seen from above only.
        let w = self.width;
        let max_range = self.max_range as f32;
        let t = (z - cz) / self.rows[v];
        if t <= sp.t_out && t < depth[v] && t <= self.max_range {
            depth[v] = t;
            let rgb = shade(sp.colour, k, t as f32, max_range);
            out.put(v * w + u, t as f32, rgb, sp.label);
            true
        } else {
            false
        }
    }

    /// The side hits of span `sp` in column `u`, rows `a..b` (those whose rays meet the side
    /// at `t_in`), where nearer than what `depth` holds. Returns whether any was taken.
    #[inline]
    fn draw_side(
        &self,
        u: usize,
        sp: &Span,
        (a, b): (usize, usize),
        depth: &mut [f64],
        out: &mut CameraFrame,
    ) -> bool {
        let w = self.width;
        let max_range = self.max_range as f32;
        let mut wrote = false;
        if a < b && sp.t_in <= sp.t_out && sp.t_in <= self.max_range {
            let rgb = shade(sp.colour, sp.side_light, sp.t_in as f32, max_range);
            let t32 = sp.t_in as f32;
            for (v, d) in (a..b).zip(&mut depth[a..b]) {
                if *d > sp.t_in {
                    wrote = true;
                    *d = sp.t_in;
                    out.put(v * w + u, t32, rgb, sp.label);
                }
            }
        }
        wrote
    }
}

/// Sorts the indices of `spans` into `order`, nearest first by `t_in`.
fn sort_nearest_first(order: &mut Vec<u32>, spans: &[Span]) {
    // Nearest first, ties in the order the spans came (a stable insertion sort of their
    // indices: a handful of spans, and moving indices costs less than moving spans).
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
#[inline]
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
