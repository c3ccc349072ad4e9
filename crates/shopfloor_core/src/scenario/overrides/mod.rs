//! Overrides of scenario fields by path: one engine with two front ends.
//!
//! A path names a field of the scenario schema: parts joined by `.` (or `__`, for Python
//! keyword arguments), list elements by index, `gates[1].colour`, `gates.1.colour` or
//! `gates__1__colour`. Both front ends serialise the scenario to a JSON tree (every default
//! written out), check each path against it ([`path`]), and read the scenario back through the
//! schema, so an unknown path lists the fields that exist and a wrong type names the override:
//!
//! - [`apply_ron_overrides`]: values as RON text, typed by the field they land in, exactly as in
//!   a scenario file (`"people.count": 3`, `"safety.mode": Oracle`, `Some(..)` for options); what
//!   experiment arms write ([`ron_text`]).
//! - [`apply_json_overrides`]: values as JSON, an object merged into an object field keeping the
//!   fields it does not name, enums by serde's external tagging (`{"Detector": "d.safetensors"}`);
//!   what `shopfloor.make(name, **overrides)` passes from Python ([`json`]).

pub mod json;
pub mod path;
pub mod ron_text;

pub use json::apply_json_overrides;
pub use ron_text::apply_ron_overrides;

use crate::scenario::{Issue, Scenario};

/// Why overrides could not be applied.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OverrideError {
    /// One override cannot be applied: its path as written and what is wrong.
    #[error("override `{path}`: {message}")]
    Path {
        /// The override's path as written (`people.count`).
        path: String,
        /// What is wrong.
        message: String,
    },
    /// The overrides are not a mapping of path to value.
    #[error("overrides must be a mapping of field path to value, got {0}")]
    NotAMapping(String),
    /// The patched scenario does not fit the schema (wrong type, unknown enum variant, ...).
    #[error("{origin} with overrides: {message}")]
    Schema {
        /// The scenario the overrides were applied to.
        origin: String,
        /// serde's message, naming the field or type.
        message: String,
    },
    /// The patched scenario fits the schema but describes an impossible world.
    #[error("{origin} with overrides: invalid scenario:\n{}", issues.iter().map(|i| format!("  - {i}")).collect::<Vec<_>>().join("\n"))]
    Invalid {
        /// The scenario the overrides were applied to.
        origin: String,
        /// Every problem found.
        issues: Vec<Issue>,
    },
}

impl OverrideError {
    pub(crate) fn path(path: &str, message: impl std::fmt::Display) -> Self {
        OverrideError::Path {
            path: path.to_string(),
            message: message.to_string(),
        }
    }
}

/// Gives a patched scenario the loaded map of the one it was patched from (serialising drops
/// the cells), or loads it again when the overrides changed the map's files or rule.
pub(crate) fn carry_map(base: &Scenario, patched: &mut Scenario) -> Result<(), OverrideError> {
    if let (Some(from), Some(to)) = (&base.map, &mut patched.map)
        && to.adopt(from)
    {
        return Ok(());
    }
    patched
        .load_map(None)
        .map_err(|i| OverrideError::path(&i.field, i.message))
}
