//! Local checks on the cost grid for route-following controllers: where a velocity command
//! held for a while takes the robot (diff-drive arcs), and how close that comes to the static
//! world, and the vetting of an action that the scripted follower applies to its pure-pursuit
//! choice and the route shield to any policy's ([`vet_action`]). The DWA baseline scores its
//! velocity window with them.

use super::costmap::CostGrid;
use crate::components::Pose2;
use crate::diff_drive::integrate_arc;
use crate::geometry::Vec2;
use crate::scenario::Scenario;

/// The poses a command `(v, w)` held from `pose` reaches every `dt` seconds, `steps` of them.
pub fn rollout(pose: Pose2, v: f64, w: f64, dt: f64, steps: usize) -> Vec<Pose2> {
    let mut out = Vec::with_capacity(steps);
    let mut p = pose;
    for _ in 0..steps {
        p = integrate_arc(p, v, w, dt);
        out.push(p);
    }
    out
}

/// A lower bound of the clearance at `p`: the clearance at its cell's centre less half a cell
/// diagonal (0 off the grid).
pub fn clearance_bound(grid: &CostGrid, p: Vec2) -> f64 {
    grid.cell(p).map_or(0.0, |c| {
        (grid.clearance(c) - grid.resolution() * std::f64::consts::FRAC_1_SQRT_2).max(0.0)
    })
}

/// The least [`clearance_bound`] over a rollout's positions (infinite for none).
pub fn least_clearance(grid: &CostGrid, poses: &[Pose2]) -> f64 {
    poses
        .iter()
        .map(|p| clearance_bound(grid, p.position()))
        .fold(f64::INFINITY, f64::min)
}

/// The least clearance (a [`clearance_bound`]) over the poses that `action` of the scenario's
/// table reaches from `pose`, held for `check_horizon` seconds, or for a turn the time it takes
/// to face the direction `err` radians off the heading (the other way round: the rest of the
/// circle), at most a half turn: a U-turn is vetted all the way round.
pub fn action_clearance(
    grid: &CostGrid,
    scenario: &Scenario,
    pose: Pose2,
    err: f64,
    action: usize,
    check_horizon: f64,
) -> f64 {
    let forward = steering_actions(scenario).0;
    let a = &scenario.actions[action];
    let dt = scenario.timing.control_period;
    let horizon = if action == forward || a.w.abs() < 1e-9 {
        check_horizon
    } else {
        let angle = if (a.w > 0.0) == (err > 0.0) {
            err.abs()
        } else {
            std::f64::consts::TAU - err.abs()
        };
        (angle.min(std::f64::consts::PI) / a.w.abs()).max(check_horizon)
    };
    let steps = (horizon / dt).ceil().max(1.0) as usize;
    least_clearance(grid, &rollout(pose, a.v, a.w, dt, steps))
}

/// `wanted` when [`action_clearance`] keeps the footprint of radius `r` clear of every solid;
/// otherwise the first clear one of the turn toward the direction `err` radians off the
/// heading, forward and the other turn (the one that keeps farthest from solids when none is
/// clear).
pub fn vet_action(
    grid: &CostGrid,
    scenario: &Scenario,
    pose: Pose2,
    err: f64,
    wanted: usize,
    check_horizon: f64,
    r: f64,
) -> usize {
    let clear_of =
        |action: usize| action_clearance(grid, scenario, pose, err, action, check_horizon);
    if clear_of(wanted) >= r {
        return wanted;
    }
    let (forward, left, right) = steering_actions(scenario);
    let order = if err > 0.0 {
        [left, forward, right]
    } else {
        [right, forward, left]
    };
    order
        .into_iter()
        .find(|&a| clear_of(a) >= r)
        .unwrap_or_else(|| {
            order
                .into_iter()
                .max_by(|&a, &b| clear_of(a).total_cmp(&clear_of(b)))
                .unwrap_or(wanted)
        })
}

/// Indices of the forward, strongest-left and strongest-right actions of a table.
pub fn steering_actions(s: &Scenario) -> (usize, usize, usize) {
    let a = &s.actions;
    let by = |f: &dyn Fn(usize) -> f64| {
        (0..a.len())
            .max_by(|&i, &j| f(i).total_cmp(&f(j)).then(j.cmp(&i)))
            .unwrap_or(0)
    };
    let forward = by(&|i| a[i].v - 10.0 * a[i].w.abs());
    let left = by(&|i| a[i].w);
    let right = by(&|i| -a[i].w);
    (forward, left, right)
}
