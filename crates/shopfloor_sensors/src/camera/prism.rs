//! The world's vertical prisms as the column camera sees them: an upright cylinder or a box
//! turned about z (read from a rapier collider), and where a horizontal ray enters and leaves
//! its footprint.

use rapier3d::prelude::*;
use shopfloor_core::person_look::{BodyPart, PartShape};

/// A footprint on the floor plane, in f64 world coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Footprint2 {
    /// A disc.
    Circle { c: [f64; 2], r: f64 },
    /// A rectangle with unit axes `ux`, `uy` and half extents `hx`, `hy`.
    Rect {
        c: [f64; 2],
        ux: [f64; 2],
        uy: [f64; 2],
        hx: f64,
        hy: f64,
    },
}

/// A vertical prism: footprint and height range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Prism {
    pub fp: Footprint2,
    pub z_lo: f64,
    pub z_hi: f64,
}

/// Where a horizontal ray `o + t h` is inside a footprint: `t_in <= t_out`, and the outward
/// horizontal normal at the entry (meaningless when the ray starts inside, `t_in == 0`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Crossing {
    pub t_in: f64,
    pub t_out: f64,
    pub normal: [f64; 2],
}

/// Cosine below which a collider's axis is not vertical enough to be a prism of this world.
const UPRIGHT: f32 = 0.9999;

impl Prism {
    /// The prism of one part of a human body.
    pub fn of_part(part: &BodyPart) -> Prism {
        let fp = match part.shape {
            PartShape::Disc { centre, radius } => Footprint2::Circle {
                c: [centre.x, centre.y],
                r: radius,
            },
            PartShape::Box {
                centre,
                forward,
                half_along,
                half_across,
            } => Footprint2::Rect {
                c: [centre.x, centre.y],
                ux: [forward.x, forward.y],
                uy: [-forward.y, forward.x],
                hx: half_along,
                hy: half_across,
            },
        };
        Prism {
            fp,
            z_lo: part.z.0,
            z_hi: part.z.1,
        }
    }

    /// The prism a collider is, when it is an upright cylinder or a cuboid turned about z.
    pub fn of(collider: &Collider) -> Option<Prism> {
        let pose = collider.position();
        let t = pose.translation;
        let rot = pose.rotation;
        let shape = collider.shape();
        if let Some(cyl) = shape.as_cylinder() {
            // parry's cylinders stand along their local y axis.
            let axis = rot * Vector::Y;
            if axis.z.abs() < UPRIGHT {
                return None;
            }
            let hh = cyl.half_height as f64;
            return Some(Prism {
                fp: Footprint2::Circle {
                    c: [t.x as f64, t.y as f64],
                    r: cyl.radius as f64,
                },
                z_lo: t.z as f64 - hh,
                z_hi: t.z as f64 + hh,
            });
        }
        if let Some(cub) = shape.as_cuboid() {
            let up = rot * Vector::Z;
            if up.z.abs() < UPRIGHT {
                return None;
            }
            let ax = rot * Vector::X;
            let ay = rot * Vector::Y;
            let he = cub.half_extents;
            let n = |v: Vector| {
                let l = ((v.x as f64).powi(2) + (v.y as f64).powi(2)).sqrt();
                [v.x as f64 / l, v.y as f64 / l]
            };
            return Some(Prism {
                fp: Footprint2::Rect {
                    c: [t.x as f64, t.y as f64],
                    ux: n(ax),
                    uy: n(ay),
                    hx: he.x as f64,
                    hy: he.y as f64,
                },
                z_lo: t.z as f64 - he.z as f64,
                z_hi: t.z as f64 + he.z as f64,
            });
        }
        None
    }

    /// The smallest disc about the footprint's centre that holds it: centre and radius.
    pub fn bounding_disc(&self) -> ([f64; 2], f64) {
        match self.fp {
            Footprint2::Circle { c, r } => (c, r),
            Footprint2::Rect { c, hx, hy, .. } => (c, (hx * hx + hy * hy).sqrt()),
        }
    }

    /// Where the horizontal ray `o + t h` (any `t >= 0`) crosses the footprint.
    #[cfg(test)]
    pub fn crossing(&self, o: [f64; 2], h: [f64; 2]) -> Option<Crossing> {
        self.seen_from(o).crossing(h)
    }

