//! The `people.appearance` section: how the camera sees people. `Cylinder` (the default, the
//! paper's plain bodies in `people.colour`) or `Human`: legs, torso, arms, neck and head as
//! separate prisms with a walking gait, sizes and clothing and skin colours drawn per person
//! and episode from the ranges here (the drawing is in `shopfloor_core::person_look`).

use serde::{Deserialize, Serialize};

use super::Rgb;

/// How people look to the camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Appearance {
    /// The body the camera renders (default `Cylinder`).
    #[serde(default)]
    pub body: BodyShape,
    /// Standing height of a `Human`, metres, drawn per person (default 1.55 to 1.95).
    #[serde(default = "default_height")]
    pub height_m: (f64, f64),
    /// Shoulder width of a `Human` (arm to arm), metres, drawn per person (default 0.36 to
    /// 0.46); at most the body's diameter `2 people.radius` less 2 cm, so the camera never shows
    /// anything the physics body does not hold.
    #[serde(default = "default_shoulder")]
    pub shoulder_m: (f64, f64),
    /// Clothing colours of a `Human` (top and trousers drawn independently).
    #[serde(default)]
    pub clothing: Clothing,
    /// Skin tones of a `Human`, one drawn per person (default six tones from light to dark).
    #[serde(default = "default_skin")]
    pub skin: Vec<Rgb>,
}

/// The body the camera renders.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum BodyShape {
    /// One upright cylinder of `people.radius` and `people.height` in `people.colour`.
    #[default]
    Cylinder,
    /// Legs, torso, arms, neck and head as separate prisms, legs and arms swinging as the
    /// person walks.
    Human,
}

/// Clothing colours: drawn in HSV from the ranges, or pinned for everyone.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Clothing {
    /// Hue ranges in degrees within `[0, 360]`, drawn uniformly over their union (default the
    /// whole circle). Leaving a band out of training and testing on it is how the shipped
    /// detector is checked for colour-independence (docs/safety.md).
    #[serde(default = "default_hues")]
    pub hue_deg: Vec<(f64, f64)>,
    /// Saturation range in `[0, 1]` (default 0 to 0.9: greys to strong colours).
    #[serde(default = "default_saturation")]
    pub saturation: (f64, f64),
    /// Value (brightness) range in `[0, 1]` (default 0.15 to 0.95).
    #[serde(default = "default_value")]
    pub value: (f64, f64),
    /// Everyone wears these (top, trousers) instead of drawn colours.
    #[serde(default)]
    pub pinned: Option<(Rgb, Rgb)>,
}

fn default_height() -> (f64, f64) {
    (1.55, 1.95)
}
fn default_shoulder() -> (f64, f64) {
    (0.36, 0.46)
}
fn default_hues() -> Vec<(f64, f64)> {
    vec![(0.0, 360.0)]
}
fn default_saturation() -> (f64, f64) {
    (0.0, 0.9)
}
fn default_value() -> (f64, f64) {
    (0.15, 0.95)
}
/// Skin tones from light to dark (sRGB reflectances of the Fitzpatrick-like scale).
fn default_skin() -> Vec<Rgb> {
    vec![
        Rgb(0.96, 0.84, 0.74),
        Rgb(0.90, 0.72, 0.58),
        Rgb(0.80, 0.60, 0.45),
        Rgb(0.65, 0.45, 0.30),
        Rgb(0.48, 0.32, 0.21),
        Rgb(0.30, 0.20, 0.14),
    ]
}

impl Default for Clothing {
    fn default() -> Self {
        Self {
            hue_deg: default_hues(),
            saturation: default_saturation(),
            value: default_value(),
            pinned: None,
        }
    }
}

impl Default for Appearance {
    fn default() -> Self {
        Self {
            body: BodyShape::default(),
            height_m: default_height(),
            shoulder_m: default_shoulder(),
            clothing: Clothing::default(),
            skin: default_skin(),
        }
    }
}

impl Appearance {
    /// Whether every field holds its default.
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// Whether people are rendered as humans.
    pub fn is_human(&self) -> bool {
        self.body == BodyShape::Human
    }
}
