//! The observation spec: which image and which non-visual readings the policy sees.

use std::collections::BTreeSet;
use std::fmt;
use std::sync::Mutex;

use serde::de::{self, EnumAccess, VariantAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// What the policy observes: an optional image stack and a vector of named readings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObservationSpec {
    /// Include the camera's depth-shaded image stack `[stack, height, width]` (default true).
    #[serde(default = "yes")]
    pub image: bool,
    /// The non-visual readings, concatenated in this order.
    #[serde(default = "default_vector")]
    pub vector: Vec<VectorField>,
    /// Where pose-derived fields come from (default `Gps`: raw fix and integrated gyro).
    #[serde(default)]
    pub pose_source: PoseSource,
}

fn yes() -> bool {
    true
}

/// The default vector: position, heading, yaw rate, wheel speeds, next gate, gate range.
pub fn default_vector() -> Vec<VectorField> {
    vec![
        VectorField::Position,
        VectorField::Heading,
        VectorField::YawRate,
        VectorField::WheelSpeeds,
        VectorField::NextGate,
        VectorField::GateRange,
    ]
}

impl Default for ObservationSpec {
    fn default() -> Self {
        Self {
            image: true,
            vector: default_vector(),
            pose_source: PoseSource::default(),
        }
    }
}

/// The name of one group of readings in the observation vector, as a scenario file spells it
/// (`Position`, `GateRange`, or a plugin's `Clearance`). What a name means (its width, element
/// names, bounds and values) is registered by a plugin with
/// `SimBuilder::register_observation_field`; the built-in fields are registered by
/// `shopfloor_core::observation::BuiltinFieldsPlugin` and documented in
/// `shopfloor_core::observation::builtin`. A name is checked against the registry when the
/// environment is built, so a scenario may name a field a plugin provides.
///
/// It serialises as a bare identifier, exactly as the closed enum it replaces did, so scenario
/// files, `Scenario::to_ron` and `Scenario::content_hash` are unchanged. Names read from files
/// are interned (kept for the life of the process), which makes the type `Copy`.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct VectorField(&'static str);

/// The built-in fields' names, spelled (and so named) as scenario files write them.
#[allow(non_upper_case_globals)]
impl VectorField {
    /// 2 values: x / floor width and y / floor depth, clamped to `[0, 1]`.
    pub const Position: VectorField = VectorField("Position");
    /// 2 values: sin and cos of the heading, `[-1, 1]`.
    pub const Heading: VectorField = VectorField("Heading");
    /// 1 value: yaw rate / (2 max_speed / axle_length), clamped to `[-1, 1]`.
    pub const YawRate: VectorField = VectorField("YawRate");
    /// 2 values: left and right wheel rim speeds / max_speed, clamped to `[-1, 1]`.
    pub const WheelSpeeds: VectorField = VectorField("WheelSpeeds");
    /// `gates + 1` values: one-hot of the next gate's index; the last entry is "all passed".
    pub const NextGate: VectorField = VectorField("NextGate");
    /// 3 values: distance to the next gate's midpoint / floor diagonal (`[0, 1]`), and sin and cos
    /// of its bearing relative to the heading (`[-1, 1]`), from the pose source. Zeros when done.
    pub const GateRange: VectorField = VectorField("GateRange");
    /// 4 values: the pose in the next gate's frame: offset along the gate's forward axis
    /// (negative before it) and across it (toward the right post), each / [`GATE_FRAME_SCALE`]
    /// and clamped to `[-1, 1]`, and sin and cos of the heading relative to the forward axis
    /// (`[-1, 1]`), from the pose source. Zeros when done. Not in the paper: it tells the policy
    /// how the opening is oriented, which distance and bearing alone do not.
    pub const GateFrame: VectorField = VectorField("GateFrame");
    /// 10 values that mean the same on every floor: the due gate in the robot's frame: distance
    /// to its midpoint / [`GATE_AHEAD_RANGE`] (clamped to `[0, 1]`), sin and cos of its bearing
    /// relative to the heading, the opening between the posts / [`GATE_WIDTH_SCALE`] (`[0, 1]`),
    /// sin and cos of the gate's forward axis relative to the heading, and sin and cos of the
    /// bearings of its left and right posts. Zeros when done.
    pub const GateAhead: VectorField = VectorField("GateAhead");
    /// 10 values: [`VectorField::GateAhead`] for the gate after the due one; zeros when there is
    /// none.
    pub const GateAfter: VectorField = VectorField("GateAfter");
    /// 1 value: the fraction of the mission's gates not yet passed, `[0, 1]`.
    pub const GatesLeft: VectorField = VectorField("GatesLeft");
}

/// Distance that `GateAhead` and `GateAfter` scale by, metres.
pub const GATE_AHEAD_RANGE: f64 = 20.0;
/// Opening width that `GateAhead` and `GateAfter` scale by, metres.
pub const GATE_WIDTH_SCALE: f64 = 4.0;

