//! Override paths: parsing `gates[1].colour` / `gates.1.colour` / `gates__1__colour` into
//! segments, and checking a path against the scenario's JSON tree.

use std::fmt;

use serde_json::Value;

use crate::scenario::{MetricsConfig, Scenario};

/// One step of a field path.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub enum Seg {
    /// A field of a section.
    Field(String),
    /// An element of a list.
    Index(usize),
}

impl fmt::Display for Seg {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Seg::Field(name) => f.write_str(name),
            Seg::Index(i) => write!(f, "[{i}]"),
        }
    }
}

/// Why an override path does not name a field of the scenario.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PathError {
    /// Two separators in a row, or one at an end.
    #[error("empty field name")]
    EmptyField,
    /// Something in brackets, or after a list, that is not a number.
    #[error("`{0}` is not a list index")]
    NotIndex(String),
    /// A part that is not a name of letters, digits and `_`.
    #[error("`{0}` is not a field name (expected a path like `people.count` or `gates[1].colour`)")]
    NotFieldName(String),
    /// A `[` without its `]`.
    #[error("unclosed `[` in `{0}`")]
    Unclosed(String),
    /// Text after an index's `]`.
    #[error("unexpected `{rest}` after an index in `{part}`")]
    AfterIndex {
        /// What follows the index.
        rest: String,
        /// The part of the path.
        part: String,
    },
    /// A section without the field (`at` is where: "the scenario" or a path in backticks).
    #[error("{at} has no field `{name}` (fields: {})", fields.join(", "))]
    NoField {
        /// Where.
        at: String,
        /// The field asked for.
        name: String,
        /// The fields it has.
        fields: Vec<String>,
    },
    /// A list shorter than the index.
    #[error("{at} has {len} entries, so index {index} does not exist")]
    NoEntry {
        /// Where.
        at: String,
        /// Its entries.
        len: usize,
        /// The index asked for.
        index: usize,
    },
    /// A field inside an optional section that is `None`.
    #[error(
        "{at} is None, so it has no field `{name}`: override `{walked}` as a whole, e.g. Some((..))"
    )]
    InsideNone {
        /// Where.
        at: String,
        /// The field asked for.
        name: String,
        /// The path of the `None` section.
        walked: String,
    },
    /// A field of a value that is not a section.
    #[error("{at} is {what}, so it has no field `{name}`")]
    NotSection {
        /// Where.
        at: String,
        /// What it holds.
        what: &'static str,
        /// The field asked for.
        name: String,
    },
    /// An index into a value that is not a list.
    #[error("{at} is {what}, not a list, so `[{index}]` does not apply")]
    NotList {
        /// Where.
        at: String,
        /// What it holds.
        what: &'static str,
        /// The index asked for.
        index: usize,
    },
    /// A path inside a plugin section (sections are set whole).
    #[error(
        "a plugin section is set as a whole: override `plugins.{0}` with the section, \
         e.g. \"plugins.{0}\": (..) (from Python, the section's RON as a string)"
    )]
    InsidePluginSection(String),
}

/// Splits a path into segments: parts between `.` or `__`, a part of digits is a list index,
/// and `[i]` after a name indexes it.
pub fn parse_path(path: &str) -> Result<Vec<Seg>, PathError> {
    let mut segs = Vec::new();
    for part in path.split('.').flat_map(|p| p.split("__")) {
        if part.is_empty() {
            return Err(PathError::EmptyField);
        }
        let (name, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if !name.is_empty() && name.chars().all(|c| c.is_ascii_digit()) && !segs.is_empty() {
            let index = name
                .parse::<usize>()
                .map_err(|_| PathError::NotIndex(name.to_string()))?;
            segs.push(Seg::Index(index));
        } else if name.is_empty()
            || name.chars().all(|c| c.is_ascii_digit())
            || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        {
            return Err(PathError::NotFieldName(part.to_string()));
        } else {
            segs.push(Seg::Field(name.to_string()));
        }
        while !rest.is_empty() {
            let close = rest
                .find(']')
                .ok_or_else(|| PathError::Unclosed(part.to_string()))?;
            let index = rest[1..close]
                .parse::<usize>()
                .map_err(|_| PathError::NotIndex(rest[1..close].to_string()))?;
            segs.push(Seg::Index(index));
            rest = &rest[close + 1..];
            if !rest.is_empty() && !rest.starts_with('[') {
                return Err(PathError::AfterIndex {
                    rest: rest.to_string(),
                    part: part.to_string(),
                });
            }
        }
    }
    Ok(segs)
}

/// What a JSON value holds, for messages.
pub fn describe(v: &Value) -> &'static str {
    match v {
        Value::Null => "None",
        Value::Bool(_) => "a bool",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "a list",
        Value::Object(_) => "a section",
    }
}

