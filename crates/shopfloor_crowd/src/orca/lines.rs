//! The ORCA half-planes of one agent (van den Berg et al. 2011, sections 4 and 5.1; RVO2's
//! `Agent::computeNewVelocity`): for another agent, the half-plane of velocities that leaves
//! the velocity obstacle for `time_horizon` seconds, with the agent taking half the avoidance
//! when the other reciprocates and all of it when the other does not; for a static obstacle
//! (polygon edge or disc), the same for `time_horizon_obst` with full responsibility.

use super::lp::Line;
use super::obstacles::{Near, Obstacles, Vertex};
use shopfloor_core::geometry::{Vec2, cross};

/// The agent whose half-planes are built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Me {
    /// Position.
    pub position: Vec2,
    /// Current velocity.
    pub velocity: Vec2,
    /// Body radius.
    pub radius: f64,
}

fn unit_or(v: Vec2, fallback: Vec2) -> Vec2 {
    v.try_normalize(1e-12).unwrap_or(fallback)
}

/// The half-plane for a neighbour at `position` with `velocity` and `radius`;
/// `responsibility` is the agent's share of the avoidance (0.5 reciprocal, 1 when the other
/// does not avoid). `dt` is the time step used once the bodies already overlap.
pub fn agent_line(
    me: &Me,
    position: Vec2,
    velocity: Vec2,
    radius: f64,
    responsibility: f64,
    time_horizon: f64,
    dt: f64,
) -> Line {
    let rel_pos = position - me.position;
    let rel_vel = me.velocity - velocity;
    let dist_sq = rel_pos.norm_squared();
    let r = me.radius + radius;
    let r_sq = r * r;
    let (direction, u);
    if dist_sq > r_sq {
        let inv_tau = 1.0 / time_horizon;
        // From the cut-off circle's centre to the relative velocity.
        let w = rel_vel - rel_pos * inv_tau;
        let w_len_sq = w.norm_squared();
        let dot1 = w.dot(&rel_pos);
        if dot1 < 0.0 && dot1 * dot1 > r_sq * w_len_sq {
            // Nearest boundary point is on the cut-off circle.
            let w_len = w_len_sq.sqrt();
            let unit_w = w / w_len;
            direction = Vec2::new(unit_w.y, -unit_w.x);
            u = unit_w * (r * inv_tau - w_len);
        } else {
            // On a leg of the cone.
            let leg = (dist_sq - r_sq).sqrt();
            direction = if cross(rel_pos, w) > 0.0 {
                Vec2::new(
                    rel_pos.x * leg - rel_pos.y * r,
                    rel_pos.x * r + rel_pos.y * leg,
                ) / dist_sq
            } else {
                -Vec2::new(
                    rel_pos.x * leg + rel_pos.y * r,
                    -rel_pos.x * r + rel_pos.y * leg,
                ) / dist_sq
            };
            u = direction * rel_vel.dot(&direction) - rel_vel;
        }
    } else {
        // Already overlapping: get apart within one time step.
        let inv_dt = 1.0 / dt;
        let w = rel_vel - rel_pos * inv_dt;
        let w_len = w.norm();
        let unit_w = unit_or(w, unit_or(-rel_pos, Vec2::new(1.0, 0.0)));
        direction = Vec2::new(unit_w.y, -unit_w.x);
        u = unit_w * (r * inv_dt - w_len);
    }
    Line {
        point: me.velocity + u * responsibility,
        direction,
    }
}

/// Appends the half-planes of the static obstacles `near` (nearest first) to `lines`,
/// skipping edges already covered by earlier half-planes, as RVO2 does.
pub fn obstacle_lines(
    me: &Me,
    obstacles: &Obstacles,
    near: &[(f64, Near)],
    time_horizon_obst: f64,
    dt: f64,
    lines: &mut Vec<Line>,
) {
    for &(_, n) in near {
        match n {
            Near::Edge(i) => edge_line(me, obstacles, i, time_horizon_obst, lines),
            Near::Disc(i) => {
                let d = obstacles.discs[i];
                let rel = d.center - me.position;
                if rel.norm() <= me.radius + d.radius {
                    // Inside: only velocities leading away from the centre.
                    lines.push(Line {
                        point: Vec2::zeros(),
                        direction: unit_or(Vec2::new(-rel.y, rel.x), Vec2::new(1.0, 0.0)),
                    });
                } else {
                    lines.push(agent_line(
                        me,
                        d.center,
                        Vec2::zeros(),
                        d.radius,
                        1.0,
                        time_horizon_obst,
                        dt,
                    ));
                }
            }
        }
    }
}

