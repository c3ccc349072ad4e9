//! Scenario overrides: the keyword arguments of `shopfloor.make(name, **overrides)` applied to a
//! loaded scenario, then validated like a scenario file.
//!
//! Keys name a field by its path in the scenario schema, with `.` or `__` between the parts
//! (`timing.max_steps`, `timing__max_steps`) and list elements by index (`gates[1].colour`,
//! `gates__1__colour`); a top-level key such as `seed` names that field.
//! Values are JSON (the Python layer serialises them): an object merged into an object field
//! keeps the fields it does not name (`timing={"max_steps": 50}`), anything else replaces the
//! field. Enums use serde's external tagging, as in the JSON form of the RON file:
//! `{"mode": "Oracle"}`, `{"mode": {"Detector": "detector.safetensors"}}`.

use serde_json::{Map, Value};
use shopfloor_core::scenario::{Issue, Scenario, validate};

/// Why overrides could not be applied.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OverrideError {
    /// The overrides are not a JSON object of key to value.
    #[error("overrides must be a mapping of field path to value, got {0}")]
    NotAMapping(String),
    /// A path part that is not a field of the section it names.
    #[error("override `{key}`: no field `{part}` in {section} (fields: {fields})")]
    UnknownField {
        /// The key as given.
        key: String,
        /// The part that is not a field.
        part: String,
        /// The section searched (`the scenario` or `timing`, ...).
        section: String,
        /// The fields that section has.
        fields: String,
    },
    /// A path that goes through a field that holds no section (a number, `None`, a list).
    #[error(
        "override `{key}`: `{through}` is {kind}, not a section with fields; set `{through}` as a whole"
    )]
    NotASection {
        /// The key as given.
        key: String,
        /// The field the path cannot go through.
        through: String,
        /// What the field holds.
        kind: &'static str,
    },
    /// A list index that is not a number or past the end (`gates.9.colour`).
    #[error("override `{key}`: `{list}` is a list of {len}; `{part}` is not an index into it")]
    BadIndex {
        /// The key as given.
        key: String,
        /// The part that is not an index.
        part: String,
        /// The list.
        list: String,
        /// Its length.
        len: usize,
    },
    /// An empty key or an empty part (`timing.`).
    #[error("override `{0}`: empty field name")]
    EmptyPart(String),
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

/// Splits `timing.max_steps`, `timing__max_steps` or `gates[1].colour` into its parts.
fn split_key(key: &str) -> Result<Vec<String>, OverrideError> {
    let dotted = key.replace('[', ".").replace(']', "");
    let parts: Vec<String> = dotted
        .split('.')
        .flat_map(|p| p.split("__"))
        .map(str::to_string)
        .collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(OverrideError::EmptyPart(key.to_string()));
    }
    Ok(parts)
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "None",
        Value::Bool(_) => "a bool",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "a list",
        Value::Object(_) => "a section",
    }
}

fn field_list(map: &Map<String, Value>) -> String {
    map.keys().cloned().collect::<Vec<_>>().join(", ")
}

/// Merges `value` into `target`: objects into objects field by field (every field named must
/// exist), anything else replaces.
fn merge(target: &mut Value, value: Value, key: &str, path: &str) -> Result<(), OverrideError> {
    match (target, value) {
        (Value::Object(t), Value::Object(v)) => {
            for (k, v) in v {
                if !t.contains_key(&k) {
                    return Err(OverrideError::UnknownField {
                        key: key.to_string(),
                        part: k,
                        section: format!("`{path}`"),
                        fields: field_list(t),
                    });
                }
                let slot = t.get_mut(&k).expect("checked above");
                merge(slot, v, key, &format!("{path}.{k}"))?;
            }
            Ok(())
        }
        (t, v) => {
            *t = v;
            Ok(())
        }
    }
}

/// Applies `overrides` (a JSON object of key to value) to `scenario` and validates the result.
/// `origin` names the scenario in errors.
pub fn apply(
    scenario: &Scenario,
    overrides: &Value,
    origin: &str,
) -> Result<Scenario, OverrideError> {
    let overrides = match overrides {
        Value::Object(m) => m,
        Value::Null => return Ok(scenario.clone()),
        other => return Err(OverrideError::NotAMapping(kind(other).to_string())),
    };
    if overrides.is_empty() {
        return Ok(scenario.clone());
    }
    let mut root = serde_json::to_value(scenario).expect("scenarios always serialise to JSON");
    for (key, value) in overrides {
        let parts = split_key(key)?;
        let mut node = &mut root;
        let mut path = String::new();
        for (i, part) in parts.iter().enumerate() {
            let section = if path.is_empty() {
                "the scenario".to_string()
            } else {
                format!("`{path}`")
            };
            node = match node {
                Value::Object(map) => {
                    if !map.contains_key(part.as_str()) {
                        return Err(OverrideError::UnknownField {
                            key: key.clone(),
                            part: part.to_string(),
                            section,
                            fields: field_list(map),
                        });
                    }
                    map.get_mut(part.as_str()).expect("checked above")
                }
                Value::Array(items) => {
                    let len = items.len();
                    match part.parse::<usize>() {
                        Ok(index) if index < len => &mut items[index],
                        _ => {
                            return Err(OverrideError::BadIndex {
                                key: key.clone(),
                                part: part.to_string(),
                                list: path.clone(),
                                len,
                            });
                        }
                    }
                }
                other => {
                    return Err(OverrideError::NotASection {
                        key: key.clone(),
                        through: path.clone(),
                        kind: kind(other),
                    });
                }
            };
            if !path.is_empty() {
                path.push('.');
            }
            path.push_str(part);
            if i + 1 == parts.len() {
                merge(node, value.clone(), key, &path)?;
            }
        }
    }
    let patched: Scenario = serde_json::from_value(root).map_err(|e| OverrideError::Schema {
        origin: origin.to_string(),
        message: e.to_string(),
    })?;
    let issues = validate(&patched);
    if issues.is_empty() {
        Ok(patched)
    } else {
        Err(OverrideError::Invalid {
            origin: origin.to_string(),
            issues,
        })
    }
}
