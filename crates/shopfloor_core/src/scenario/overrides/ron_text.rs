//! The RON front end of the override engine, as experiment arms write overrides:
//! `"people.count": 3`, `"sensors.gps.noise_std": 0.5`, `"gates[1].colour": (1.0, 1.0, 1.0)`,
//! `"observation.vector": [Heading, GateRange]`, `"robot.start": Pose(position: (1.0, 1.0), heading_deg: 0.0)`.
//!
//! The scenario is serialised to a JSON value (every default written out) and deserialised again
//! through a deserializer that, at each overridden path, reads the override's RON text instead,
//! typed by the field it lands in. So values are written exactly as in a scenario file (enums by
//! variant name, `Some(..)` for options), a wrong type is an error that names the override, and an
//! unknown path lists the fields that exist. The result is validated again by the caller.

use std::collections::BTreeMap;
use std::fmt;

use serde::de::{self, DeserializeSeed, MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer};
use serde_json::Value;

use super::OverrideError;
use super::path::{Seg, check_exists, describe, open_plugin_section, override_base, parse_path};
use crate::scenario::Scenario;

/// Overridden paths as a tree.
#[derive(Debug)]
enum Patch<'a> {
    Leaf { path: &'a str, ron: &'a str },
    Node(BTreeMap<Seg, Patch<'a>>),
}

fn insert<'a>(
    node: &mut BTreeMap<Seg, Patch<'a>>,
    segs: &[Seg],
    path: &'a str,
    ron: &'a str,
) -> Result<(), String> {
    let (first, rest) = segs.split_first().expect("paths are never empty");
    if rest.is_empty() {
        if node.contains_key(first) {
            return Err("another override sets this field or one inside it".into());
        }
        node.insert(first.clone(), Patch::Leaf { path, ron });
        return Ok(());
    }
    match node
        .entry(first.clone())
        .or_insert_with(|| Patch::Node(BTreeMap::new()))
    {
        Patch::Node(children) => insert(children, rest, path, ron),
        Patch::Leaf { path: other, .. } => Err(format!(
            "`{other}` already overrides a field containing this one"
        )),
    }
}

/// Applies `overrides` (path, RON text) to a scenario. The result is not validated.
pub fn apply_ron_overrides(
    scenario: &Scenario,
    overrides: &[(String, String)],
) -> Result<Scenario, OverrideError> {
    if overrides.is_empty() {
        return Ok(scenario.clone());
    }
    let mut base = override_base(scenario);
    let mut root = BTreeMap::new();
    for (path, ron) in overrides {
        let fail = |message: &dyn std::fmt::Display| OverrideError::path(path, message);
        let segs = parse_path(path).map_err(|e| fail(&e))?;
        open_plugin_section(&mut base, &segs).map_err(|e| fail(&e))?;
        check_exists(&base, &segs).map_err(|e| fail(&e))?;
        insert(&mut root, &segs, path, ron).map_err(|e| fail(&e))?;
    }
    let root = Patch::Node(root);
    let mut patched = Scenario::deserialize(PatchDe {
        json: &base,
        patch: Some(&root),
    })
    .map_err(|e| match e {
        PatchError::Override { path, message } => OverrideError::Path { path, message },
        PatchError::Other(message) => OverrideError::Path {
            path: overrides
                .iter()
                .map(|(p, _)| p.as_str())
                .collect::<Vec<_>>()
                .join(", "),
            message,
        },
    })?;
    super::carry_map(scenario, &mut patched)?;
    Ok(patched)
}

/// Error of the patching deserializer; remembers which override failed.
#[derive(Debug)]
enum PatchError {
    Override { path: String, message: String },
    Other(String),
}

impl fmt::Display for PatchError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PatchError::Override { path, message } => write!(f, "override `{path}`: {message}"),
            PatchError::Other(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for PatchError {}

impl de::Error for PatchError {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        PatchError::Other(msg.to_string())
    }
}

fn json_err(e: serde_json::Error) -> PatchError {
    PatchError::Other(e.to_string())
}