/// Left and right leg directions of the cone from the agent to a vertex at `rel` (relative
/// position), for radius `r`.
fn legs(rel: Vec2, r: f64) -> (Vec2, Vec2) {
    let dist_sq = rel.norm_squared();
    let leg = (dist_sq - r * r).max(0.0).sqrt();
    let left = Vec2::new(rel.x * leg - rel.y * r, rel.x * r + rel.y * leg) / dist_sq;
    let right = Vec2::new(rel.x * leg + rel.y * r, -rel.x * r + rel.y * leg) / dist_sq;
    (left, right)
}

/// The legs of an edge's velocity obstacle when the agent does not touch it: both from one
/// vertex when the edge is seen obliquely, along the edge at a concave vertex. Returns the
/// vertices the legs start from and the left and right leg directions, or `None` when a
/// concave vertex hides the edge.
fn edge_legs(
    obstacles: &Obstacles,
    o1: usize,
    o2: usize,
    (rel1, rel2): (Vec2, Vec2),
    (s, dist_sq_line): (f64, f64),
    radius: f64,
) -> Option<(usize, usize, Vec2, Vec2)> {
    let verts = &obstacles.vertices;
    let r_sq = radius * radius;
    if s < 0.0 && dist_sq_line <= r_sq {
        if !verts[o1].convex {
            return None;
        }
        let (l, r) = legs(rel1, radius);
        return Some((o1, o1, l, r));
    }
    if s > 1.0 && dist_sq_line <= r_sq {
        if !verts[o2].convex {
            return None;
        }
        let (l, r) = legs(rel2, radius);
        return Some((o2, o2, l, r));
    }
    let left = if verts[o1].convex {
        legs(rel1, radius).0
    } else {
        -verts[o1].unit_dir
    };
    let right = if verts[o2].convex {
        legs(rel2, radius).1
    } else {
        verts[o1].unit_dir
    };
    Some((o1, o2, left, right))
}

/// The half-plane of the edge from vertex `first` (RVO2's obstacle branch, case by case).
fn edge_line(me: &Me, obstacles: &Obstacles, first: usize, tau: f64, lines: &mut Vec<Line>) {
    let verts = &obstacles.vertices;
    let inv_tau = 1.0 / tau;
    let radius = me.radius;
    let o1 = first;
    let o2 = verts[first].next;
    let rel1 = verts[o1].point - me.position;
    let rel2 = verts[o2].point - me.position;
    // Already covered by an earlier obstacle half-plane?
    if covered_by_earlier(lines, (rel1, rel2), inv_tau, radius) {
        return;
    }
    let edge = verts[o2].point - verts[o1].point;
    let s = (-rel1).dot(&edge) / edge.norm_squared();
    let dist_sq_line = (-rel1 - edge * s).norm_squared();
    // Collisions with a vertex or the edge.
    if push_collision_line(
        verts,
        (o1, o2),
        (rel1, rel2),
        (s, dist_sq_line),
        radius,
        lines,
    ) {
        return;
    }
    let Some((o1, o2, left_leg, right_leg)) =
        edge_legs(obstacles, o1, o2, (rel1, rel2), (s, dist_sq_line), radius)
    else {
        return;
    };
    let (left, right) = foreign_legs(verts, (o1, o2), left_leg, right_leg);
    if let Some(line) = cutoff_or_leg_line(me, verts, (o1, o2), left, right, inv_tau) {
        lines.push(line);
    }
}

/// Whether an earlier obstacle half-plane in `lines` already covers both ends of the edge,
/// at `rel1` and `rel2` relative to the agent.
#[inline]
fn covered_by_earlier(
    lines: &[Line],
    (rel1, rel2): (Vec2, Vec2),
    inv_tau: f64,
    radius: f64,
) -> bool {
    lines.iter().any(|l| {
        cross(rel1 * inv_tau - l.point, l.direction) - inv_tau * radius >= -1e-9
            && cross(rel2 * inv_tau - l.point, l.direction) - inv_tau * radius >= -1e-9
    })
}

