//! Where an `orca` person wants to go: random free-space goals reached along planned paths
//! (as `random_walk` and `social_force` do), giving the preferred velocity ORCA starts from.
//! A person counts down a pause; gives up a goal after `replan_after_s` without 0.1 m of
//! progress toward its next waypoint; passes a waypoint within `waypoint_radius` or as soon as
//! the one after is in sight; pauses at the goal for a time from `people.pause_s`; and without
//! a goal draws one from its own stream and plans a path to it on the [`PeopleGrid`].

use bevy_ecs::prelude::Component;
use shopfloor_core::components::Pose2;
use shopfloor_core::floor_map::FloorMap;
use shopfloor_core::geometry::Vec2;
use shopfloor_core::people::{PeopleGrid, Person, PersonRng, Walk, arrival_pause, plan_next_leg};
use shopfloor_core::scenario::PeopleConfig;

use crate::params::OrcaModelParams;

/// Progress needed to count as not stuck, metres.
const PROGRESS_STEP: f64 = 0.1;
/// Extra clearance over the body radius that planned paths keep, metres (as `random_walk`).
const PLAN_MARGIN: f64 = 0.05;
/// Cost-free clearance beyond the margin that the planner prefers, metres (as `random_walk`).
const PLAN_COMFORT: f64 = 0.3;

/// Per-person progress toward the next waypoint, beside the core's [`Walk`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Component)]
pub struct OrcaWalker {
    /// The waypoint progress is measured toward.
    pub target: Option<Vec2>,
    /// Closest distance to `target` so far, metres.
    pub best: f64,
    /// Seconds since the distance to `target` last shrank by 0.1 m.
    pub since_progress: f64,
}

/// What one planning step reads.
pub struct WalkContext<'a> {
    /// Model parameters.
    pub params: &'a OrcaModelParams,
    /// The scenario's people section.
    pub cfg: &'a PeopleConfig,
    /// The floor.
    pub map: &'a FloorMap,
    /// The planning grid.
    pub grid: &'a PeopleGrid,
    /// Control period, seconds.
    pub dt: f64,
}

/// The person-owned state one planning step updates.
pub struct WalkState<'a> {
    /// The person's stream.
    pub rng: &'a mut PersonRng,
    /// Path, leg speed, pause.
    pub walk: &'a mut Walk,
    /// Progress.
    pub walker: &'a mut OrcaWalker,
}

/// Tracks progress toward the next waypoint; clears the path after `replan_after_s` stuck.
fn track_progress(ctx: &WalkContext, pos: Vec2, walk: &mut Walk, w: &mut OrcaWalker) {
    let Some(&next) = walk.path.first() else {
        return;
    };
    let d = (next - pos).norm();
    if w.target != Some(next) {
        *w = OrcaWalker {
            target: Some(next),
            best: d,
            since_progress: 0.0,
        };
    } else if d < w.best - PROGRESS_STEP {
        w.best = d;
        w.since_progress = 0.0;
    } else {
        w.since_progress += ctx.dt;
        if w.since_progress >= ctx.params.replan_after_s {
            walk.path.clear();
            *w = OrcaWalker::default();
        }
    }
}

/// One planning step: the preferred velocity (zero while standing).
pub fn preferred_velocity(
    ctx: &WalkContext,
    person: &Person,
    pose: &Pose2,
    state: WalkState,
) -> Vec2 {
    let WalkState { rng, walk, walker } = state;
    let pos = pose.position();
    if walk.pause_left > 0.0 {
        walk.pause_left -= ctx.dt;
        return Vec2::zeros();
    }
    track_progress(ctx, pos, walk, walker);
    let clearance = person.radius + PLAN_MARGIN;
    let had_path = !walk.path.is_empty();
    while let Some(&next) = walk.path.first() {
        let reached = (next - pos).norm() < ctx.params.waypoint_radius;
        let skip = walk.path.len() >= 2 && ctx.grid.0.segment_free(pos, walk.path[1], clearance);
        if reached || skip {
            walk.path.remove(0);
        } else {
            break;
        }
    }
    if had_path && walk.path.is_empty() {
        let reach = ctx.params.waypoint_radius;
        walk.pause_left = arrival_pause(ctx.cfg, pos, reach, &mut rng.0, walk);
        *walker = OrcaWalker::default();
        return Vec2::zeros();
    }
    if walk.path.is_empty() {
        let (cfg, map, grid) = (ctx.cfg, ctx.map, ctx.grid);
        plan_next_leg(
            cfg,
            map,
            grid,
            pos,
            clearance,
            PLAN_COMFORT,
            &mut rng.0,
            walk,
        );
    }
    match walk.path.first() {
        Some(&next) => {
            let d = next - pos;
            let dist = d.norm();
            if dist < 1e-9 {
                return Vec2::zeros();
            }
            // Arrive at the last waypoint instead of overshooting it.
            let speed = if walk.path.len() == 1 {
                walk.speed.min(dist / ctx.dt)
            } else {
                walk.speed
            };
            d * (speed / dist)
        }
        None => Vec2::zeros(),
    }
}