    /// The footprint as rays from `o` meet it: what does not depend on the ray's direction,
    /// computed once for all the columns a prism covers.
    pub fn seen_from(&self, o: [f64; 2]) -> FromOrigin {
        match self.fp {
            Footprint2::Circle { c, r } => {
                let d = [o[0] - c[0], o[1] - c[1]];
                FromOrigin::Circle {
                    d,
                    r,
                    cc: d[0] * d[0] + d[1] * d[1] - r * r,
                }
            }
            Footprint2::Rect { c, ux, uy, hx, hy } => {
                let d = [o[0] - c[0], o[1] - c[1]];
                let along = |u: [f64; 2]| d[0] * u[0] + d[1] * u[1];
                FromOrigin::Rect {
                    axes: [(ux, hx, along(ux)), (uy, hy, along(uy))],
                }
            }
        }
    }
}

/// A footprint relative to a ray origin (see [`Prism::seen_from`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum FromOrigin {
    /// A disc: origin minus centre, radius, and `|d|^2 - r^2`.
    Circle { d: [f64; 2], r: f64, cc: f64 },
    /// A rectangle: per axis, the unit axis, the half extent and the origin's offset along it.
    Rect { axes: [([f64; 2], f64, f64); 2] },
}

impl FromOrigin {
    /// Where the ray from the origin along `h` (any `t >= 0`) crosses the footprint.
    #[inline]
    pub fn crossing(&self, h: [f64; 2]) -> Option<Crossing> {
        match *self {
            FromOrigin::Circle { d, r, cc } => {
                let a = h[0] * h[0] + h[1] * h[1];
                let b = d[0] * h[0] + d[1] * h[1];
                let disc = b * b - a * cc;
                if disc < 0.0 {
                    return None;
                }
                let sq = disc.sqrt();
                let t1 = (-b + sq) / a;
                if t1 < 0.0 {
                    return None;
                }
                // The root nearer to the origin, in its numerically stable form.
                let t0 = if b > 0.0 {
                    cc / (-b - sq)
                } else {
                    (-b - sq) / a
                };
                let t_in = t0.max(0.0);
                let p = [d[0] + h[0] * t_in, d[1] + h[1] * t_in];
                Some(Crossing {
                    t_in,
                    t_out: t1,
                    normal: [p[0] / r, p[1] / r],
                })
            }
            FromOrigin::Rect { axes } => {
                let mut t_in = f64::NEG_INFINITY;
                let mut t_out = f64::INFINITY;
                let mut normal = [0.0, 0.0];
                for (u, e, p) in axes {
                    let v = h[0] * u[0] + h[1] * u[1];
                    if v.abs() < 1e-15 {
                        if p.abs() > e {
                            return None;
                        }
                        continue;
                    }
                    let ta = (-e - p) / v;
                    let tb = (e - p) / v;
                    let (lo, hi) = if ta < tb { (ta, tb) } else { (tb, ta) };
                    if lo > t_in {
                        t_in = lo;
                        let s = if v > 0.0 { -1.0 } else { 1.0 };
                        normal = [u[0] * s, u[1] * s];
                    }
                    t_out = t_out.min(hi);
                }
                if t_in > t_out || t_out < 0.0 {
                    return None;
                }
                Some(Crossing {
                    t_in: t_in.max(0.0),
                    t_out,
                    normal,
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_crossing() {
        let p = Prism {
            fp: Footprint2::Circle {
                c: [5.0, 0.0],
                r: 1.0,
            },
            z_lo: 0.0,
            z_hi: 1.0,
        };
        let x = p.crossing([0.0, 0.0], [1.0, 0.0]).unwrap();
        assert!((x.t_in - 4.0).abs() < 1e-12 && (x.t_out - 6.0).abs() < 1e-12);
        assert!((x.normal[0] + 1.0).abs() < 1e-12);
        assert!(p.crossing([0.0, 0.0], [-1.0, 0.0]).is_none());
        assert!(p.crossing([0.0, 2.0], [1.0, 0.0]).is_none());
    }

    #[test]
    fn rect_crossing() {
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let p = Prism {
            fp: Footprint2::Rect {
                c: [3.0, 0.0],
                ux: [s, s],
                uy: [-s, s],
                hx: s,
                hy: s,
            },
            z_lo: 0.0,
            z_hi: 1.0,
        };
        // A diamond with corners at x = 2 and x = 4 on the axis.
        let x = p.crossing([0.0, 0.0], [2.0, 0.0]).unwrap();
        assert!((x.t_in - 1.0).abs() < 1e-12 && (x.t_out - 2.0).abs() < 1e-12);
        let x = p.crossing([0.0, 0.5], [1.0, 0.0]).unwrap();
        assert!((x.t_in - 2.5).abs() < 1e-12);
        assert!((x.normal[0] + s).abs() < 1e-12 && (x.normal[1] - s).abs() < 1e-12);
    }
}