/// A JSON value, with the overrides below it.
struct PatchDe<'de> {
    json: &'de Value,
    patch: Option<&'de Patch<'de>>,
}

/// Deserialises one override's RON text with whatever the target type asks for.
fn ron_leaf<'de, T>(
    path: &str,
    ron: &'de str,
    f: impl FnOnce(&mut ron::Deserializer<'de>) -> Result<T, ron::Error>,
) -> Result<T, PatchError> {
    let fail = |message: String| PatchError::Override {
        path: path.to_string(),
        message,
    };
    let mut de = ron::Deserializer::from_str(ron).map_err(|e| fail(e.to_string()))?;
    let value = f(&mut de).map_err(|e| fail(format!("{e} (value: `{}`)", ron.trim())))?;
    de.end()
        .map_err(|e| fail(format!("{e} after the value `{}`", ron.trim())))?;
    Ok(value)
}

macro_rules! forward {
    ($($method:ident)*) => {
        $(
            fn $method<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, PatchError> {
                match self.patch {
                    None => self.json.$method(visitor).map_err(json_err),
                    Some(Patch::Leaf { path, ron }) => ron_leaf(path, ron, |de| de.$method(visitor)),
                    Some(Patch::Node(_)) => self.node(visitor),
                }
            }
        )*
    };
}

impl<'de> PatchDe<'de> {
    /// A section or list with overrides inside.
    fn node<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, PatchError> {
        let Some(Patch::Node(children)) = self.patch else {
            unreachable!("node() is only called on nodes")
        };
        match self.json {
            Value::Object(map) => visitor.visit_map(NodeMap {
                iter: map.iter(),
                children,
                value: None,
            }),
            Value::Array(items) => visitor.visit_seq(NodeSeq {
                iter: items.iter().enumerate(),
                children,
            }),
            other => Err(PatchError::Other(format!(
                "cannot override inside {}",
                describe(other)
            ))),
        }
    }
}

