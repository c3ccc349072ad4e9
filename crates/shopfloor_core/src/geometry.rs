//! Planar geometry of the floor: footprints of the world's vertical prisms and the queries that
//! validation, planning, spawning and plotting need (containment, distance, overlap, crossings).

use nalgebra::Vector2;

/// A point or vector on the floor, metres.
pub type Vec2 = Vector2<f64>;

/// Builds a [`Vec2`] from a tuple.
pub fn v2(p: (f64, f64)) -> Vec2 {
    Vec2::new(p.0, p.1)
}

/// Wraps an angle to `(-pi, pi]`.
pub fn wrap_angle(a: f64) -> f64 {
    let mut a = a % std::f64::consts::TAU;
    if a <= -std::f64::consts::PI {
        a += std::f64::consts::TAU;
    } else if a > std::f64::consts::PI {
        a -= std::f64::consts::TAU;
    }
    a
}

/// 2-D cross product (z of the 3-D cross).
pub fn cross(a: Vec2, b: Vec2) -> f64 {
    a.x * b.y - a.y * b.x
}

/// A [`Footprint`] whose rotation's sine and cosine are computed once
/// ([`Footprint::prepared`]); its distances are the footprint's, bit for bit.
#[derive(Debug, Clone, Copy)]
pub struct PreparedFootprint {
    shape: Footprint,
    sin_cos: (f64, f64),
}

impl PreparedFootprint {
    /// The footprint's centre.
    pub fn center(&self) -> Vec2 {
        match self.shape {
            Footprint::Circle { center, .. } | Footprint::Rect { center, .. } => center,
        }
    }

    /// Euclidean distance from `p` to the footprint; 0 inside.
    pub fn distance(&self, p: Vec2) -> f64 {
        match self.shape {
            Footprint::Circle { center, radius } => ((p - center).norm() - radius).max(0.0),
            Footprint::Rect { center, half, .. } => {
                let (s, c) = self.sin_cos;
                let l = Footprint::rotate_into(center, s, c, p);
                let dx = (l.x.abs() - half.x).max(0.0);
                let dy = (l.y.abs() - half.y).max(0.0);
                (dx * dx + dy * dy).sqrt()
            }
        }
    }
}

/// The footprint of a vertical prism standing on the floor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Footprint {
    /// A disc.
    Circle {
        /// Centre.
        center: Vec2,
        /// Radius.
        radius: f64,
    },
    /// An oriented rectangle.
    Rect {
        /// Centre.
        center: Vec2,
        /// Half extents along the rectangle's own axes.
        half: Vec2,
        /// Rotation about z, radians.
        yaw: f64,
    },
}

impl Footprint {
    /// The rectangle a wall occupies: centred on the segment, `thickness` wide, extended by
    /// half the thickness beyond each end so that walls meeting at a corner close it.
    pub fn wall(from: Vec2, to: Vec2, thickness: f64) -> Self {
        let d = to - from;
        let len = d.norm();
        Footprint::Rect {
            center: (from + to) * 0.5,
            half: Vec2::new(len * 0.5 + thickness * 0.5, thickness * 0.5),
            yaw: d.y.atan2(d.x),
        }
    }

    /// Centre of the footprint.
    pub fn center(&self) -> Vec2 {
        match *self {
            Footprint::Circle { center, .. } | Footprint::Rect { center, .. } => center,
        }
    }

    /// Point in the rectangle's local frame.
    fn to_local(center: Vec2, yaw: f64, p: Vec2) -> Vec2 {
        let (s, c) = yaw.sin_cos();
        Self::rotate_into(center, s, c, p)
    }

    fn rotate_into(center: Vec2, s: f64, c: f64, p: Vec2) -> Vec2 {
        let d = p - center;
        Vec2::new(c * d.x + s * d.y, -s * d.x + c * d.y)
    }

    /// Euclidean distance from `p` to the footprint; 0 inside.
    pub fn distance(&self, p: Vec2) -> f64 {
        self.prepared().distance(p)
    }

    /// The radius of the smallest disc about the centre that holds the footprint.
    pub fn bounding_radius(&self) -> f64 {
        match *self {
            Footprint::Circle { radius, .. } => radius,
            Footprint::Rect { half, .. } => half.norm(),
        }
    }

    /// The footprint with its rotation worked out once, for many distance queries (rasters).
    pub fn prepared(&self) -> PreparedFootprint {
        PreparedFootprint {
            shape: *self,
            sin_cos: match *self {
                // Exactly what `sin_cos` gives for 0 (a distance reads the sine only through
                // `abs`, so -0 is alike), without the call: most solids are not turned.
                Footprint::Rect { yaw: 0.0, .. } => (0.0, 1.0),
                Footprint::Rect { yaw, .. } => yaw.sin_cos(),
                Footprint::Circle { .. } => (0.0, 1.0),
            },
        }
    }

    /// Signed distance: negative inside (depth of penetration), positive outside.
    pub fn signed_distance(&self, p: Vec2) -> f64 {
        match *self {
            Footprint::Circle { center, radius } => (p - center).norm() - radius,
            Footprint::Rect { center, half, yaw } => {
                let l = Self::to_local(center, yaw, p);
                let dx = l.x.abs() - half.x;
                let dy = l.y.abs() - half.y;
                if dx <= 0.0 && dy <= 0.0 {
                    dx.max(dy)
                } else {
                    let ox = dx.max(0.0);
                    let oy = dy.max(0.0);
                    (ox * ox + oy * oy).sqrt()
                }
            }
        }
    }

