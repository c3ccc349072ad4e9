//! Local checks on the cost grid for route-following controllers: where a velocity command
//! held for a while takes the robot (diff-drive arcs), and how close that comes to the static
//! world. The scripted follower vets its pure-pursuit action with them and the DWA baseline
//! scores its velocity window with them.

use super::costmap::CostGrid;
use crate::components::Pose2;
use crate::diff_drive::integrate_arc;
use crate::geometry::Vec2;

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
