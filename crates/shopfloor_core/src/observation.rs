//! The observation the policy sees: an optional image stack and a vector assembled from named
//! fields. A field ([`ObservationField`]) has a name (as `observation.vector` spells it), element
//! names and bounds that may depend on the scenario, and a system that fills its values; plugins
//! register fields with [`SimBuilder::register_observation_field`](crate::SimBuilder), the
//! built-in ones ([`builtin`]) included. When the environment is built the scenario's list is
//! resolved against the registry into the [`ObservationLayout`], and each listed field's fill
//! system is added in list order.
//!
//! An assembler plugin (`shopfloor_sensors::ObservationAssemblyPlugin`, or
//! [`TruthObservationPlugin`] here) declares the image shape ([`ObservationAssembly`]) and writes
//! the [`VectorReadings`] the built-in fields are computed from, in
//! [`ObservationSystems::Readings`]; the fields fill their slices after it.

pub mod builtin;
mod field;
mod layout;
mod truth;

use bevy_ecs::prelude::*;

pub use builtin::{BuiltinFieldsPlugin, VectorReadings};
pub use field::{FieldElement, FieldSlot, ObservationField, ObservationFields, RegisteredTwice};
pub(crate) use layout::finish_observation;
pub use layout::{ObservationAssembly, ObservationLayout};
pub use truth::TruthObservationPlugin;

/// The current observation, written by the `Perceive` systems.
#[derive(Debug, Clone, Default, PartialEq, Resource)]
pub struct Observation {
    /// Image stack, row-major `[frames, height, width]`, values in `[0, 1]`; empty without one.
    pub image: Vec<f32>,
    /// The vector of non-visual readings.
    pub vector: Vec<f32>,
}

/// The order of observation assembly inside the `Perceive` phases.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ObservationSystems {
    /// The assembler writes [`VectorReadings`] (and the image). Every field fill system runs
    /// after this set.
    Readings,
}
