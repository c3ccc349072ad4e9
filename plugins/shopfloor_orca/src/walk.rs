//! Where an `orca` person wants to go: random free-space goals reached along planned paths
//! (the walker kit's [`follow_waypoints`], as `random_walk` and `social_force` walk), giving the
//! preferred velocity ORCA starts from: the leg's speed toward the next waypoint, slowing to
//! arrive at the last one instead of overshooting it, and zero while standing.

use shopfloor_core::components::Pose2;
use shopfloor_core::geometry::Vec2;
use shopfloor_core::people::kit::{FollowContext, Heading, WaypointProgress, follow_waypoints};
use shopfloor_core::people::{Person, PersonRng, Walk};

/// Per-person progress toward the next waypoint, beside the core's [`Walk`] (the walker
/// kit's).
pub type OrcaWalker = WaypointProgress;

/// The person-owned state one planning step updates.
pub struct WalkState<'a> {
    /// The person's stream.
    pub rng: &'a mut PersonRng,
    /// Path, leg speed, pause.
    pub walk: &'a mut Walk,
    /// Progress.
    pub walker: &'a mut OrcaWalker,
}

/// One planning step: the preferred velocity (zero while standing).
pub fn preferred_velocity(
    ctx: &FollowContext,
    person: &Person,
    pose: &Pose2,
    state: WalkState,
) -> Vec2 {
    let WalkState { rng, walk, walker } = state;
    let pos = pose.position();
    match follow_waypoints(ctx, person, pos, rng, walk, walker) {
        Heading::Stand => Vec2::zeros(),
        Heading::Toward { next, last } => {
            let d = next - pos;
            let dist = d.norm();
            if dist < 1e-9 {
                return Vec2::zeros();
            }
            // Arrive at the last waypoint instead of overshooting it.
            let speed = if last {
                walk.speed.min(dist / ctx.dt)
            } else {
                walk.speed
            };
            d * (speed / dist)
        }
    }
}