    /// The point of the footprint nearest to `p` (`p` itself when inside).
    pub fn closest_point(&self, p: Vec2) -> Vec2 {
        match *self {
            Footprint::Circle { center, radius } => {
                let d = p - center;
                let n = d.norm();
                if n <= radius {
                    p
                } else {
                    center + d * (radius / n)
                }
            }
            Footprint::Rect { center, half, yaw } => {
                let l = Self::to_local(center, yaw, p);
                let q = Vec2::new(l.x.clamp(-half.x, half.x), l.y.clamp(-half.y, half.y));
                let (s, c) = yaw.sin_cos();
                center + Vec2::new(c * q.x - s * q.y, s * q.x + c * q.y)
            }
        }
    }

    /// Whether the point lies inside (or on) the footprint.
    pub fn contains(&self, p: Vec2) -> bool {
        self.signed_distance(p) <= 0.0
    }

    /// Whether a disc of radius `r` at `c` overlaps the footprint.
    pub fn overlaps_circle(&self, c: Vec2, r: f64) -> bool {
        // Far outside the footprint's bounding circle (with a margin far above rounding), no
        // rotation is worked out.
        let (center, reach) = match *self {
            Footprint::Circle { center, radius } => (center, radius),
            Footprint::Rect { center, half, .. } => (center, half.norm()),
        };
        let far = (reach + r) * (1.0 + 1e-9) + 1e-9;
        if (c - center).norm_squared() > far * far {
            return false;
        }
        self.distance(c) < r
    }

    /// Axis-aligned bounds `(min, max)`.
    pub fn aabb(&self) -> (Vec2, Vec2) {
        match *self {
            Footprint::Circle { center, radius } => (
                center - Vec2::new(radius, radius),
                center + Vec2::new(radius, radius),
            ),
            Footprint::Rect { center, half, yaw } => {
                let (s, c) = yaw.sin_cos();
                let ex = (c * half.x).abs() + (s * half.y).abs();
                let ey = (s * half.x).abs() + (c * half.y).abs();
                (center - Vec2::new(ex, ey), center + Vec2::new(ex, ey))
            }
        }
    }

    /// The outline as a closed polygon (circles with `segments` vertices), for plots.
    pub fn outline(&self, segments: usize) -> Vec<Vec2> {
        match *self {
            Footprint::Circle { center, radius } => (0..segments)
                .map(|i| {
                    let a = i as f64 / segments as f64 * std::f64::consts::TAU;
                    center + Vec2::new(a.cos(), a.sin()) * radius
                })
                .collect(),
            Footprint::Rect { center, half, yaw } => {
                let (s, c) = yaw.sin_cos();
                [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                    .iter()
                    .map(|&(sx, sy)| {
                        let l = Vec2::new(sx * half.x, sy * half.y);
                        center + Vec2::new(c * l.x - s * l.y, s * l.x + c * l.y)
                    })
                    .collect()
            }
        }
    }
}

/// Where segment `p0 -> p1` crosses segment `a -> b`: `(t, u)` with `t` the fraction along
/// `p0 -> p1` and `u` along `a -> b`, both in `[0, 1]`; `None` when they do not cross or are
/// parallel.
pub fn segment_crossing(p0: Vec2, p1: Vec2, a: Vec2, b: Vec2) -> Option<(f64, f64)> {
    let r = p1 - p0;
    let s = b - a;
    let denom = cross(r, s);
    if denom.abs() < 1e-15 {
        return None;
    }
    let q = a - p0;
    let t = cross(q, s) / denom;
    let u = cross(q, r) / denom;
    if (0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&u) {
        Some((t, u))
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rect_distance_and_contains() {
        let r = Footprint::Rect {
            center: Vec2::new(1.0, 1.0),
            half: Vec2::new(1.0, 0.5),
            yaw: std::f64::consts::FRAC_PI_2,
        };
        // Rotated 90 degrees: extends 0.5 along x and 1.0 along y.
        assert!(r.contains(Vec2::new(1.4, 1.9)));
        assert!(!r.contains(Vec2::new(1.6, 1.0)));
        assert!((r.distance(Vec2::new(2.5, 1.0)) - 1.0).abs() < 1e-12);
        assert!((r.signed_distance(Vec2::new(1.0, 1.0)) + 0.5).abs() < 1e-12);
        let (lo, hi) = r.aabb();
        assert!((lo - Vec2::new(0.5, 0.0)).norm() < 1e-12);
        assert!((hi - Vec2::new(1.5, 2.0)).norm() < 1e-12);
    }

    #[test]
    fn wall_closes_corners() {
        let w = Footprint::wall(Vec2::new(0.0, 0.0), Vec2::new(4.0, 0.0), 0.2);
        assert!(w.contains(Vec2::new(-0.09, 0.09)));
        assert!(!w.contains(Vec2::new(-0.11, 0.0)));
    }

    #[test]
    fn crossing() {
        let c = segment_crossing(
            Vec2::new(0.0, -1.0),
            Vec2::new(0.0, 1.0),
            Vec2::new(-1.0, 0.0),
            Vec2::new(3.0, 0.0),
        )
        .unwrap();
        assert!((c.0 - 0.5).abs() < 1e-12 && (c.1 - 0.25).abs() < 1e-12);
        assert!(
            segment_crossing(
                Vec2::new(0.0, 0.5),
                Vec2::new(0.0, 1.0),
                Vec2::new(-1.0, 0.0),
                Vec2::new(1.0, 0.0)
            )
            .is_none()
        );
    }

    #[test]
    fn wrap() {
        assert!((wrap_angle(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-12);
    }
}
