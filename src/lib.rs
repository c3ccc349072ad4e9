//! # shopfloor
//!
//! A headless, data-oriented framework for simulating, training and evaluating autonomous
//! mobile robots on an industrial floor. This crate re-exports the workspace's crates and
//! assembles the standard plugin set, the one place that depends on the plugins under
//! `plugins/` (crates never do):
//!
//! - [`core`]: ECS vocabulary, schedule, plugins, scenarios, physics, mission, the [`Env`] API;
//! - [`report`]: tables, plots and statistics;
//! - [`standard_plugins`]: what `shopfloor run` and the Python package build worlds from;
//! - [`cli_setup`]: that set and (with `--features rerun`) the rerun recorder, for the binary.
//!
//! ```
//! let scenario = shopfloor::core::scenario::Scenario::bundled("factory").unwrap();
//! let mut env = shopfloor::standard_plugins().build(scenario).unwrap();
//! env.reset(Some(0));
//! assert!(env.step(0).is_ok());
//! ```

#[cfg(feature = "rerun")]
mod rerun_recorder;

pub use shopfloor_core as core;
pub use shopfloor_core::{Env, Plugin, PluginSet, SimBuilder, SimSystems};
pub use shopfloor_crowd as crowd;
pub use shopfloor_report as report;

/// Sensors (GPS, IMU, encoders, camera, lidar, EKF, observation assembly), the safety rules
/// (the detector's brake, speed-and-separation monitoring, the evasive rule; each on only when
/// the scenario's `safety` section asks for it) and the social-force and ORCA pedestrians, on
/// top of the core (physics, mission, people).
pub fn standard_plugins() -> PluginSet {
    PluginSet::new()
        .with(shopfloor_sensors::SensorsPlugin)
        .with(shopfloor_safety::SafetyPlugin)
        .with(shopfloor_safety::SeparationPlugin)
        .with(shopfloor_safety::ShieldPlugin)
        .with(shopfloor_safety::PeopleTrackingPlugin)
        .with(shopfloor_safety::EvasionPlugin)
        .with(shopfloor_social_force::SocialForcePlugin::default())
        .with(shopfloor_orca::OrcaPlugin)
}

/// The standard plugins (the same as [`standard_plugins`]).
pub fn default_plugins() -> PluginSet {
    standard_plugins()
}

/// What the `shopfloor` binary hands the CLI: [`standard_plugins`], and the rerun recorder for
/// `shopfloor replay --record/--spawn` when built with `--features rerun`.
pub fn cli_setup() -> shopfloor_cli::Setup {
    shopfloor_cli::Setup {
        plugins: standard_plugins,
        policies: &shopfloor_eval::BuiltinPolicies,
        #[cfg(feature = "rerun")]
        recorder: Some(rerun_recorder::open),
        #[cfg(not(feature = "rerun"))]
        recorder: None,
    }
}
