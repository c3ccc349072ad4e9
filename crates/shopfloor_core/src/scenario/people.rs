//! Scenario sections for people walking on the floor (models in `shopfloor_core::people`
//! and in outside plugins such as `shopfloor_social_force`).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::{Appearance, Rgb, Xy};

/// People walking on the floor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PeopleConfig {
    /// How many people (default 0).
    #[serde(default)]
    pub count: u32,
    /// Motion model by name: `random_walk` (default), `worker`, or one a plugin registers
    /// (`social_force` from `shopfloor_social_force`).
    #[serde(default = "default_model")]
    pub model: String,
    /// Rectangles people spawn in; empty means anywhere in free space.
    #[serde(default)]
    pub spawn_regions: Vec<Region>,
    /// Walking speed range, m/s (default 0.4 to 1.2).
    #[serde(default = "default_speed")]
    pub speed: (f64, f64),
    /// Pause range at each waypoint, seconds (default 0 to 2).
    #[serde(default = "default_pause")]
    pub pause_s: (f64, f64),
    /// Body radius, metres (default 0.25).
    #[serde(default = "default_radius")]
    pub radius: f64,
    /// Body height, metres (default 1.75).
    #[serde(default = "default_height")]
    pub height: f64,
    /// Colour of `Cylinder` bodies seen by the camera (`appearance.body: Human` draws clothing
    /// from `appearance.clothing` instead).
    #[serde(default = "default_colour")]
    pub colour: Rgb,
    /// How the camera sees people: plain cylinders (default) or human silhouettes with drawn
    /// sizes and colours (skipped when default, so scenarios without it serialise and hash as
    /// before it existed).
    #[serde(default, skip_serializing_if = "Appearance::is_default")]
    pub appearance: Appearance,
    /// People never spawn closer than this to the robot's start, metres (default 2).
    #[serde(default = "default_clearance")]
    pub start_clearance: f64,
    /// Model parameters by name; each model documents its own and their defaults.
    #[serde(default)]
    pub params: BTreeMap<String, f64>,
}

/// An axis-aligned rectangle on the floor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Region {
    /// Lower corner, metres.
    pub min: Xy,
    /// Upper corner, metres.
    pub max: Xy,
}

fn default_model() -> String {
    "random_walk".into()
}
fn default_speed() -> (f64, f64) {
    (0.4, 1.2)
}
fn default_pause() -> (f64, f64) {
    (0.0, 2.0)
}
fn default_radius() -> f64 {
    0.25
}
fn default_height() -> f64 {
    1.75
}
fn default_colour() -> Rgb {
    Rgb(0.95, 0.75, 0.2)
}
fn default_clearance() -> f64 {
    2.0
}

impl Default for PeopleConfig {
    fn default() -> Self {
        Self {
            count: 0,
            model: default_model(),
            spawn_regions: Vec::new(),
            speed: default_speed(),
            pause_s: default_pause(),
            radius: default_radius(),
            height: default_height(),
            colour: default_colour(),
            appearance: Appearance::default(),
            start_clearance: default_clearance(),
            params: BTreeMap::new(),
        }
    }
}
