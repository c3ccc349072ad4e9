//! The linear programs of ORCA (van den Berg, Guy, Lin & Manocha 2011, section 5.2; RVO2's
//! `linearProgram1/2/3`): the velocity closest to a preferred one inside a disc of radius
//! `max_speed` and on the permitted side of every half-plane, found incrementally
//! (randomisation-free Seidel-style 2-D LP); when the half-planes leave nothing, the 3-D LP
//! finds the velocity that violates the agent half-planes least (the obstacle half-planes
//! stay hard constraints).

use shopfloor_core::geometry::{Vec2, cross};

/// Tolerance for parallel lines, as in RVO2.
const EPSILON: f64 = 1e-9;

/// A directed line bounding a half-plane of velocities: the permitted side is on its left
/// (a velocity `v` satisfies it when `cross(direction, point - v) <= 0`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line {
    /// A point on the line.
    pub point: Vec2,
    /// Unit direction.
    pub direction: Vec2,
}

impl Line {
    /// How far `v` lies on the forbidden side (positive: violated).
    pub fn violation(&self, v: Vec2) -> f64 {
        cross(self.direction, self.point - v)
    }
}

/// Optimises on line `line_no` subject to the lines before it and the speed disc; `None` when
/// they leave nothing of the line (RVO2's `linearProgram1`).
fn program1(
    lines: &[Line],
    line_no: usize,
    radius: f64,
    opt: Vec2,
    direction_opt: bool,
) -> Option<Vec2> {
    let line = lines[line_no];
    let dot = line.point.dot(&line.direction);
    let discriminant = dot * dot + radius * radius - line.point.norm_squared();
    if discriminant < 0.0 {
        // The speed disc misses the line entirely.
        return None;
    }
    let sqrt_d = discriminant.sqrt();
    let mut t_left = -dot - sqrt_d;
    let mut t_right = -dot + sqrt_d;
    for other in &lines[..line_no] {
        let denominator = cross(line.direction, other.direction);
        let numerator = cross(other.direction, line.point - other.point);
        if denominator.abs() <= EPSILON {
            // Parallel: either all of this line is permitted by the other, or none of it.
            if numerator < 0.0 {
                return None;
            }
            continue;
        }
        let t = numerator / denominator;
        if denominator >= 0.0 {
            t_right = t_right.min(t);
        } else {
            t_left = t_left.max(t);
        }
        if t_left > t_right {
            return None;
        }
    }
    let t = if direction_opt {
        if opt.dot(&line.direction) > 0.0 {
            t_right
        } else {
            t_left
        }
    } else {
        line.direction
            .dot(&(opt - line.point))
            .clamp(t_left, t_right)
    };
    Some(line.point + line.direction * t)
}

/// The permitted velocity closest to `opt` (or, with `direction_opt`, farthest along the unit
/// vector `opt`) within speed `radius`, written to `result`. Returns `lines.len()` on success,
/// else the index of the first line that could not be met (`result` then holds the optimum of
/// the lines before it). RVO2's `linearProgram2`.
pub fn program2(
    lines: &[Line],
    radius: f64,
    opt: Vec2,
    direction_opt: bool,
    result: &mut Vec2,
) -> usize {
    *result = if direction_opt {
        opt * radius
    } else if opt.norm_squared() > radius * radius {
        opt.normalize() * radius
    } else {
        opt
    };
    for (i, line) in lines.iter().enumerate() {
        if line.violation(*result) > 0.0 {
            match program1(lines, i, radius, opt, direction_opt) {
                Some(v) => *result = v,
                None => return i,
            }
        }
    }
    lines.len()
}