impl<'de> Deserializer<'de> for PatchDe<'de> {
    type Error = PatchError;

    forward! {
        deserialize_any deserialize_bool deserialize_i8 deserialize_i16 deserialize_i32
        deserialize_i64 deserialize_u8 deserialize_u16 deserialize_u32 deserialize_u64
        deserialize_f32 deserialize_f64 deserialize_char deserialize_str deserialize_string
        deserialize_bytes deserialize_byte_buf deserialize_unit deserialize_seq deserialize_map
        deserialize_identifier deserialize_ignored_any
    }

    fn deserialize_option<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, PatchError> {
        match self.patch {
            None => self.json.deserialize_option(visitor).map_err(json_err),
            Some(Patch::Leaf { path, ron }) => {
                ron_leaf(path, ron, |de| de.deserialize_option(visitor))
            }
            // Paths were checked to exist, so a patched option is `Some`.
            Some(Patch::Node(_)) => visitor.visit_some(self),
        }
    }

    fn deserialize_unit_struct<V: Visitor<'de>>(
        self,
        name: &'static str,
        visitor: V,
    ) -> Result<V::Value, PatchError> {
        match self.patch {
            None => self
                .json
                .deserialize_unit_struct(name, visitor)
                .map_err(json_err),
            Some(Patch::Leaf { path, ron }) => {
                ron_leaf(path, ron, |de| de.deserialize_unit_struct(name, visitor))
            }
            Some(Patch::Node(_)) => self.node(visitor),
        }
    }

    fn deserialize_newtype_struct<V: Visitor<'de>>(
        self,
        name: &'static str,
        visitor: V,
    ) -> Result<V::Value, PatchError> {
        match self.patch {
            None => self
                .json
                .deserialize_newtype_struct(name, visitor)
                .map_err(json_err),
            Some(Patch::Leaf { path, ron }) => {
                ron_leaf(path, ron, |de| de.deserialize_newtype_struct(name, visitor))
            }
            Some(Patch::Node(_)) => visitor.visit_newtype_struct(self),
        }
    }

    fn deserialize_tuple<V: Visitor<'de>>(
        self,
        len: usize,
        visitor: V,
    ) -> Result<V::Value, PatchError> {
        match self.patch {
            None => self.json.deserialize_tuple(len, visitor).map_err(json_err),
            Some(Patch::Leaf { path, ron }) => {
                ron_leaf(path, ron, |de| de.deserialize_tuple(len, visitor))
            }
            Some(Patch::Node(_)) => self.node(visitor),
        }
    }

    fn deserialize_tuple_struct<V: Visitor<'de>>(
        self,
        name: &'static str,
        len: usize,
        visitor: V,
    ) -> Result<V::Value, PatchError> {
        match self.patch {
            None => self
                .json
                .deserialize_tuple_struct(name, len, visitor)
                .map_err(json_err),
            Some(Patch::Leaf { path, ron }) => ron_leaf(path, ron, |de| {
                de.deserialize_tuple_struct(name, len, visitor)
            }),
            Some(Patch::Node(_)) => self.node(visitor),
        }
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        name: &'static str,
        fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, PatchError> {
        match self.patch {
            None => self
                .json
                .deserialize_struct(name, fields, visitor)
                .map_err(json_err),
            Some(Patch::Leaf { path, ron }) => {
                ron_leaf(path, ron, |de| de.deserialize_struct(name, fields, visitor))
            }
            Some(Patch::Node(_)) => self.node(visitor),
        }
    }

    fn deserialize_enum<V: Visitor<'de>>(
        self,
        name: &'static str,
        variants: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, PatchError> {
        match self.patch {
            None => self
                .json
                .deserialize_enum(name, variants, visitor)
                .map_err(json_err),
            Some(Patch::Leaf { path, ron }) => {
                ron_leaf(path, ron, |de| de.deserialize_enum(name, variants, visitor))
            }
            Some(Patch::Node(children)) => {
                let inner: Vec<String> = children.keys().map(Seg::to_string).collect();
                Err(PatchError::Other(format!(
                    "cannot override a field inside the `{name}` value ({}): override the whole value",
                    inner.join(", ")
                )))
            }
        }
    }
}

struct NodeMap<'de> {
    iter: serde_json::map::Iter<'de>,
    children: &'de BTreeMap<Seg, Patch<'de>>,
    value: Option<(&'de Value, Option<&'de Patch<'de>>)>,
}

impl<'de> MapAccess<'de> for NodeMap<'de> {
    type Error = PatchError;

    fn next_key_seed<K: DeserializeSeed<'de>>(
        &mut self,
        seed: K,
    ) -> Result<Option<K::Value>, PatchError> {
        match self.iter.next() {
            Some((key, value)) => {
                self.value = Some((value, self.children.get(&Seg::Field(key.clone()))));
                let de = de::value::BorrowedStrDeserializer::<PatchError>::new(key.as_str());
                seed.deserialize(de).map(Some)
            }
            None => Ok(None),
        }
    }

    fn next_value_seed<V: DeserializeSeed<'de>>(
        &mut self,
        seed: V,
    ) -> Result<V::Value, PatchError> {
        let (json, patch) = self
            .value
            .take()
            .ok_or_else(|| PatchError::Other("value asked before its key".into()))?;
        seed.deserialize(PatchDe { json, patch })
    }
}

struct NodeSeq<'de> {
    iter: std::iter::Enumerate<std::slice::Iter<'de, Value>>,
    children: &'de BTreeMap<Seg, Patch<'de>>,
}

