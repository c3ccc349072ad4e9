//! Values that parse, lie in range, and still cannot be realised: crossing gates, a camera
//! inside the robot's body, spawn rectangles off the floor, a physics step so long that bodies
//! jump through posts, wheels outside the robot's footprint, workers with nowhere to stand.

use crate::floor_map::FloorMap;
use crate::geometry::segment_crossing;
use crate::people::{SPAWN_GAP, work_spot};
use crate::scenario::{Scenario, Start};

use super::{Checker, distance_off_floor};

/// Two gates' openings (the segments between their post centres) must not cross: passing one
/// would cross the other's line.
pub(super) fn gates_apart(c: &mut Checker, map: &FloorMap) {
    for (j, b) in map.gates.iter().enumerate() {
        for (i, a) in map.gates[..j].iter().enumerate() {
            if let Some((t, _)) = segment_crossing(a.left, a.right, b.left, b.right) {
                let p = a.left + (a.right - a.left) * t;
                c.push(
                    format!("gates[{j}].posts"),
                    format!(
                        "the opening crosses that of gates[{i}] at ({:.3}, {:.3}): a robot \
                         passing one gate would cross the other's line",
                        p.x, p.y
                    ),
                );
            }
        }
    }
}

/// Spawn rectangles (people's and the robot's) lie on the floor; the message says how far out.
pub(super) fn regions_on_floor(c: &mut Checker, s: &Scenario) {
    let mut corners: Vec<(String, (f64, f64))> = Vec::new();
    for (i, r) in s.people.spawn_regions.iter().enumerate() {
        corners.push((format!("people.spawn_regions[{i}].min"), r.min));
        corners.push((format!("people.spawn_regions[{i}].max"), r.max));
    }
    if let Start::Region { min, max, .. } = &s.robot.start {
        corners.push(("robot.start.min".into(), *min));
        corners.push(("robot.start.max".into(), *max));
    }
    for (field, p) in corners {
        let off = distance_off_floor(s, p);
        if off > 1e-9 {
            c.push(
                field,
                format!(
                    "({}, {}) lies {off:.3} m outside the floor {}; spawn regions must lie on it",
                    p.0,
                    p.1,
                    super::describe_floor(s)
                ),
            );
        }
    }
}

/// The camera cannot sit inside the robot's body, below its top and within its footprint: a
/// real camera there sees the inside of the hull. (The renderer ignores the robot's own body
/// by design, so such a camera would silently see through it.) On top of the body, on a mast,
/// or at or beyond the hull's side is fine.
pub(super) fn camera_outside_body(c: &mut Checker, s: &Scenario) {
    let cam = &s.sensors.camera;
    let r = &s.robot;
    let (f, l, u) = cam.mount;
    let off_axis = f.hypot(l);
    if cam.enabled && off_axis < r.footprint_radius && u < r.height {
        c.push(
            "sensors.camera.mount",
            format!(
                "({f}, {l}, {u}) lies inside the robot's body (a cylinder of \
                 robot.footprint_radius = {} m and robot.height = {} m): mount the camera at a \
                 height of at least {} m, or at least {} m from the centre",
                r.footprint_radius, r.height, r.height, r.footprint_radius
            ),
        );
    }
}

/// The wheels stand within the footprint: half the axle is at most the footprint radius.
pub(super) fn wheels_inside_footprint(c: &mut Checker, s: &Scenario) {
    let r = &s.robot;
    if r.axle_length / 2.0 > r.footprint_radius {
        c.push(
            "robot.axle_length",
            format!(
                "{} m puts the wheels outside the collision footprint (robot.footprint_radius = \
                 {} m): at most {} m",
                r.axle_length,
                r.footprint_radius,
                2.0 * r.footprint_radius
            ),
        );
    }
}

/// No body moves farther than its own radius in one physics sub-step, or it could pass through
/// a post or thin wall between two contact checks.
pub(super) fn physics_step_short(c: &mut Checker, s: &Scenario) {
    let t = &s.timing;
    let dt = t.control_period / f64::from(t.physics_substeps);
    if !(dt.is_finite() && dt > 0.0) {
        return; // `reward_and_timing` reports the timing.
    }
    let mut need = |who: &str, speed: f64, radius: f64| {
        let jump = speed * dt;
        // NaN or non-positive numbers are reported by the range checks.
        if radius > 0.0 && jump > radius {
            let min = (speed * t.control_period / radius).ceil();
            c.push(
                "timing.physics_substeps",
                format!(
                    "{} sub-steps of a {} s control period move {who} at {speed} m/s by {jump:.3} \
                     m per sub-step, more than its radius {radius} m, so it could pass through \
                     posts and thin walls: use at least {min} sub-steps",
                    t.physics_substeps, t.control_period
                ),
            );
        }
    };
    need("the robot", s.robot.max_speed, s.robot.footprint_radius);
    if s.people.total() > 0 {
        need("a person", s.people.top_speed(), s.people.radius);
    }
}

/// `worker` people stand beside each station's left post ([`work_spot`]): some spot there must
/// be free, or they would walk to a place inside a solid or off the floor.
pub(super) fn work_spots_free(c: &mut Checker, s: &Scenario, map: &FloorMap) {
    let p = &s.people;
    if p.count == 0 || p.model != "worker" {
        return;
    }
    for (i, g) in map.gates.iter().enumerate() {
        let spot = work_spot(map, i, p.radius, 0.0);
        if !map.is_free(spot, p.radius + SPAWN_GAP / 2.0) {
            // `work_spot` searches out to 1.9 m beyond its first ring.
            let reach = g.post_radius + p.radius + 0.35 + 1.9;
            c.push(
                format!("gates[{i}].posts.0"),
                format!(
                    "people.model `worker` needs a free spot beside the left post (outside the \
                     opening, within {reach:.2} m of it) for a person of people.radius = {} m, \
                     but walls, obstacles or the floor's edge cover all of it",
                    p.radius
                ),
            );
        }
    }
}
