//! # shopfloor
//!
//! A headless, data-oriented framework for simulating, training and evaluating autonomous
//! mobile robots on an industrial floor. This crate re-exports the workspace's crates:
//!
//! - [`core`]: ECS vocabulary, schedule, plugins, scenarios, physics, mission, the [`Env`] API;
//! - [`report`]: tables, plots and statistics.
//!
//! ```
//! let scenario = shopfloor::core::scenario::Scenario::bundled("factory").unwrap();
//! let mut env = shopfloor::default_plugins().build(scenario).unwrap();
//! env.reset(Some(0));
//! assert!(env.step(0).is_ok());
//! ```

pub use shopfloor_core as core;
pub use shopfloor_core::{Env, Plugin, PluginSet, SimBuilder, SimSystems};
pub use shopfloor_report as report;

/// The standard plugins: everything `shopfloor run` builds worlds from.
pub fn default_plugins() -> PluginSet {
    shopfloor_cli::standard_plugins()
}
