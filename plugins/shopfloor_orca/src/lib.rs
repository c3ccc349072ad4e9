//! # shopfloor_orca
//!
//! ORCA pedestrians for shopfloor: Optimal Reciprocal Collision Avoidance (van den Berg, Guy,
//! Lin & Manocha, "Reciprocal n-Body Collision Avoidance", ISRR 2011), the algorithm of the
//! RVO2 library. The plugin registers the pedestrian model name `orca`, reads its parameters
//! from the scenario's `people.params` ([`params::PARAMS`]), and sets people's velocities in
//! `SimSystems::Move`; the core's physics moves them and keeps them out of solids.
//!
//! ```
//! use shopfloor_core::prelude::*;
//! use shopfloor_orca::OrcaPlugin;
//!
//! let mut scenario = Scenario::bundled("factory_people").unwrap();
//! scenario.people.model = "orca".into();
//! scenario.people.params.insert("robot_visible".into(), 1.0);
//! let mut sim = SimBuilder::new(scenario);
//! sim.add_plugin(TruthObservationPlugin).add_plugin(OrcaPlugin);
//! let mut env = sim.build().unwrap();
//! env.reset(Some(0));
//! env.step(0).unwrap();
//! ```
//!
//! People walk to random goals along planned paths ([`walk`]), which gives each a preferred
//! velocity; the solver (`shopfloor_crowd::orca`, shared with the `orca` robot policy) picks
//! for everyone at once the velocity closest to it that stays collision-free with the other
//! people for `time_horizon` seconds and with the solids for `time_horizon_obst` seconds
//! ([`model`]). Neighbours come from a uniform grid, so the cost grows with the people nearby,
//! not with the crowd.

pub mod model;
pub mod params;
pub mod walk;

use shopfloor_core::people::kit;
use shopfloor_core::schedule::{Plugin, ResetSystems, SimBuilder, SimSystems};

pub use model::{OrcaModel, orca_step};
pub use params::{OrcaModelParams, PARAMS, ParamError, ParamSpec};
pub use walk::OrcaWalker;

/// The model's name in `people.model`.
pub const MODEL_NAME: &str = "orca";

/// Registers the `orca` pedestrian model and, when the scenario uses it, its systems.
#[derive(Debug, Clone, Copy, Default)]
pub struct OrcaPlugin;

impl Plugin for OrcaPlugin {
    fn build(&self, sim: &mut SimBuilder) {
        let Some(setup) = kit::set_up_model(sim, MODEL_NAME, OrcaModelParams::from_config) else {
            return;
        };
        let cfg = &setup.scenario.people;
        let edges = setup.scenario.floor.perimeter.is_none();
        sim.insert_resource(OrcaModel::new(
            setup.params,
            &setup.map,
            edges,
            cfg.top_speed(),
            cfg.radius,
        ))
        .init_resource::<model::OrcaScratch>();
        kit::attach_to_people::<OrcaWalker>(sim);
        sim.add_reset_systems(ResetSystems::Clear, model::reset_walkers)
            .add_systems(SimSystems::Move, orca_step);
    }
}
