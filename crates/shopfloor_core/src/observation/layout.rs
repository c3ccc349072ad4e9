//! The shape of observations (image shape, vector element names and bounds, where each field
//! lies), resolved from the scenario's `observation.vector` and the field registry when the
//! environment is built.

use bevy_ecs::prelude::*;

use super::field::{FieldSlot, ObservationFields};
use super::{Observation, ObservationSystems};
use crate::scenario::{Scenario, VectorField};
use crate::schedule::SimBuilder;
use crate::spaces::Space;

/// Declares that a plugin assembles observations, and the image stack it provides.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Resource)]
pub struct ObservationAssembly {
    /// `[frames, height, width]` of the image stack, if the policy sees one.
    pub image_shape: Option<[usize; 3]>,
}

/// The shape of observations, resolved when the environment is built.
#[derive(Debug, Clone, PartialEq, Resource)]
pub struct ObservationLayout {
    /// `[frames, height, width]` of the image stack, if the policy sees one.
    pub image_shape: Option<[usize; 3]>,
    /// Bounds of each vector element.
    pub vector_bounds: Vec<(f32, f32)>,
    /// Name of each vector element (`position.x`, `next_gate.2`, ...).
    pub vector_names: Vec<String>,
    /// Where each field of `observation.vector` lies in the vector, in order.
    pub fields: Vec<FieldSlot>,
}

impl ObservationLayout {
    /// The layout of a scenario's vector fields, looked up in `registry`, with or without an
    /// image. Fails on the first name no plugin registered, naming its path.
    pub fn new(
        registry: &ObservationFields,
        s: &Scenario,
        image_shape: Option<[usize; 3]>,
    ) -> Result<Self, String> {
        let mut layout = Self {
            image_shape,
            vector_bounds: Vec::new(),
            vector_names: Vec::new(),
            fields: Vec::new(),
        };
        for (position, &name) in s.observation.vector.iter().enumerate() {
            let field = registry.get(name).ok_or_else(|| {
                let known: Vec<&str> = registry.names().map(VectorField::as_str).collect();
                format!(
                    "observation.vector[{position}]: unknown field `{name}` (known: {}); \
                     add the plugin that provides it",
                    known.join(", ")
                )
            })?;
            let elements = field.elements(s);
            let key = name.key();
            layout.fields.push(FieldSlot {
                field: name,
                position,
                offset: layout.vector_bounds.len(),
                width: elements.len(),
            });
            for e in elements {
                layout.vector_bounds.push((e.low, e.high));
                layout.vector_names.push(if e.suffix.is_empty() {
                    key.clone()
                } else {
                    format!("{key}.{}", e.suffix)
                });
            }
        }
        Ok(layout)
    }

    /// Where a field lies, if the scenario lists it.
    pub fn field(&self, name: VectorField) -> Option<&FieldSlot> {
        self.fields.iter().find(|f| f.field == name)
    }

    /// Number of vector elements.
    pub fn vector_len(&self) -> usize {
        self.vector_bounds.len()
    }

    /// Number of image elements (0 without an image).
    pub fn image_len(&self) -> usize {
        self.image_shape.map_or(0, |s| s.iter().product())
    }

    /// The observation space: a `Dict` of `image` (if any) and `vector`.
    pub fn space(&self) -> Space {
        let mut items = Vec::new();
        if let Some(shape) = self.image_shape {
            items.push((
                "image".to_string(),
                Space::uniform_box(0.0, 1.0, shape.to_vec()),
            ));
        }
        items.push((
            "vector".to_string(),
            Space::Box {
                low: self.vector_bounds.iter().map(|b| b.0).collect(),
                high: self.vector_bounds.iter().map(|b| b.1).collect(),
                shape: vec![self.vector_len()],
            },
        ));
        Space::Dict(items)
    }
}

/// Orders the fill systems of the fields in the scenario's order (they all write the
/// observation, so the schedule needs an order; each writes only its own slice).
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
struct FieldFill(usize);

/// Resolves the layout once every plugin has registered its fields: inserts the
/// [`ObservationLayout`] and an [`Observation`] of its size, and adds each listed field's fill
/// systems to both `Perceive` phases. Called by `SimBuilder::build`.
pub(crate) fn finish_observation(sim: &mut SimBuilder) -> Result<(), String> {
    let Some(assembly) = sim.world().get_resource::<ObservationAssembly>().copied() else {
        return Err(
            "no plugin assembles observations: add shopfloor_sensors::SensorsPlugin \
             (or shopfloor_core::TruthObservationPlugin for ground-truth vectors)"
                .into(),
        );
    };
    let registry = sim.observation_fields().cloned().unwrap_or_default();
    let layout = ObservationLayout::new(&registry, sim.scenario(), assembly.image_shape)?;
    for slot in &layout.fields {
        let field = registry.get(slot.field).expect("resolved above");
        let slot = *slot;
        sim.add_perceive_systems(|| {
            let systems = field
                .fill_systems(slot)
                .in_set(FieldFill(slot.position))
                .after(ObservationSystems::Readings);
            match slot.position.checked_sub(1) {
                Some(previous) => systems.after(FieldFill(previous)),
                None => systems,
            }
        });
    }
    let len = layout.vector_len();
    let world = sim.world_mut();
    world.get_resource_or_init::<Observation>().vector = vec![0.0; len];
    world.insert_resource(layout);
    Ok(())
}