/// When [`program2`] failed at line `begin`: the velocity that minimises the largest
/// violation of the lines from `obstacle_lines` on, keeping the first `obstacle_lines` lines
/// (static obstacles) as hard constraints; `scratch` is reused between calls. RVO2's
/// `linearProgram3`.
pub fn program3(
    lines: &[Line],
    obstacle_lines: usize,
    begin: usize,
    radius: f64,
    result: &mut Vec2,
    scratch: &mut Vec<Line>,
) {
    let mut distance = 0.0;
    for i in begin..lines.len() {
        if lines[i].violation(*result) <= distance {
            continue;
        }
        // The result violates line i more than the worst so far: optimise on the lines
        // bisecting line i and each earlier agent line.
        scratch.clear();
        scratch.extend_from_slice(&lines[..obstacle_lines]);
        let li = lines[i];
        // When the failure is on an obstacle line itself (the obstacles alone leave no
        // velocity), there are no earlier agent lines: RVO2's loop over them is empty.
        for lj in lines.get(obstacle_lines..i).unwrap_or(&[]) {
            let determinant = cross(li.direction, lj.direction);
            let point = if determinant.abs() <= EPSILON {
                if li.direction.dot(&lj.direction) > 0.0 {
                    // Same direction: line j is implied.
                    continue;
                }
                (li.point + lj.point) * 0.5
            } else {
                li.point + li.direction * (cross(lj.direction, li.point - lj.point) / determinant)
            };
            let direction = (lj.direction - li.direction)
                .try_normalize(1e-300)
                .unwrap_or(lj.direction);
            scratch.push(Line { point, direction });
        }
        let before = *result;
        let towards = Vec2::new(-lines[i].direction.y, lines[i].direction.x);
        if program2(scratch, radius, towards, true, result) < scratch.len() {
            // Cannot happen in exact arithmetic (the previous result is feasible here);
            // keep it when rounding says otherwise, as RVO2 does.
            *result = before;
        }
        distance = lines[i].violation(*result);
    }
}

/// The full solve: [`program2`] from `preferred`, falling back to [`program3`].
pub fn solve(
    lines: &[Line],
    obstacle_lines: usize,
    max_speed: f64,
    preferred: Vec2,
    scratch: &mut Vec<Line>,
) -> Vec2 {
    let mut result = Vec2::zeros();
    let fail = program2(lines, max_speed, preferred, false, &mut result);
    if fail < lines.len() {
        program3(lines, obstacle_lines, fail, max_speed, &mut result, scratch);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(px: f64, py: f64, dx: f64, dy: f64) -> Line {
        Line {
            point: Vec2::new(px, py),
            direction: Vec2::new(dx, dy).normalize(),
        }
    }

    #[test]
    fn feasible_preference_is_returned_unchanged() {
        // Permitted: y >= 1 (the left of a line along +x is +y).
        let l = line(0.0, 1.0, 1.0, 0.0);
        assert!(l.violation(Vec2::new(0.0, 2.0)) < 0.0);
        let pref = Vec2::new(0.3, 1.5);
        let v = solve(&[l], 0, 2.0, pref, &mut Vec::new());
        assert_eq!(v, pref);
    }

    #[test]
    fn infeasible_preference_is_projected_on_the_line() {
        // Permitted: y >= 1; preferred (0.5, 0) projects to (0.5, 1).
        let l = line(0.0, 1.0, 1.0, 0.0);
        let v = solve(&[l], 0, 2.0, Vec2::new(0.5, 0.0), &mut Vec::new());
        assert!((v - Vec2::new(0.5, 1.0)).norm() < 1e-12, "{v}");
        // The speed limit clips the preference.
        let v = solve(&[], 0, 1.0, Vec2::new(3.0, 4.0), &mut Vec::new());
        assert!((v - Vec2::new(0.6, 0.8)).norm() < 1e-12);
    }

    #[test]
    fn contradictory_lines_fall_back_to_the_least_violation() {
        // y >= 1 and y <= -1 cannot both hold: the 3-D LP splits the difference (y = 0).
        let up = line(0.0, 1.0, 1.0, 0.0);
        let down = line(0.0, -1.0, -1.0, 0.0);
        let v = solve(&[up, down], 0, 2.0, Vec2::new(0.5, 0.0), &mut Vec::new());
        assert!(v.y.abs() < 1e-9, "{v}");
        assert!((up.violation(v) - down.violation(v)).abs() < 1e-9);
        // As an obstacle line, y >= 1 stays hard.
        let v = solve(&[up, down], 1, 2.0, Vec2::new(0.5, 0.0), &mut Vec::new());
        assert!(up.violation(v) <= 1e-9, "{v}");
    }

    #[test]
    fn contradictory_obstacle_lines_give_a_finite_velocity_not_a_panic() {
        // Both lines hard (a person squeezed between two obstacles): the fallback starts on an
        // obstacle line, with no agent line before it.
        let up = line(0.0, 1.0, 1.0, 0.0);
        let down = line(0.0, -1.0, -1.0, 0.0);
        let agent = line(0.0, 0.5, 0.0, 1.0);
        for lines in [vec![up, down], vec![up, down, agent]] {
            let v = solve(&lines, 2, 2.0, Vec2::new(0.5, 0.0), &mut Vec::new());
            assert!(
                v.x.is_finite() && v.y.is_finite() && v.norm() <= 2.0 + 1e-9,
                "{v}"
            );
        }
    }
}