impl VectorField {
    /// The fields that read the pose from `observation.pose_source`.
    pub const POSE_DERIVED: [VectorField; 6] = [
        VectorField::Position,
        VectorField::Heading,
        VectorField::GateRange,
        VectorField::GateFrame,
        VectorField::GateAhead,
        VectorField::GateAfter,
    ];

    /// A field name known at compile time, for a plugin's constant:
    /// `const CLEARANCE: VectorField = VectorField::named("Clearance");`. Panics (at compile
    /// time in a `const`) unless `name` is an identifier: ASCII letters, digits and `_`, not
    /// starting with a digit.
    pub const fn named(name: &'static str) -> Self {
        assert!(is_identifier(name), "a field name is an identifier");
        Self(name)
    }

    /// A field name read at run time; an error says why `name` is not an identifier.
    pub fn parse(name: &str) -> Result<Self, NotFieldName> {
        if is_identifier(name) {
            Ok(Self(intern(name)))
        } else {
            Err(NotFieldName(name.to_string()))
        }
    }

    /// The name as a scenario file writes it (`GateRange`).
    pub fn as_str(self) -> &'static str {
        self.0
    }

    /// The prefix of the field's element names: the name in snake case (`GateRange` ->
    /// `gate_range`, so its elements are `gate_range.distance`, ...).
    pub fn key(self) -> String {
        let mut key = String::with_capacity(self.0.len() + 4);
        let mut previous_lower = false;
        for c in self.0.chars() {
            if c.is_ascii_uppercase() && previous_lower {
                key.push('_');
            }
            previous_lower = c.is_ascii_lowercase() || c.is_ascii_digit();
            key.push(c.to_ascii_lowercase());
        }
        key
    }
}

const fn is_identifier(name: &str) -> bool {
    let bytes = name.as_bytes();
    if bytes.is_empty() || bytes[0].is_ascii_digit() {
        return false;
    }
    let mut i = 0;
    while i < bytes.len() {
        if !(bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
            return false;
        }
        i += 1;
    }
    true
}

/// The one `&'static str` of each distinct name read at run time.
fn intern(name: &str) -> &'static str {
    static NAMES: Mutex<BTreeSet<&'static str>> = Mutex::new(BTreeSet::new());
    let mut names = NAMES
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    if let Some(known) = names.get(name) {
        return known;
    }
    let leaked: &'static str = Box::leak(name.to_owned().into_boxed_str());
    names.insert(leaked);
    leaked
}

/// A name that cannot be an observation field's.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("`{0}` is not a field name: use ASCII letters, digits and `_`, not starting with a digit")]
pub struct NotFieldName(pub String);

impl fmt::Debug for VectorField {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.0)
    }
}

impl fmt::Display for VectorField {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.0)
    }
}

impl Serialize for VectorField {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        // A unit variant, as the enum this type replaces wrote it: `Position` in RON,
        // `"Position"` in JSON.
        serializer.serialize_unit_variant("VectorField", 0, self.0)
    }
}

impl<'de> Deserialize<'de> for VectorField {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_enum("VectorField", &[], FieldNameVisitor)
    }
}

/// Reads a field name from a unit variant (RON's `Position`) or a string (JSON's `"Position"`).
struct FieldNameVisitor;

impl<'de> Visitor<'de> for FieldNameVisitor {
    type Value = VectorField;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("an observation field name such as `Position`")
    }

    fn visit_str<E: de::Error>(self, name: &str) -> Result<VectorField, E> {
        VectorField::parse(name).map_err(E::custom)
    }

    fn visit_enum<A: EnumAccess<'de>>(self, data: A) -> Result<VectorField, A::Error> {
        let (name, variant) = data.variant::<Identifier>()?;
        variant.unit_variant()?;
        VectorField::parse(&name.0).map_err(de::Error::custom)
    }
}

/// A variant's name, read as an identifier (RON parses `Position` only that way).
struct Identifier(String);

impl<'de> Deserialize<'de> for Identifier {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct IdentifierVisitor;
        impl Visitor<'_> for IdentifierVisitor {
            type Value = Identifier;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an identifier")
            }
            fn visit_str<E: de::Error>(self, name: &str) -> Result<Identifier, E> {
                Ok(Identifier(name.to_string()))
            }
        }
        deserializer.deserialize_identifier(IdentifierVisitor)
    }
}

/// Metres per unit of `GateFrame`'s offsets: offsets beyond it read as ±1.
pub const GATE_FRAME_SCALE: f64 = 4.0;

/// Source of the pose used for `Position`, `Heading`, `GateRange` and `GateFrame`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum PoseSource {
    /// The raw GPS fix and the integrated gyro heading.
    #[default]
    Gps,
    /// The EKF estimate (needs `sensors.estimator.enabled`).
    Estimate,
    /// The ground-truth pose (an ablation: no noise at all).
    Truth,
}
