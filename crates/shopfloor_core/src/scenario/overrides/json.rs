//! The JSON front end of the override engine: the keyword arguments of
//! `shopfloor.make(name, **overrides)` applied to a loaded scenario, then validated like a
//! scenario file.
//!
//! Keys are override paths ([`super::path`]): `timing.max_steps`, `timing__max_steps`,
//! `gates[1].colour`, `gates__1__colour`; a top-level key such as `seed` names that field.
//! Values are JSON (the Python layer serialises them): an object merged into an object field
//! keeps the fields it does not name (`timing={"max_steps": 50}`), anything else replaces the
//! field. Enums use serde's external tagging, as in the JSON form of the RON file:
//! `{"mode": "Oracle"}`, `{"mode": {"Detector": "detector.safetensors"}}`.

use serde_json::{Map, Value};

use super::OverrideError;
use super::path::{Seg, describe, open_plugin_section, override_base, parse_path};
use crate::scenario::{Scenario, validate};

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
                    return Err(OverrideError::path(
                        key,
                        format!("no field `{k}` in `{path}` (fields: {})", field_list(t)),
                    ));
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

/// The node `segs` names inside `root`, or why there is none.
fn walk<'a>(root: &'a mut Value, segs: &[Seg], key: &str) -> Result<&'a mut Value, OverrideError> {
    let mut node = root;
    let mut path = String::new();
    for seg in segs {
        let section = if path.is_empty() {
            "the scenario".to_string()
        } else {
            format!("`{path}`")
        };
        let part = match seg {
            Seg::Field(name) => name.clone(),
            Seg::Index(i) => i.to_string(),
        };
        let problem = match (&*node, seg) {
            (Value::Object(map), Seg::Field(name)) if map.contains_key(name.as_str()) => None,
            (Value::Object(map), _) => Some(format!(
                "no field `{part}` in {section} (fields: {})",
                field_list(map)
            )),
            (Value::Array(items), Seg::Index(i)) if *i < items.len() => None,
            (Value::Array(items), _) => Some(format!(
                "`{path}` is a list of {}; `{part}` is not an index into it",
                items.len()
            )),
            (other, _) => Some(format!(
                "`{path}` is {}, not a section with fields; set `{path}` as a whole",
                describe(other)
            )),
        };
        if let Some(message) = problem {
            return Err(OverrideError::path(key, message));
        }
        node = match (node, seg) {
            (Value::Object(map), Seg::Field(name)) => map.get_mut(name.as_str()).expect("checked"),
            (Value::Array(items), Seg::Index(i)) => &mut items[*i],
            _ => unreachable!("checked above"),
        };
        if !path.is_empty() {
            path.push('.');
        }
        path.push_str(&part);
    }
    Ok(node)
}

/// Applies `overrides` (a JSON object of key to value) to `scenario` and validates the result.
/// `origin` names the scenario in errors.
pub fn apply_json_overrides(
    scenario: &Scenario,
    overrides: &Value,
    origin: &str,
) -> Result<Scenario, OverrideError> {
    let overrides = match overrides {
        Value::Object(m) => m,
        Value::Null => return Ok(scenario.clone()),
        other => return Err(OverrideError::NotAMapping(describe(other).to_string())),
    };
    if overrides.is_empty() {
        return Ok(scenario.clone());
    }
    let mut root = override_base(scenario);
    for (key, value) in overrides {
        let segs = parse_path(key).map_err(|m| OverrideError::path(key, m))?;
        let path = segs
            .iter()
            .map(|s| match s {
                Seg::Field(n) => n.clone(),
                Seg::Index(i) => i.to_string(),
            })
            .collect::<Vec<_>>()
            .join(".");
        open_plugin_section(&mut root, &segs).map_err(|m| OverrideError::path(key, m))?;
        let node = walk(&mut root, &segs, key)?;
        merge(node, value.clone(), key, &path)?;
        // Type-check after each override, so a wrong type names the override that brought it
        // and the field inside it.
        if let Err(e) = serde_path_to_error::deserialize::<_, Scenario>(&root) {
            return Err(OverrideError::Schema {
                origin: origin.to_string(),
                message: format!("override `{key}`: {}: {}", e.path(), e.inner()),
            });
        }
    }
    let mut patched: Scenario =
        serde_json::from_value(root).map_err(|e| OverrideError::Schema {
            origin: origin.to_string(),
            message: e.to_string(),
        })?;
    super::carry_map(scenario, &mut patched)?;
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