/// The half-plane through the origin that only allows velocities leading away from a point
/// at `rel` relative to the agent.
#[inline]
fn through_origin(rel: Vec2) -> Line {
    Line {
        point: Vec2::zeros(),
        direction: unit_or(Vec2::new(-rel.y, rel.x), Vec2::new(1.0, 0.0)),
    }
}

/// When the agent already touches vertex `o1`, vertex `o2` or the edge between them, pushes
/// the half-plane for that collision (if any) and returns `true`; otherwise `false`.
#[inline]
fn push_collision_line(
    verts: &[Vertex],
    (o1, o2): (usize, usize),
    (rel1, rel2): (Vec2, Vec2),
    (s, dist_sq_line): (f64, f64),
    radius: f64,
    lines: &mut Vec<Line>,
) -> bool {
    let dist_sq1 = rel1.norm_squared();
    let dist_sq2 = rel2.norm_squared();
    let r_sq = radius * radius;
    if s < 0.0 && dist_sq1 <= r_sq {
        if verts[o1].convex {
            lines.push(through_origin(rel1));
        }
        return true;
    }
    if s > 1.0 && dist_sq2 <= r_sq {
        if verts[o2].convex && cross(rel2, verts[o2].unit_dir) >= 0.0 {
            lines.push(through_origin(rel2));
        }
        return true;
    }
    if (0.0..1.0).contains(&s) && dist_sq_line <= r_sq {
        lines.push(Line {
            point: Vec2::zeros(),
            direction: -verts[o1].unit_dir,
        });
        return true;
    }
    false
}

/// The left and right legs from vertices `o1` and `o2`, each with whether it was replaced
/// by the neighbouring edge.
#[inline]
fn foreign_legs(
    verts: &[Vertex],
    (o1, o2): (usize, usize),
    mut left_leg: Vec2,
    mut right_leg: Vec2,
) -> ((Vec2, bool), (Vec2, bool)) {
    // A leg pointing into the neighbouring edge is replaced by that edge (a "foreign" leg,
    // which adds no constraint when the velocity projects onto it).
    let left_neighbour = verts[o1].prev;
    let mut left_foreign = false;
    let mut right_foreign = false;
    if verts[o1].convex && cross(left_leg, -verts[left_neighbour].unit_dir) >= 0.0 {
        left_leg = -verts[left_neighbour].unit_dir;
        left_foreign = true;
    }
    if verts[o2].convex && cross(right_leg, verts[o2].unit_dir) <= 0.0 {
        right_leg = verts[o2].unit_dir;
        right_foreign = true;
    }
    ((left_leg, left_foreign), (right_leg, right_foreign))
}

/// The half-plane tangent to the cut-off circle at `centre` (radius `radius * inv_tau`),
/// on the side of the velocity `v`.
#[inline]
fn on_circle(v: Vec2, centre: Vec2, radius: f64, inv_tau: f64) -> Line {
    let w = unit_or(v - centre, Vec2::new(1.0, 0.0));
    Line {
        point: centre + w * (radius * inv_tau),
        direction: Vec2::new(w.y, -w.x),
    }
}

/// The half-plane along `direction` through `from`, shifted left by `radius * inv_tau`.
#[inline]
fn shifted(from: Vec2, direction: Vec2, radius: f64, inv_tau: f64) -> Line {
    Line {
        point: from + Vec2::new(-direction.y, direction.x) * (radius * inv_tau),
        direction,
    }
}

