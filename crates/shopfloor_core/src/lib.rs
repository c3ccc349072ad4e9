//! # shopfloor_core
//!
//! The foundation of shopfloor: the ECS vocabulary, the tick schedule ([`SimSystems`]), the
//! [`Plugin`] trait and [`SimBuilder`], scenario files ([`scenario`]) and ROS maps as static
//! worlds ([`ros_map`]), the rapier3d physics
//! bridge ([`physics`]), differential-drive kinematics ([`diff_drive`]), the mission and reward
//! ([`mission`]), people ([`people`]) and the safety and social metrics around them
//! ([`social`]) and the navigation metric suite ([`nav_metrics`]), seeded random streams ([`rng`]), typed spaces
//! ([`spaces`]), the Gymnasium-style [`Env`] and its checker ([`checker`]), and the baseline
//! policies ([`policy`]: random, scripted, goal-seeking; the crowd-navigation baselines and the
//! ORCA solver are in `shopfloor_crowd`).
//!
//! ```
//! use shopfloor_core::prelude::*;
//!
//! let scenario = Scenario::bundled("factory").unwrap();
//! let mut sim = SimBuilder::new(scenario);
//! sim.add_plugin(TruthObservationPlugin);
//! let mut env = sim.build().unwrap();
//! let (_obs, info) = env.reset(Some(7));
//! assert_eq!(info.gates_total, 4);
//! let step = env.step(0).unwrap();
//! assert!(!step.truncated);
//! ```

pub mod checker;
pub mod components;
mod core_plugin;
pub mod diff_drive;
pub mod env;
pub mod episode;
pub mod floor_map;
pub mod geometry;
pub mod io;
pub mod lockstep;
pub mod mission;
pub mod nav_metrics;
pub mod navigation;
pub mod neighbour_grid;
pub mod observation;
pub mod people;
pub mod perception;
pub mod person_look;
pub mod physics;
pub mod planning;
pub mod policy;
pub mod rng;
pub mod ron_file;
pub mod ros_map;
pub mod scenario;
pub mod schedule;
pub mod sections;
pub mod social;
pub mod spaces;

pub use core_plugin::{CorePlugin, sample_start};
pub use env::{Env, EnvError, Info, PersonTruth, Step, Truth, WorldRebuilds};
pub use observation::{Observation, ObservationLayout, TruthObservationPlugin};
pub use schedule::{
    PeopleSystems, Plugin, PluginSet, ResetSystems, SafetySystems, SimBuilder, SimSystems,
};

/// The shopfloor version, recorded in replay keys and checkpoints.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// Re-exports of bevy_ecs and rapier3d, so plugins use the same versions.
pub mod external {
    pub use bevy_ecs;
    pub use rapier3d;
}

/// The common imports for users and plugin authors.
pub mod prelude {
    pub use crate::components::*;
    pub use crate::env::{Env, EnvError, Info, Step, Truth};
    pub use crate::floor_map::{FloorMap, SolidKind};
    pub use crate::mission::{MissionState, Outcome};
    pub use crate::observation::{Observation, ObservationLayout, TruthObservationPlugin};
    pub use crate::policy::{Policy, PolicyContext, RandomPolicy, ScriptedPolicy};
    pub use crate::rng::RngStreams;
    pub use crate::scenario::{PluginSection, Scenario};
    pub use crate::schedule::{
        Plugin, PluginSet, ResetSystems, SafetySystems, SimBuilder, SimSystems,
    };
    pub use crate::sections::ScenarioSection;
    pub use crate::spaces::{Space, Value};
}
