//! The ECS state of route-guided navigation: the world's navigator, the robot's route and the
//! system set where the route is followed. Read by the observation fields and the mission,
//! written by the [`NavigationPlugin`](super::NavigationPlugin).

use std::sync::Arc;

use bevy_ecs::prelude::*;

use super::tracker::{Navigator, RouteTracker};

/// The navigator of the world being simulated.
#[derive(Debug, Clone, Resource)]
pub struct WorldNavigator(pub Arc<Navigator>);

/// The robot's route and its place along it.
#[derive(Debug, Clone, Default, Component)]
pub struct RobotRoute {
    /// The tracker; `None` until the episode's first observation plans the route.
    pub tracker: Option<RouteTracker>,
}

/// Where the route is followed in the `Perceive` phases: after the assembler's readings (the
/// pose it reads), before the observation fields.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NavigationSystems {
    /// [`RobotRoute`] is planned or followed.
    Route,
}