/// The half-plane of the part of the edge's velocity obstacle nearest the agent's velocity:
/// a cut-off circle at a vertex, the cut-off segment, or a leg (none for a foreign leg).
/// `left` and `right` are the legs from vertices `o1` and `o2` with their foreign flags.
#[inline]
fn cutoff_or_leg_line(
    me: &Me,
    verts: &[Vertex],
    (o1, o2): (usize, usize),
    (left_leg, left_foreign): (Vec2, bool),
    (right_leg, right_foreign): (Vec2, bool),
    inv_tau: f64,
) -> Option<Line> {
    let radius = me.radius;
    let left_cutoff = (verts[o1].point - me.position) * inv_tau;
    let right_cutoff = (verts[o2].point - me.position) * inv_tau;
    let cutoff_vec = right_cutoff - left_cutoff;
    let same = o1 == o2;
    let v = me.velocity;
    let t = if same {
        0.5
    } else {
        (v - left_cutoff).dot(&cutoff_vec) / cutoff_vec.norm_squared()
    };
    let t_left = (v - left_cutoff).dot(&left_leg);
    let t_right = (v - right_cutoff).dot(&right_leg);
    if (t < 0.0 && t_left < 0.0) || (same && t_left < 0.0 && t_right < 0.0) {
        return Some(on_circle(v, left_cutoff, radius, inv_tau));
    }
    if t > 1.0 && t_right < 0.0 {
        return Some(on_circle(v, right_cutoff, radius, inv_tau));
    }
    let inf = f64::INFINITY;
    let d_cutoff = if !(0.0..=1.0).contains(&t) || same {
        inf
    } else {
        (v - (left_cutoff + cutoff_vec * t)).norm_squared()
    };
    let d_left = if t_left < 0.0 {
        inf
    } else {
        (v - (left_cutoff + left_leg * t_left)).norm_squared()
    };
    let d_right = if t_right < 0.0 {
        inf
    } else {
        (v - (right_cutoff + right_leg * t_right)).norm_squared()
    };
    if d_cutoff <= d_left && d_cutoff <= d_right {
        Some(shifted(left_cutoff, -verts[o1].unit_dir, radius, inv_tau))
    } else if d_left <= d_right {
        (!left_foreign).then(|| shifted(left_cutoff, left_leg, radius, inv_tau))
    } else {
        (!right_foreign).then(|| shifted(right_cutoff, -right_leg, radius, inv_tau))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn head_on_agents_get_mirrored_half_planes() {
        let a = Me {
            position: Vec2::new(0.0, 0.0),
            velocity: Vec2::new(1.0, 0.0),
            radius: 0.3,
        };
        let b = Me {
            position: Vec2::new(3.0, 0.01),
            velocity: Vec2::new(-1.0, 0.0),
            radius: 0.3,
        };
        let la = agent_line(&a, b.position, b.velocity, b.radius, 0.5, 5.0, 0.1);
        let lb = agent_line(&b, a.position, a.velocity, a.radius, 0.5, 5.0, 0.1);
        // Both current velocities are forbidden, and the two lines are point-symmetric.
        assert!(la.violation(a.velocity) > 0.0 && lb.violation(b.velocity) > 0.0);
        assert!((la.direction + lb.direction).norm() < 1e-9);
        // A velocity far to the side is allowed.
        assert!(
            la.violation(Vec2::new(0.0, 1.0)) <= 0.0 || la.violation(Vec2::new(0.0, -1.0)) <= 0.0
        );
    }

    #[test]
    fn a_wall_ahead_forbids_driving_into_it() {
        let mut o = Obstacles::new();
        // A wall across x = 2, from y = -5 to 5 (a thin box, counter-clockwise).
        o.add_polygon(&[
            Vec2::new(2.0, -5.0),
            Vec2::new(2.2, -5.0),
            Vec2::new(2.2, 5.0),
            Vec2::new(2.0, 5.0),
        ]);
        let me = Me {
            position: Vec2::zeros(),
            velocity: Vec2::new(1.0, 0.0),
            radius: 0.3,
        };
        let mut near = Vec::new();
        o.near(me.position, 10.0, &mut near);
        near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut lines = Vec::new();
        obstacle_lines(&me, &o, &near, 1.0, 0.1, &mut lines);
        assert!(!lines.is_empty());
        // Reaching the wall (1.7 m of gap) within 1 s is forbidden; sliding along it is not.
        let fast = Vec2::new(2.0, 0.0);
        assert!(lines.iter().any(|l| l.violation(fast) > 0.0));
        let along = Vec2::new(0.0, 1.0);
        assert!(lines.iter().all(|l| l.violation(along) <= 1e-12));
    }
}
