//! Route-guided navigation, layered the way AMR stacks are (Nav2's planner server on an
//! inflated costmap, a controller that follows the route among people): the inflated cost
//! grid of the static world ([`costmap`]), A* over it ([`search`]), routes through the due
//! gate's opening in its forward direction and on through the gates after it ([`route`]), a
//! tracker that follows a robot along its route and replans it when the robot strays or is held
//! up ([`tracker`]), and the [`NavigationPlugin`] that keeps a route on the robot for the
//! route observation fields `RouteAhead` and `RouteProgress` ([`fields`]) and for route
//! progress rewards. The scripted follower, and the ORCA and DWA baselines of `shopfloor_crowd`,
//! follow the same routes (planned from the true pose: they are privileged references).
//!
//! ```
//! use shopfloor_core::navigation::Navigator;
//! use shopfloor_core::prelude::*;
//!
//! let scenario = Scenario::bundled("factory").unwrap();
//! let map = FloorMap::from_scenario(&scenario);
//! let nav = Navigator::new(&map, &scenario).unwrap();
//! let leg = nav.plan_leg(0, map.gates[0].mid - map.gates[0].forward * 3.0).unwrap();
//! assert_eq!(*leg.last().unwrap(), nav.passages()[0].exit);
//! ```

pub mod costmap;
pub mod fields;
mod fixed_layer;
pub mod local;
mod plugin;
pub mod route;
pub mod search;
mod state;
pub mod tracker;

pub use costmap::{CostGrid, Inflation};
pub use fields::{LOOKAHEADS, ROUTE_AHEAD, ROUTE_FIELDS, ROUTE_PROGRESS};
pub use fixed_layer::forget_fixed_layers;
pub use plugin::{NavigationPlugin, follows_route, needs_route};
pub use route::{Passage, PassageError, Route, RouteRules};
pub use state::{NavigationSystems, RobotRoute, WorldNavigator};
pub use tracker::{Navigator, RouteTracker};

/// A sentence for a gate that routes cannot pass, naming the gate.
pub fn describe_passage_error(e: &PassageError) -> String {
    match *e {
        PassageError::Narrow { gate } => format!(
            "gates[{gate}]: the opening's midpoint is within the route's lethal radius \
             (robot.footprint_radius + navigation.route.safety_margin) of a post or solid"
        ),
        PassageError::Blocked { gate, before: true } => format!(
            "gates[{gate}]: a solid stands too close before the opening: the robot needs a \
             straight run of half navigation.route.approach_m into it that ends with room to \
             turn (robot.footprint_radius + navigation.route.safety_margin + its turning circle \
             clear of every solid)"
        ),
        PassageError::Blocked {
            gate,
            before: false,
        } => format!(
            "gates[{gate}]: a solid stands too close after the opening: the robot needs a \
             straight run of half navigation.route.exit_m out of it that ends with room to turn \
             (robot.footprint_radius + navigation.route.safety_margin + its turning circle clear \
             of every solid)"
        ),
    }
}
