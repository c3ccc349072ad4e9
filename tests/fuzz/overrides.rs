//! Target (c): the override engine with random paths and values, through both front ends:
//! RON text values (`apply_ron_overrides`, what experiment arms write, then validated as the
//! evaluator does) and JSON values (`apply_json_overrides`, what `shopfloor.make(**kw)` passes).
//! Paths are the scenario's own (every section, list item and leaf, written with `.`, `[i]` or
//! `__`), often corrupted (unknown parts, indices past the end, stray brackets, unicode).
//! Errors must name the override or the field; a result that validates must round-trip through
//! its canonical RON and build an `Env`.

use proptest::prelude::*;
use proptest::sample::Index;
use serde_json::Value;
use shopfloor_core::scenario::overrides::path::override_base;
use shopfloor_core::scenario::overrides::{
    OverrideError, apply_json_overrides, apply_ron_overrides,
};
use shopfloor_core::scenario::{Scenario, validate};

use crate::corpus::{SCENARIOS, pick};
use crate::harness::fuzz;
use crate::located;
use crate::mutate::EDGE_NUMBERS;
use crate::scenario_text::round_trip;

/// RON values: numbers, options, tuples, enums, lists, broken text.
const RON_VALUES: &[&str] = &[
    "\"x\"",
    "\"\"",
    "Some(1.0)",
    "Some(0)",
    "None",
    "(1.0, 2.0)",
    "(-1.0, 1e9)",
    "(NaN, 0.0)",
    "(1.0, 2.0, 3.0)",
    "(0.0, 0.0, 0.0)",
    "[]",
    "[Heading]",
    "[GateRange, GateRange]",
    "Oracle",
    "Off",
    "Detector(\"/no/such/detector.safetensors\")",
    "Pose(position: (1.0, 1.0), heading_deg: 0.0)",
    "Pose(position: (NaN, 1.0), heading_deg: inf)",
    "Box(center: (1.0, 1.0), size: (1.0, 1.0))",
    "Cylinder(center: (1e9, 1.0), radius: -1.0)",
    "(beams: 0)",
    "(beams: 4294967295)",
    "Some((beams: 100000000))",
    "((((",
    "",
    "true",
    "Some(",
    ")",
    "{}",
    "{\"a\": 1}",
    "()",
    "[1, 2, 3]",
    "[(from: (0.0, 0.0), to: (1.0, 1.0))]",
    "r#\"raw\"#",
    "1 2",
    "// comment",
    "\u{0}",
];

/// JSON values (as text).
const JSON_VALUES: &[&str] = &[
    "3",
    "-1",
    "0",
    "1e300",
    "-1e300",
    "18446744073709551615",
    "0.5",
    "true",
    "null",
    "\"x\"",
    "\"Oracle\"",
    "{\"Detector\": \"/no/such/detector.safetensors\"}",
    "{\"count\": 3}",
    "{\"count\": 100000}",
    "{\"nope\": 1}",
    "{\"beams\": 0}",
    "{\"max_steps\": 5}",
    "[]",
    "[1.0, 2.0]",
    "[1.0, 2.0, 3.0]",
    "[\"Heading\"]",
    "{}",
    "[[0.0, 0.0], [1.0, 1.0]]",
    "{\"Pose\": {\"position\": [1.0, 1.0], \"heading_deg\": 0.0}}",
];

/// How a generated path is written or broken.
#[derive(Debug, Clone)]
pub enum PathForm {
    /// `a.1.b`
    Dots,
    /// `a[1].b`
    Brackets,
    /// `a__1__b`
    Dunder,
    /// The path with a part appended.
    Append(String),
    /// The last index (if any) replaced.
    Index(u64),
    /// A random string instead.
    Random(String),
}

fn path_form() -> impl Strategy<Value = PathForm> {
    prop_oneof![
        4 => Just(PathForm::Dots),
        3 => Just(PathForm::Brackets),
        2 => Just(PathForm::Dunder),
        1 => prop::sample::select(vec![".nope", ".", "[0]", "[", "]", "__", "[99999999999999999999]", ".é", ".0", "[-1]"])
            .prop_map(|s| PathForm::Append(s.to_string())),
        1 => prop::sample::select(vec![0u64, 1, 5, 1000, u64::MAX]).prop_map(PathForm::Index),
        1 => "[a-z_.\\[\\]0-9]{0,20}".prop_map(PathForm::Random),
    ]
}

/// Every path of `v` (sections, list items, leaves) as segments.
fn paths(v: &Value, at: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    if !at.is_empty() {
        out.push(at.clone());
    }
    match v {
        Value::Object(m) => {
            for (k, c) in m {
                at.push(k.clone());
                paths(c, at, out);
                at.pop();
            }
        }
        Value::Array(items) => {
            for (i, c) in items.iter().enumerate() {
                at.push(i.to_string());
                paths(c, at, out);
                at.pop();
            }
        }
        _ => {}
    }
}

