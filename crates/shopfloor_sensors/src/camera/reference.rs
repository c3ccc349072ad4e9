//! The per-pixel reference renderer: one 3-D rapier ray cast per pixel (`cast_ray_and_get_normal`)
//! plus the floor plane. Slow and obviously right; the tests and the camera bench compare the
//! column renderer against it.
//!
//! parry casts rays on cylinders with GJK, whose time of impact can be off by up to 3e-4
//! relative (about a millimetre at 3 m) where the ray grazes the surface. Hits on cylinders are
//! therefore polished by bisection on rapier's exact point-in-shape test along the same ray, and
//! their shading normal is taken from the polished point; a reported hit on a cylinder the ray
//! never enters (GJK's tolerance at a rim) is skipped and the ray cast again without it.

use rapier3d::parry::query::PointQuery;
use rapier3d::prelude::*;
use shopfloor_core::components::Pose2;
use shopfloor_core::floor_map::SolidKind;
use shopfloor_core::physics::Physics;
use shopfloor_core::scenario::Rgb;

use super::CameraFrame;
use super::UNKNOWN_COLOUR;
use super::column::ColumnCamera;
use super::label::PixelLabel;
use super::shading::{lighting, shade};

/// Renders the view of `camera` from a robot at `pose` by casting one ray per pixel.
pub fn render_reference(
    camera: &ColumnCamera,
    physics: &Physics,
    colours: &impl Fn(SolidKind) -> Rgb,
    pose: Pose2,
    out: &mut CameraFrame,
) {
    let (w, h) = (camera.width(), camera.height());
    out.resize(w as u32, h as u32);
    let (o, _, _) = camera.frame(pose);
    let max_range = camera.max_range();
    let origin = Vector::new(o[0] as f32, o[1] as f32, o[2] as f32);
    for v in 0..h {
        for u in 0..w {
            let d = camera.pixel_direction(pose, u, v);
            let ray = Ray::new(origin, Vector::new(d[0] as f32, d[1] as f32, d[2] as f32));
            let floor_t = if d[2] < 0.0 {
                o[2] / -d[2]
            } else {
                f64::INFINITY
            };
            let hit = cast(physics, &ray, max_range as f32);
            let obj_t = hit.map_or(f64::INFINITY, |(_, i)| i.time_of_impact as f64);
            let idx = v * w + u;
            let (depth, rgb, label) = if obj_t.min(floor_t) > max_range {
                (0.0, [0, 0, 0], PixelLabel::Nothing.to_u8())
            } else if floor_t < obj_t {
                let k = lighting([0.0, 0.0, 1.0]);
                let t = floor_t as f32;
                (
                    t,
                    shade(camera.floor_colour(), k, t, max_range as f32),
                    PixelLabel::Floor.to_u8(),
                )
            } else {
                let (handle, inter) = hit.expect("a finite hit time comes from a hit");
                let kind = physics
                    .world
                    .colliders
                    .get(handle)
                    .and_then(|c| SolidKind::from_user_data(c.user_data));
                let (label, colour) = match kind {
                    Some(k) => (PixelLabel::of(k).to_u8(), colours(k)),
                    None => (PixelLabel::Obstacle.to_u8(), UNKNOWN_COLOUR),
                };
                let n = inter.normal;
                let normal = if n.z.abs() > 0.5 {
                    [0.0, 0.0, n.z.signum()]
                } else {
                    let l = (n.x * n.x + n.y * n.y).sqrt();
                    [n.x / l, n.y / l, 0.0]
                };
                let t = obj_t as f32;
                (
                    t,
                    shade(colour, lighting(normal), t, max_range as f32),
                    label,
                )
            };
            out.depth[idx] = depth;
            out.rgb[idx * 3..idx * 3 + 3].copy_from_slice(&rgb);
            out.label[idx] = label;
        }
    }
}

/// The first hit of `ray` within `max_toi`, robot excluded, cylinder hits polished.
pub(crate) fn cast(
    physics: &Physics,
    ray: &Ray,
    max_toi: f32,
) -> Option<(ColliderHandle, RayIntersection)> {
    let mut skipped: Vec<ColliderHandle> = Vec::new();
    loop {
        let skip = |h: ColliderHandle, _: &Collider| !skipped.contains(&h);
        let filter = QueryFilter::default()
            .exclude_collider(physics.robot)
            .predicate(&skip);
        let qp = physics.world.query_pipeline_with_filter(filter);
        let (handle, inter) = qp.cast_ray_and_get_normal(ray, max_toi, true)?;
        let Some(collider) = physics.world.colliders.get(handle) else {
            return Some((handle, inter));
        };
        match polish(collider, ray, inter) {
            Some(inter) => return Some((handle, inter)),
            None if skipped.len() < 8 => skipped.push(handle),
            None => return Some((handle, inter)),
        }
    }
}

/// Refines a hit on a cylinder to its exact boundary along the ray; `None` when the ray does
/// not enter the cylinder near the reported hit.
fn polish(collider: &Collider, ray: &Ray, mut inter: RayIntersection) -> Option<RayIntersection> {
    let Some(cyl) = collider.shape().as_cylinder() else {
        return Some(inter);
    };
    let pose = collider.position();
    let inside = |t: f32| cyl.contains_point(pose, ray.point_at(t));
    let toi = inter.time_of_impact;
    // Half a millimetre in ray parameter units.
    let step = 5e-4 / ray.dir.length();
    let mut lo = (toi - 20.0 * step).max(0.0);
    if inside(lo) {
        return Some(inter);
    }
    // GJK can stop short by a few centimetres on a cap seen at a shallow angle.
    let steps = (0.1f32.max(0.02 * toi * ray.dir.length()) / 5e-4) as u32;
    let mut hi = toi;
    let mut k = 0;
    while !inside(hi) {
        k += 1;
        if k > steps {
            return None;
        }
        hi = toi + k as f32 * step;
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if inside(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    inter.time_of_impact = hi;
    // Side or cap, from where the polished point lies on the cylinder.
    let local = pose.inverse_transform_point(ray.point_at(hi));
    let radial = (local.x * local.x + local.z * local.z).sqrt();
    let to_cap = cyl.half_height - local.y.abs();
    let to_side = cyl.radius - radial;
    inter.normal = if to_cap < to_side {
        Vector::new(0.0, 0.0, if local.y > 0.0 { 1.0 } else { -1.0 })
    } else {
        let p = ray.point_at(hi);
        let c = pose.translation;
        let (dx, dy) = (p.x - c.x, p.y - c.y);
        let l = (dx * dx + dy * dy).sqrt().max(1e-12);
        Vector::new(dx / l, dy / l, 0.0)
    };
    Some(inter)
}
