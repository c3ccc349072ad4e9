//! The scenario's `map` field: a ROS map_server map whose occupied cells become static solids,
//! and its loading (resolved against the scenario file's folder, digest checked).
//!
//! A loaded map keeps its cells and boxes beside the serialised fields. Loading rewrites `yaml`
//! to the absolute path and fills `digest` (SHA-256 of the YAML and image bytes), so the
//! scenario's RON (what experiment manifests store) loads again from a string and fails with a
//! clear message when the files moved or changed; `Scenario::content_hash` leaves the path out
//! and hashes the digest, so the identity follows the map's content, not how its path is spelled.

use std::path::Path;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::schema::{Rgb, default_wall_colour};
use crate::ros_map::{MapGrid, UnknownCells, load_map};

/// A ROS map as part of the static world.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapConfig {
    /// The map_server YAML file, relative to the scenario file (absolute once loaded).
    pub yaml: String,
    /// Height of the solids made from occupied cells, metres (default 2.0).
    #[serde(default = "default_map_height")]
    pub height: f64,
    /// Their colour (default the wall colour).
    #[serde(default = "default_wall_colour")]
    pub colour: Rgb,
    /// What unknown cells become (default `Occupied`).
    #[serde(default)]
    pub unknown: UnknownCells,
    /// The map files' digest; filled when the map is loaded, checked when given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub digest: Option<String>,
    #[serde(skip)]
    grid: Option<Arc<MapGrid>>,
}

fn default_map_height() -> f64 {
    2.0
}

/// Equal when the serialised fields are (the digest stands for the loaded cells).
impl PartialEq for MapConfig {
    fn eq(&self, other: &Self) -> bool {
        self.yaml == other.yaml
            && self.height == other.height
            && self.colour == other.colour
            && self.unknown == other.unknown
            && self.digest == other.digest
    }
}

impl MapConfig {
    /// A map config for `yaml` with the default height, colour and unknown rule, not loaded.
    pub fn new(yaml: impl Into<String>) -> Self {
        Self {
            yaml: yaml.into(),
            height: default_map_height(),
            colour: default_wall_colour(),
            unknown: UnknownCells::default(),
            digest: None,
            grid: None,
        }
    }

    /// The loaded map, once [`MapConfig::load`] ran.
    pub fn grid(&self) -> Option<&MapGrid> {
        self.grid.as_deref()
    }

    /// Loads the map files, resolving a relative `yaml` against `base` (the scenario file's
    /// folder; `None` for a scenario read from a string). On success `yaml` is absolute and
    /// `digest` set. The error is `(field, message)`.
    pub fn load(&mut self, base: Option<&Path>) -> Result<(), (String, String)> {
        let given = Path::new(&self.yaml);
        let joined = if given.is_absolute() {
            given.to_path_buf()
        } else if let Some(dir) = base {
            dir.join(given)
        } else {
            return Err((
                "map.yaml".into(),
                format!(
                    "the relative path `{}` needs a scenario file to resolve against, but this \
                     scenario was read from a string: give an absolute path or load the \
                     scenario with Scenario::from_path",
                    self.yaml
                ),
            ));
        };
        let path = std::path::absolute(&joined).unwrap_or(joined);
        let grid =
            load_map(&path, self.unknown).map_err(|e| ("map.yaml".to_string(), e.to_string()))?;
        if let Some(expected) = &self.digest
            && *expected != grid.digest
        {
            return Err((
                "map.digest".into(),
                format!(
                    "the map files {} (and its image) now hash to {}, not {expected}: the map \
                     changed since this scenario was recorded",
                    path.display(),
                    grid.digest
                ),
            ));
        }
        self.yaml = path.display().to_string();
        self.digest = Some(grid.digest.clone());
        self.grid = Some(Arc::new(grid));
        Ok(())
    }

    /// Takes the loaded map of `from` when it describes the same files and rule (after
    /// overrides re-read a scenario); true when it did.
    pub fn adopt(&mut self, from: &MapConfig) -> bool {
        if self.grid.is_none()
            && from.grid.is_some()
            && self.yaml == from.yaml
            && self.unknown == from.unknown
            && self.digest == from.digest
        {
            self.grid = from.grid.clone();
        }
        self.grid.is_some()
    }

    /// The form hashed by `Scenario::content_hash`: the path left out, the digest kept.
    pub fn canonical(&self) -> Self {
        let mut c = self.clone();
        if c.digest.is_some() {
            c.yaml = String::new();
        }
        c
    }
}