fn render(segs: &[String], form: &PathForm) -> String {
    let is_index = |s: &str| s.chars().all(|c| c.is_ascii_digit());
    match form {
        PathForm::Dots => segs.join("."),
        PathForm::Dunder => segs.join("__"),
        PathForm::Brackets | PathForm::Index(_) => {
            let mut segs = segs.to_vec();
            if let PathForm::Index(n) = form
                && let Some(last) = segs.iter_mut().rev().find(|s| is_index(s))
            {
                *last = n.to_string();
            }
            let mut out = String::new();
            for s in &segs {
                if is_index(s) && !out.is_empty() {
                    out.push_str(&format!("[{s}]"));
                } else {
                    if !out.is_empty() {
                        out.push('.');
                    }
                    out.push_str(s);
                }
            }
            out
        }
        PathForm::Append(tail) => format!("{}{tail}", segs.join(".")),
        PathForm::Random(s) => s.clone(),
    }
}

/// One override: which path, how it is written, which value.
type Spec = (Index, PathForm, Index);

fn overrides(base: &Scenario, specs: &[Spec], values: &[&str]) -> Vec<(String, String)> {
    let mut all = Vec::new();
    paths(&override_base(base), &mut Vec::new(), &mut all);
    specs
        .iter()
        .map(|(p, form, v)| {
            (
                render(&all[p.index(all.len())], form),
                pick(values, v).to_string(),
            )
        })
        .collect()
}

fn values() -> Vec<&'static str> {
    RON_VALUES.iter().chain(EDGE_NUMBERS).copied().collect()
}

/// A valid result round-trips and builds an environment.
fn accept(s: &Scenario) -> Result<(), String> {
    let issues = validate(s);
    if !issues.is_empty() {
        return located::issues(&issues);
    }
    round_trip(s)?;
    match shopfloor::standard_plugins().build(s.clone()) {
        Ok(_) => Ok(()),
        Err(e) => located::build_error(&e.to_string()),
    }
}

fn check_error(e: &OverrideError, given: &[(String, String)]) -> Result<(), String> {
    let joined = given
        .iter()
        .map(|(p, _)| p.as_str())
        .collect::<Vec<_>>()
        .join(", ");
    match e {
        OverrideError::Path { path, message } => {
            // The override as given, all of them, or the field inside one that is wrong (a
            // `map` whose files do not load names `map.yaml`).
            let named = given.iter().any(|(p, _)| p == path) || *path == joined;
            if !named && located::field_path(path).is_err() {
                return Err(format!(
                    "error names `{path}`, not an override or field: {e}"
                ));
            }
            if message.trim().is_empty() {
                return Err(format!("override error without a message: {e:?}"));
            }
            Ok(())
        }
        OverrideError::Invalid { issues, .. } => located::issues(issues),
        OverrideError::Schema { message, .. } if !message.trim().is_empty() => Ok(()),
        other => Err(format!("unexpected override error: {other:?}")),
    }
}

fn ron_case((file, specs): (Index, Vec<Spec>)) -> Result<(), String> {
    let (name, text) = pick(&SCENARIOS, &file);
    let base = Scenario::from_ron_str(text, name).map_err(|e| e.to_string())?;
    let given = overrides(&base, &specs, &values());
    match apply_ron_overrides(&base, &given) {
        Ok(s) => accept(&s),
        Err(e) => check_error(&e, &given),
    }
    .map_err(|m| format!("{name} with {given:?}: {m}"))
}

fn json_case((file, specs): (Index, Vec<Spec>)) -> Result<(), String> {
    let (name, text) = pick(&SCENARIOS, &file);
    let base = Scenario::from_ron_str(text, name).map_err(|e| e.to_string())?;
    let given = overrides(&base, &specs, JSON_VALUES);
    let mut map = serde_json::Map::new();
    for (p, v) in &given {
        map.insert(
            p.clone(),
            serde_json::from_str(v).expect("JSON_VALUES are JSON"),
        );
    }
    match apply_json_overrides(&base, &Value::Object(map), "fuzz") {
        Ok(s) => accept(&s),
        Err(e) => check_error(&e, &given),
    }
    .map_err(|m| format!("{name} with {given:?}: {m}"))
}

fn specs() -> impl Strategy<Value = Vec<Spec>> {
    prop::collection::vec((any::<Index>(), path_form(), any::<Index>()), 1..=3)
}

#[test]
fn ron_overrides() {
    fuzz("overrides_ron", 300, (any::<Index>(), specs()), ron_case);
}

#[test]
fn json_overrides() {
    fuzz("overrides_json", 300, (any::<Index>(), specs()), json_case);
}