/// Checks that `segs` names an existing field of `root`.
pub fn check_exists(root: &Value, segs: &[Seg]) -> Result<(), PathError> {
    let mut here = root;
    let mut walked = String::new();
    for seg in segs {
        let shown = if walked.is_empty() {
            "the scenario".to_string()
        } else {
            format!("`{walked}`")
        };
        here = match (seg, here) {
            (Seg::Field(name), Value::Object(map)) => match map.get(name) {
                Some(v) => v,
                None => {
                    return Err(PathError::NoField {
                        at: shown,
                        name: name.clone(),
                        fields: map.keys().cloned().collect(),
                    });
                }
            },
            (Seg::Index(i), Value::Array(items)) => match items.get(*i) {
                Some(v) => v,
                None => {
                    return Err(PathError::NoEntry {
                        at: shown,
                        len: items.len(),
                        index: *i,
                    });
                }
            },
            (Seg::Field(name), Value::Null) => {
                return Err(PathError::InsideNone {
                    at: shown,
                    name: name.clone(),
                    walked,
                });
            }
            (Seg::Field(name), other) => {
                return Err(PathError::NotSection {
                    at: shown,
                    what: describe(other),
                    name: name.clone(),
                });
            }
            (Seg::Index(i), other) => {
                return Err(PathError::NotList {
                    at: shown,
                    what: describe(other),
                    index: *i,
                });
            }
        };
        match seg {
            Seg::Field(name) if walked.is_empty() => walked.push_str(name),
            Seg::Field(name) => {
                walked.push('.');
                walked.push_str(name);
            }
            Seg::Index(i) => walked.push_str(&format!("[{i}]")),
        }
    }
    Ok(())
}

/// The JSON tree overrides are checked against and patched into: the scenario with every
/// default written out, including what its canonical RON leaves out while it holds the
/// default (the `metrics` section; `map`, `sensors.lidar`, `safety.separation`,
/// `safety.evasion` and `safety.lidar_check` while they are `None`, and their crowd settings
/// while they hold their defaults; `safety.confirm_frames`,
/// `safety.range_check`, `safety.turn_while_braking`, `reward.person_intrusion`, `reward.personal_space_m` and
/// `people.appearance`, `people.routes`, `people.flows` and `people.regions` while they hold their defaults), so
/// those can be overridden by path too
/// (`"metrics.nav": false`, `"sensors.lidar": {"beams": 90}`, `"safety.separation": Some(())`).
/// The test `every_field_a_scenario_can_hold_is_in_the_override_base` fails for a field left out.
pub fn override_base(scenario: &Scenario) -> Value {
    let mut root = serde_json::to_value(scenario).expect("scenarios always serialise to JSON");
    if let Value::Object(map) = &mut root {
        if !map.contains_key("metrics") {
            let metrics = serde_json::to_value(MetricsConfig::default()).expect("plain data");
            map.insert("metrics".to_string(), metrics);
        }
        map.entry("map").or_insert(Value::Null);
        if let Some(Value::Object(sensors)) = map.get_mut("sensors") {
            sensors.entry("lidar").or_insert(Value::Null);
        }
        if let Some(Value::Object(people)) = map.get_mut("people") {
            people.entry("appearance").or_insert_with(|| {
                serde_json::to_value(crate::scenario::Appearance::default()).expect("plain data")
            });
            people.entry("routes").or_insert(Value::Array(Vec::new()));
            people.entry("flows").or_insert(Value::Array(Vec::new()));
            people
                .entry("regions")
                .or_insert(Value::Object(Default::default()));
        }
        if let Some(Value::Object(reward)) = map.get_mut("reward") {
            reward.entry("person_intrusion").or_insert(Value::from(0.0));
            reward.entry("personal_space_m").or_insert(Value::from(0.5));
        }
        if let Some(Value::Object(safety)) = map.get_mut("safety") {
            safety.entry("separation").or_insert(Value::Null);
            safety.entry("evasion").or_insert(Value::Null);
            safety.entry("lidar_check").or_insert(Value::Null);
            safety.entry("confirm_frames").or_insert(Value::from(1u32));
            safety.entry("range_check").or_insert(Value::from(false));
            safety
                .entry("turn_while_braking")
                .or_insert(Value::from(false));
            if let Some(Value::Object(evasion)) = safety.get_mut("evasion") {
                let default = crate::scenario::EvasionConfig::default();
                evasion
                    .entry("escape_speed")
                    .or_insert(Value::from(default.escape_speed));
                evasion.entry("enough_clearance_m").or_insert(Value::Null);
            }
            if let Some(Value::Object(check)) = safety.get_mut("lidar_check") {
                let default = crate::scenario::LidarCheckConfig::default();
                check.entry("way_horizon_s").or_insert(Value::Null);
                check
                    .entry("way_clearance_m")
                    .or_insert(Value::from(default.way_clearance_m));
            }
        }
        map.entry("plugins")
            .or_insert(Value::Object(Default::default()));
    }
    root
}

