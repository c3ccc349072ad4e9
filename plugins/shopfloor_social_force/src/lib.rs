//! # shopfloor_social_force
//!
//! Social-force pedestrians (Helbing & Molnar 1995) for shopfloor, and the worked example of an
//! outside plugin: it registers the pedestrian model name `social_force`, reads its parameters
//! from the scenario's `people.params` (published defaults in [`params::PARAMS`]), and sets
//! people's velocities in `SimSystems::Move`; the core's physics moves them and keeps them out
//! of solids.
//!
//! ```
//! use shopfloor_core::prelude::*;
//! use shopfloor_social_force::SocialForcePlugin;
//!
//! let mut scenario = Scenario::bundled("factory_people").unwrap();
//! scenario.people.model = "social_force".into();
//! scenario.people.params.insert("robot_avoidance".into(), 1.0);
//! let mut sim = SimBuilder::new(scenario);
//! sim.add_plugin(TruthObservationPlugin)
//!     .add_plugin(SocialForcePlugin::default());
//! let mut env = sim.build().unwrap();
//! env.reset(Some(0));
//! env.step(0).unwrap();
//! ```
//!
//! The model, per unit mass, for person `i` with desired speed `v0` toward its next waypoint
//! `e` (see [`force`] and docs/people.md):
//!
//! ```text
//! dv/dt = (v0 e - v) / tau
//!       + sum_j  w(phi_ij) (a / b) exp(-b_ij / b) grad b_ij   (+ side_bias sidestep)
//!       + sum_W  (a_wall / b_wall) exp(-d_iW / b_wall) n_iW
//! |v| <= max_speed_factor v0
//! ```
//!
//! with `b_ij` the semi-minor axis of the ellipse through `i` whose foci are `j` and `j`'s next
//! step, found through a uniform grid (`shopfloor_core::neighbour_grid`) so the cost grows
//! with the neighbours, not with the square of the crowd.

pub mod force;
pub mod model;
pub mod params;
pub mod walls;

use shopfloor_core::people::kit;
use shopfloor_core::schedule::{Plugin, ResetSystems, SimBuilder, SimSystems};

pub use model::{SocialForceModel, SocialWalker, social_force_step};
pub use params::{PARAMS, ParamError, ParamSpec, SocialForceParams};

/// The model's name in `people.model`.
pub const MODEL_NAME: &str = "social_force";

/// Registers the `social_force` pedestrian model and, when the scenario uses it, its systems.
#[derive(Debug, Clone, Copy, Default)]
pub struct SocialForcePlugin {
    /// The parameters a scenario's `people.params` leaves out (the published defaults unless
    /// set here).
    pub defaults: SocialForceParams,
}

impl Plugin for SocialForcePlugin {
    fn build(&self, sim: &mut SimBuilder) {
        let defaults = self.defaults;
        let Some(setup) = kit::set_up_model(sim, MODEL_NAME, |cfg| defaults.with_config(cfg))
        else {
            return;
        };
        let edges_repel = setup.scenario.floor.perimeter.is_none();
        sim.insert_resource(SocialForceModel::new(setup.params, &setup.map, edges_repel))
            .init_resource::<model::SocialForceScratch>();
        kit::attach_to_people::<SocialWalker>(sim);
        sim.add_reset_systems(ResetSystems::Clear, model::reset_walkers)
            .add_systems(SimSystems::Move, social_force_step);
    }
}
