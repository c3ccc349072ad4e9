//! Observation fields: what a name in `observation.vector` means (element names and bounds, and
//! the system that fills its values), and the registry plugins add fields to.

use std::collections::BTreeMap;
use std::fmt;
use std::ops::Range;
use std::sync::Arc;

use bevy_ecs::prelude::*;
use bevy_ecs::schedule::ScheduleConfigs;
use bevy_ecs::system::ScheduleSystem;

use super::Observation;
use crate::scenario::{Scenario, VectorField};
use crate::schedule::SimBuilder;

/// One value of a field: its name suffix and bounds.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldElement {
    /// Appended to the field's key (`gate_range` + `distance` -> `gate_range.distance`); empty
    /// for a one-value field named by its key alone (`yaw_rate`).
    pub suffix: String,
    /// Lower bound of the value.
    pub low: f32,
    /// Upper bound of the value.
    pub high: f32,
}

impl FieldElement {
    /// An element with a name suffix and bounds.
    pub fn new(suffix: impl Into<String>, low: f32, high: f32) -> Self {
        Self {
            suffix: suffix.into(),
            low,
            high,
        }
    }
}

/// Where a field's values lie in the observation vector of one environment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FieldSlot {
    /// The field.
    pub field: VectorField,
    /// Index of the field in `observation.vector`.
    pub position: usize,
    /// Index of the field's first value in the vector.
    pub offset: usize,
    /// Number of values.
    pub width: usize,
}

impl FieldSlot {
    /// The indices of the field's values in the vector.
    pub fn range(&self) -> Range<usize> {
        self.offset..self.offset + self.width
    }

    /// The field's values in `obs`, for its fill system to write.
    pub fn values_mut<'a>(&self, obs: &'a mut Observation) -> &'a mut [f32] {
        &mut obs.vector[self.range()]
    }
}

type ElementsFn = dyn Fn(&Scenario) -> Vec<FieldElement> + Send + Sync;
type FillFn = dyn Fn(FieldSlot) -> ScheduleConfigs<ScheduleSystem> + Send + Sync;

/// A field of the observation vector: a name, its elements for a scenario (so its width may
/// depend on it: `NextGate` has one per gate and one more), and a constructor of the system(s)
/// that write its values into its [`FieldSlot`] of [`Observation::vector`] in every `Perceive`
/// phase (the constructor is called once for the tick and once for the reset schedule).
#[derive(Clone)]
pub struct ObservationField {
    name: VectorField,
    elements: Arc<ElementsFn>,
    fill: Arc<FillFn>,
}

impl ObservationField {
    /// A field named `name` with `elements` for a scenario, filled by the systems `fill` makes
    /// for a slot. The fill systems run after
    /// [`ObservationSystems::Readings`](super::ObservationSystems) and in the scenario's field
    /// order; order them after whatever they read (`.after(MySensorSystems)`).
    pub fn new<M: 'static, S: IntoScheduleConfigs<ScheduleSystem, M>>(
        name: VectorField,
        elements: impl Fn(&Scenario) -> Vec<FieldElement> + Send + Sync + 'static,
        fill: impl Fn(FieldSlot) -> S + Send + Sync + 'static,
    ) -> Self {
        Self {
            name,
            elements: Arc::new(elements),
            fill: Arc::new(move |slot| fill(slot).into_configs()),
        }
    }

    /// The field's name.
    pub fn name(&self) -> VectorField {
        self.name
    }

    /// The field's elements for a scenario.
    pub fn elements(&self, scenario: &Scenario) -> Vec<FieldElement> {
        (self.elements)(scenario)
    }

    /// The fill systems for one slot.
    pub(crate) fn fill_systems(&self, slot: FieldSlot) -> ScheduleConfigs<ScheduleSystem> {
        (self.fill)(slot)
    }
}

impl fmt::Debug for ObservationField {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ObservationField")
            .field("name", &self.name)
            .finish_non_exhaustive()
    }
}

/// The fields registered so far, by name (a resource of the world being built).
#[derive(Debug, Clone, Default, Resource)]
pub struct ObservationFields {
    fields: BTreeMap<VectorField, ObservationField>,
}

impl ObservationFields {
    /// The field of a name, if one is registered.
    pub fn get(&self, name: VectorField) -> Option<&ObservationField> {
        self.fields.get(&name)
    }

    /// The registered names, sorted.
    pub fn names(&self) -> impl Iterator<Item = VectorField> + '_ {
        self.fields.keys().copied()
    }

    /// Adds a field; a name can be registered once.
    pub fn register(&mut self, field: ObservationField) -> Result<(), RegisteredTwice> {
        let name = field.name;
        if self.fields.insert(name, field).is_some() {
            return Err(RegisteredTwice(name));
        }
        Ok(())
    }
}

/// An observation field registered by two plugins.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("observation field `{0}` is registered twice: one plugin provides each field")]
pub struct RegisteredTwice(pub VectorField);

impl SimBuilder {
    /// Registers an observation field, so a scenario may list it in `observation.vector`.
    /// Fields may be registered by any plugin, before or after the assembler: the layout is
    /// resolved when the environment is built. A second field of the same name fails the build.
    pub fn register_observation_field(&mut self, field: ObservationField) -> &mut Self {
        let result = self
            .world_mut()
            .get_resource_or_init::<ObservationFields>()
            .register(field);
        if let Err(e) = result {
            self.fail(e.to_string());
        }
        self
    }

    /// The observation fields registered so far.
    pub fn observation_fields(&self) -> Option<&ObservationFields> {
        self.world().get_resource::<ObservationFields>()
    }
}
