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
//! velocity; the solver (`shopfloor_core::orca`, shared with the `orca` robot policy) picks
//! for everyone at once the velocity closest to it that stays collision-free with the other
//! people for `time_horizon` seconds and with the solids for `time_horizon_obst` seconds
//! ([`model`]). Neighbours come from a uniform grid, so the cost grows with the people nearby,
//! not with the crowd.

pub mod model;
pub mod params;
pub mod walk;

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
        sim.register_pedestrian_model(MODEL_NAME);
        let scenario = sim.scenario_arc();
        let cfg = &scenario.people;
        if cfg.model != MODEL_NAME || cfg.total() == 0 {
            return;
        }
        let params = match OrcaModelParams::from_config(cfg) {
            Ok(p) => p,
            Err(e) => {
                sim.fail(e.to_string());
                return;
            }
        };
        let map = sim
            .world()
            .get_resource::<shopfloor_core::floor_map::FloorMap>()
            .expect("the core plugin inserts the floor map")
            .clone();
        let edges = scenario.floor.perimeter.is_none();
        let top_speed = cfg.top_speed();
        sim.insert_resource(OrcaModel::new(params, &map, edges, top_speed, cfg.radius))
            .init_resource::<model::OrcaScratch>();
        let world = sim.world_mut();
        let people: Vec<_> = world
            .query_filtered::<bevy_ecs::entity::Entity, bevy_ecs::query::With<shopfloor_core::people::Person>>()
            .iter(world)
            .collect();
        for e in people {
            world.entity_mut(e).insert(OrcaWalker::default());
        }
        sim.add_reset_systems(ResetSystems::Clear, model::reset_walkers)
            .add_systems(SimSystems::Move, orca_step);
    }
}
