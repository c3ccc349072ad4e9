//! # shopfloor_crowd
//!
//! Crowd navigation on top of `shopfloor_core`'s public API, as an outside crate would build it:
//!
//! - [`orca`]: Optimal Reciprocal Collision Avoidance (RVO2's algorithm), a pure solver
//!   ([`orca::OrcaSolver`]: agents and static obstacles in, velocities out) that the `orca`
//!   pedestrian model (plugin `shopfloor_orca`) and the `orca` robot policy
//!   ([`OrcaPolicy`]) share;
//! - [`social_force`]: the `social_force` robot policy ([`SocialForcePolicy`]), the scripted
//!   route driven as a social-force particle among the people;
//! - [`dwa`]: the `dwa` baseline ([`DwaPolicy`]), a Nav2-style stack: the scripted follower's
//!   global route and a dynamic-window local planner with DWB's critics.
//!
//! Each reads people from ground truth or, with `perceived()`, from the robot's lidar tracker
//! ([`orca::PeopleSource`]); `shopfloor_eval` names them `orca`, `social_force`, `dwa` and
//! their `:perceived` forms.
//!
//! ```
//! use shopfloor_core::policy::Policy;
//! use shopfloor_crowd::{DwaPolicy, OrcaPolicy, SocialForcePolicy};
//!
//! assert_eq!(OrcaPolicy::default().perceived().name(), "orca:perceived");
//! assert_eq!(DwaPolicy::default().name(), "dwa");
//! assert_eq!(SocialForcePolicy::default().name(), "social_force");
//! ```

pub mod dwa;
pub mod orca;
pub mod social_force;
#[cfg(test)]
mod test_support;

pub use dwa::DwaPolicy;
pub use orca::OrcaPolicy;
pub use social_force::SocialForcePolicy;