impl<'de> SeqAccess<'de> for NodeSeq<'de> {
    type Error = PatchError;

    fn next_element_seed<T: DeserializeSeed<'de>>(
        &mut self,
        seed: T,
    ) -> Result<Option<T::Value>, PatchError> {
        match self.iter.next() {
            Some((i, json)) => seed
                .deserialize(PatchDe {
                    json,
                    patch: self.children.get(&Seg::Index(i)),
                })
                .map(Some),
            None => Ok(None),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{SafetyMode, Start, VectorField};

    fn factory() -> Scenario {
        Scenario::bundled("factory").unwrap()
    }

    fn ov(pairs: &[(&str, &str)]) -> Vec<(String, String)> {
        pairs
            .iter()
            .map(|(p, v)| (p.to_string(), v.to_string()))
            .collect()
    }

    #[test]
    fn no_overrides_is_identity() {
        let s = factory();
        let same = apply_ron_overrides(&s, &ov(&[("seed", "0")])).unwrap();
        assert_eq!(same, s);
        assert_eq!(same.content_hash(), s.content_hash());
    }

    #[test]
    fn scalars_lists_enums_and_options() {
        let s = factory();
        let o = apply_ron_overrides(
            &s,
            &ov(&[
                ("people.count", "3"),
                ("sensors.gps.noise_std", "0.5"),
                ("gates[1].colour", "(1.0, 0.0, 0.0)"),
                ("observation.vector", "[Heading, GateRange]"),
                (
                    "robot.start",
                    "Pose(position: (2.0, 2.0), heading_deg: 10.0)",
                ),
                ("safety.mode", "Detector(\"d.safetensors\")"),
                ("safety.release_threshold", "Some(0.3)"),
            ]),
        )
        .unwrap();
        assert_eq!(o.people.count, 3);
        assert_eq!(o.sensors.gps.noise_std, 0.5);
        assert_eq!(o.gates[1].colour.to_array(), [1.0, 0.0, 0.0]);
        assert_eq!(o.gates[0], s.gates[0]);
        assert_eq!(
            o.observation.vector,
            vec![VectorField::Heading, VectorField::GateRange]
        );
        assert!(matches!(o.robot.start, Start::Pose { heading_deg, .. } if heading_deg == 10.0));
        assert_eq!(o.safety.mode, SafetyMode::Detector("d.safetensors".into()));
        assert_eq!(o.safety.release_threshold, Some(0.3));
        // Untouched fields keep their values.
        assert_eq!(o.obstacles, s.obstacles);
        assert_eq!(o.timing, s.timing);
    }

    #[test]
    fn errors_name_the_override() {
        let s = factory();
        let cases = [
            (("people.cont", "3"), "no field `cont`"),
            (("people.count", "\"many\""), "people.count"),
            (("people.count", "3 4"), "after the value"),
            (("gates[9].colour", "(1.0, 0.0, 0.0)"), "index 9"),
            (("safety.mode", "Sometimes"), "Sometimes"),
            (("safety.release_threshold.x", "1"), "is None"),
            (("people..count", "1"), "empty field name"),
            (("robot.start.min", "(0.0, 0.0)"), "no field `min`"),
        ];
        for ((path, value), needle) in cases {
            let e = apply_ron_overrides(&s, &ov(&[(path, value)])).unwrap_err();
            assert!(
                matches!(&e, OverrideError::Path { path: p, .. } if p == path),
                "{e}"
            );
            assert!(e.to_string().contains(needle), "{path}: {e}");
        }
        let corridor = Scenario::bundled("corridor").unwrap();
        let e = apply_ron_overrides(&corridor, &ov(&[("robot.start.Region.min", "(0.0, 0.0)")]))
            .unwrap_err();
        assert!(e.to_string().contains("inside the `Start` value"), "{e}");
    }

    #[test]
    fn overlapping_overrides_are_rejected() {
        let e = apply_ron_overrides(
            &factory(),
            &ov(&[("people", "(count: 2)"), ("people.count", "3")]),
        )
        .unwrap_err();
        assert!(e.to_string().contains("already overrides"), "{e}");
    }

    #[test]
    fn a_whole_section_takes_its_defaults() {
        let o = apply_ron_overrides(
            &factory(),
            &ov(&[("people", "(count: 2, model: \"worker\")")]),
        )
        .unwrap();
        assert_eq!(o.people.count, 2);
        assert_eq!(o.people.model, "worker");
        assert_eq!(o.people.radius, 0.25);
    }
}