/// Makes room for an override of a plugin section (`plugins.proximity`): it may name a section
/// the scenario does not have yet, which the override adds. A path inside a section is refused:
/// a section is RON text that only its plugin types, so it is set as a whole.
pub fn open_plugin_section(root: &mut Value, segs: &[Seg]) -> Result<(), PathError> {
    let [Seg::Field(first), Seg::Field(name), rest @ ..] = segs else {
        return Ok(());
    };
    if first != "plugins" {
        return Ok(());
    }
    if !rest.is_empty() {
        return Err(PathError::InsidePluginSection(name.clone()));
    }
    if let Some(Value::Object(plugins)) = root.get_mut("plugins") {
        plugins
            .entry(name.clone())
            .or_insert_with(|| Value::String("()".into()));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_three_spellings_of_a_path_agree() {
        let want = vec![
            Seg::Field("gates".into()),
            Seg::Index(1),
            Seg::Field("colour".into()),
        ];
        for p in ["gates[1].colour", "gates.1.colour", "gates__1__colour"] {
            assert_eq!(parse_path(p).unwrap(), want, "{p}");
        }
        assert_eq!(parse_path("timing.").unwrap_err(), PathError::EmptyField);
        assert!(
            parse_path("1.x")
                .unwrap_err()
                .to_string()
                .contains("not a field name")
        );
        assert_eq!(
            parse_path("a[x]").unwrap_err(),
            PathError::NotIndex("x".into())
        );
    }

    /// The rules' crowd settings, left out of the canonical RON while they hold their defaults,
    /// can be overridden by path inside a rule the scenario already sets.
    #[test]
    fn the_crowd_settings_override_by_path_inside_set_rules() {
        use crate::scenario::overrides::apply_ron_overrides;
        use crate::scenario::{EvasionConfig, LidarCheckConfig};
        let mut s = Scenario::bundled("factory").unwrap();
        s.safety.evasion = Some(EvasionConfig::default());
        s.safety.lidar_check = Some(LidarCheckConfig::default());
        let pairs = [
            ("safety.evasion.escape_speed", "0.75"),
            ("safety.lidar_check.way_horizon_s", "Some(1.5)"),
            ("safety.lidar_check.way_clearance_m", "0.2"),
            ("safety.evasion.enough_clearance_m", "Some(0.3)"),
            ("safety.turn_while_braking", "true"),
        ]
        .map(|(p, v)| (p.to_string(), v.to_string()));
        let o = apply_ron_overrides(&s, &pairs).unwrap();
        assert!(o.safety.turn_while_braking);
        let evasion = o.safety.evasion.unwrap();
        assert_eq!(evasion.escape_speed, 0.75);
        assert_eq!(evasion.enough_clearance_m, Some(0.3));
        let check = o.safety.lidar_check.unwrap();
        assert_eq!(check.way_horizon_s, Some(1.5));
        assert_eq!(check.way_clearance_m, 0.2);
    }

    /// Every field a scenario can hold is in the override base of a scenario that leaves it at
    /// its default, so it can be overridden by path: a new field that is skipped while it holds
    /// its default must be added to `override_base`, or this fails naming it.
    #[test]
    fn every_field_a_scenario_can_hold_is_in_the_override_base() {
        use crate::scenario::{
            Appearance, BodyShape, EvasionConfig, LidarCheckConfig, LidarConfig, SeparationConfig,
        };
        let plain = Scenario::bundled("factory").unwrap();
        let mut full = plain.clone();
        full.sensors.lidar = Some(LidarConfig::default());
        full.safety.separation = Some(SeparationConfig::default());
        full.safety.evasion = Some(EvasionConfig {
            escape_speed: 0.75,
            enough_clearance_m: Some(0.3),
            ..EvasionConfig::default()
        });
        full.safety.turn_while_braking = true;
        full.safety.lidar_check = Some(LidarCheckConfig {
            way_horizon_s: Some(1.5),
            way_clearance_m: 0.25,
            ..LidarCheckConfig::default()
        });
        full.safety.confirm_frames = 3;
        full.safety.range_check = true;
        full.reward.person_intrusion = 1.0;
        full.reward.personal_space_m = 0.8;
        full.people.appearance = Appearance {
            body: BodyShape::Human,
            ..Appearance::default()
        };
        full.metrics.nav = !full.metrics.nav;
        // Not overridable by path on purpose: digests are filled by pinning a file, and a
        // distribution's sections (`variation`, `generator`) make another kind of scenario.
        let exempt = [
            "variation",
            "generator",
            "safety.detector_digest",
            "map.digest",
        ];
        let base = override_base(&plain);
        let mut missing = Vec::new();
        fn walk(
            full: &Value,
            base: &Value,
            path: &str,
            exempt: &[&str],
            missing: &mut Vec<String>,
        ) {
            let (Value::Object(f), Value::Object(b)) = (full, base) else {
                return;
            };
            for (key, value) in f {
                let here = if path.is_empty() {
                    key.clone()
                } else {
                    format!("{path}.{key}")
                };
                match b.get(key) {
                    None if !exempt.contains(&here.as_str()) => missing.push(here),
                    None => {}
                    Some(inner) => walk(value, inner, &here, exempt, missing),
                }
            }
        }
        walk(
            &serde_json::to_value(&full).unwrap(),
            &base,
            "",
            &exempt,
            &mut missing,
        );
        assert!(
            missing.is_empty(),
            "fields missing from override_base: {missing:?}"
        );
    }
}
