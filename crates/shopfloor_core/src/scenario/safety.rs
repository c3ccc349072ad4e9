//! Scenario section for the safety arbiter (implemented in `shopfloor_safety`).

use serde::{Deserialize, Serialize};

/// The safety arbiter: brakes the robot while a person is detected near it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SafetyConfig {
    /// Which detector drives the arbiter (default `Off`).
    #[serde(default)]
    pub mode: SafetyMode,
    /// Brake when the person probability is above this (default 0.5).
    #[serde(default = "default_threshold")]
    pub threshold: f32,
    /// Release when the probability falls below this; `None` uses `threshold` (no hysteresis).
    #[serde(default)]
    pub release_threshold: Option<f32>,
    /// A person counts as near within this distance of the camera, metres (default 2).
    #[serde(default = "default_near")]
    pub near_distance: f64,
}

/// Which detector drives the arbiter.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum SafetyMode {
    /// No arbiter: the policy's command is final.
    #[default]
    Off,
    /// Ground truth: a person visible in the camera within `near_distance` (for ablations).
    Oracle,
    /// A trained detector checkpoint (path to its `.safetensors` file).
    Detector(String),
}

fn default_threshold() -> f32 {
    0.5
}
fn default_near() -> f64 {
    2.0
}

impl Default for SafetyConfig {
    fn default() -> Self {
        Self {
            mode: SafetyMode::Off,
            threshold: default_threshold(),
            release_threshold: None,
            near_distance: default_near(),
        }
    }
}
