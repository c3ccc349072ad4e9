//! Scenario files: the RON schema of a world, loading with errors that name the file, line and
//! column, semantic validation that names the field, the bundled scenarios, and content hashes.
//!
//! ```
//! use shopfloor_core::scenario::Scenario;
//! let s = Scenario::bundled("factory").unwrap();
//! assert_eq!(s.gates.len(), 4);
//! ```

mod appearance;
pub mod distribution;
pub mod generator;
mod map;
mod metrics;
mod navigation;
mod observation;
pub mod overrides;
mod people;
mod safety;
mod schema;
mod sections;
mod sensors;
mod validate;

use std::fmt;
use std::path::Path;

pub use crate::ros_map::UnknownCells;
pub use appearance::{Appearance, BodyShape, Clothing};
pub use distribution::{DrawError, GateJitter, LAYOUT_STREAM, ObstacleJitter, Variation};
pub use generator::warehouse::Warehouse;
pub use generator::{Generator, Mixed};
pub use map::MapConfig;
pub use metrics::MetricsConfig;
pub use navigation::{NavigationConfig, ReplanConfig, RouteConfig, RoutePose};
pub use observation::{
    GATE_AHEAD_RANGE, GATE_FRAME_SCALE, GATE_WIDTH_SCALE, NotFieldName, ObservationSpec,
    PoseSource, VectorField, default_vector,
};
pub use people::{PeopleConfig, PersonFlow, PersonRoute, Region, RouteMode, Waypoint};
pub use safety::{
    EvasionConfig, LidarCheckConfig, PinError, SafetyConfig, SafetyMode, SeparationConfig,
    SeparationTarget, sha256_file,
};
pub use schema::*;
pub use sections::{PluginSection, SectionAt};
pub use sensors::{
    CameraConfig, EncoderConfig, EstimatorConfig, GpsConfig, GpsDropout, ImuConfig, LIDAR_FIELD,
    LidarConfig, SensorsConfig,
};
pub use validate::{range_issue, validate};

use sha2::{Digest, Sha256};

/// The scenarios shipped inside the binary, by name.
pub const BUNDLED: &[(&str, &str)] = &[
    ("factory", include_str!("../../../../scenarios/factory.ron")),
    (
        "factory_people",
        include_str!("../../../../scenarios/factory_people.ron"),
    ),
    (
        "corridor",
        include_str!("../../../../scenarios/corridor.ron"),
    ),
    (
        "factory_lidar",
        include_str!("../../../../scenarios/factory_lidar.ron"),
    ),
    (
        "procedural",
        include_str!("../../../../scenarios/procedural.ron"),
    ),
    (
        "warehouse",
        include_str!("../../../../scenarios/warehouse.ron"),
    ),
    ("mixed", include_str!("../../../../scenarios/mixed.ron")),
    (
        "shift_change_flows",
        include_str!("../../../../scenarios/shift_change_flows.ron"),
    ),
    (
        "shift_change_groups",
        include_str!("../../../../scenarios/shift_change_groups.ron"),
    ),
];

/// One semantic problem in a scenario, with the path of the field it is about.
#[derive(Debug, Clone, PartialEq)]
pub struct Issue {
    /// Field path, e.g. `gates[1].posts.0`.
    pub field: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl fmt::Display for Issue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.field, self.message)
    }
}

/// Why a scenario could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("{origin}: cannot read scenario: {source}")]
    Io {
        /// The path.
        origin: String,
        /// The cause.
        source: std::io::Error,
    },
    /// RON syntax or schema error (typo, wrong type, missing field).
    #[error(transparent)]
    Parse(#[from] crate::ron_file::RonParseError),
    /// The file parsed but describes an impossible world.
    #[error("{origin}: invalid scenario:\n{}", issues.iter().map(|i| format!("  - {i}")).collect::<Vec<_>>().join("\n"))]
    Invalid {
        /// File path or bundled name.
        origin: String,
        /// Every problem found.
        issues: Vec<Issue>,
    },
    /// A name that is neither a file nor a bundled scenario.
    #[error("no scenario file or bundled scenario named `{0}` (bundled: {bundled})", bundled = bundled_names())]
    Unknown(String),
}

fn bundled_names() -> String {
    BUNDLED
        .iter()
        .map(|(n, _)| *n)
        .collect::<Vec<_>>()
        .join(", ")
}

impl Scenario {
    /// Parses and validates scenario text; `origin` names it in errors. A `map` path must be
    /// absolute here (there is no file to resolve a relative one against).
    pub fn from_ron_str(text: &str, origin: &str) -> Result<Self, ScenarioError> {
        Self::parse(text, origin, None)
    }

    /// Parses scenario text, loads its map (relative to `base`) and validates it.
    fn parse(text: &str, origin: &str, base: Option<&Path>) -> Result<Self, ScenarioError> {
        let mut scenario: Scenario =
            crate::ron_file::parse_ron(&ron::Options::default(), text, origin)?;
        sections::locate(scenario.plugins.iter_mut(), text, origin);
        let invalid = |issues| ScenarioError::Invalid {
            origin: origin.to_string(),
            issues,
        };
        scenario.load_map(base).map_err(|i| invalid(vec![i]))?;
        let issues = validate(&scenario);
        if issues.is_empty() {
            Ok(scenario)
        } else {
            Err(invalid(issues))
        }
    }

    /// Reads, parses and validates a scenario file; a relative `map.yaml` is read from the
    /// file's folder.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self, ScenarioError> {
        let path = path.as_ref();
        let origin = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| ScenarioError::Io {
            origin: origin.clone(),
            source,
        })?;
        let text = crate::ron_file::utf8_text(bytes, &origin)?;
        let base = path.parent().unwrap_or(Path::new(""));
        let base = if base.as_os_str().is_empty() {
            Path::new(".")
        } else {
            base
        };
        Self::parse(&text, &origin, Some(base))
    }

    /// Loads the `map`'s files if it has one that is not loaded yet, resolving a relative path
    /// against `base` (see [`MapConfig::load`]). Validation reports a map left unloaded. A
    /// scenario that leaves `floor.size` out takes the map's rectangle as its floor (its
    /// origin the map's), so it is written in the map's own frame, as RViz shows it.
    pub fn load_map(&mut self, base: Option<&Path>) -> Result<(), Issue> {
        if let Some(m) = &mut self.map
            && m.grid().is_none()
        {
            m.load(base)
                .map_err(|(field, message)| Issue { field, message })?;
        }
        if let Some(grid) = self.map.as_ref().and_then(MapConfig::grid)
            && self.floor.size == (0.0, 0.0)
            && self.generator.is_none()
        {
            let ((x0, y0), (x1, y1)) = grid.extent();
            self.floor.origin = (x0, y0);
            self.floor.size = (x1 - x0, y1 - y0);
        }
        Ok(())
    }

    /// A scenario shipped with shopfloor, by name (`factory`, `factory_people`, `corridor`,
    /// `factory_lidar`).
    pub fn bundled(name: &str) -> Result<Self, ScenarioError> {
        let text = bundled_text(name).ok_or_else(|| ScenarioError::Unknown(name.to_string()))?;
        Self::from_ron_str(text, &format!("<bundled {name}.ron>"))
    }

    /// A file path if one exists, else a bundled name (with or without `.ron`).
    pub fn resolve(arg: &str) -> Result<Self, ScenarioError> {
        let path = Path::new(arg);
        if path.exists() {
            return Self::from_path(path);
        }
        let stem = arg.strip_suffix(".ron").unwrap_or(arg);
        let stem = stem.rsplit('/').next().unwrap_or(stem);
        if bundled_text(stem).is_some() && !arg.contains('/') {
            return Self::bundled(stem);
        }
        if arg.contains('/') || arg.ends_with(".ron") {
            return Err(ScenarioError::Io {
                origin: arg.to_string(),
                source: std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
            });
        }
        Err(ScenarioError::Unknown(arg.to_string()))
    }

    /// The scenario as pretty RON (every default written out).
    pub fn to_ron(&self) -> String {
        ron::ser::to_string_pretty(self, ron::ser::PrettyConfig::default())
            .expect("scenarios always serialise")
    }

    /// A content hash of the scenario's meaning (its canonical RON, defaults written out), so two
    /// files that differ only in layout or comments hash alike. 16 hex digits.
    ///
    /// A loaded `map` is hashed by its files' digest and a pinned detector
    /// ([`SafetyConfig::pin_detector`]) by its file's digest, not their paths; a plugin
    /// section by its tokens ([`PluginSection::canonical`]).
    pub fn content_hash(&self) -> String {
        let canonical = if self.map.is_some()
            || self.safety.detector_digest.is_some()
            || !self.plugins.is_empty()
        {
            let mut c = self.clone();
            c.map = self.map.as_ref().map(MapConfig::canonical);
            c.safety = self.safety.canonical();
            for section in c.plugins.values_mut() {
                // A section the canonical form would not keep as RON hashes as written.
                if let Ok(canonical) = PluginSection::from_ron(&section.canonical()) {
                    *section = canonical;
                }
            }
            ron::ser::to_string(&c)
        } else {
            ron::ser::to_string(self)
        }
        .expect("scenarios always serialise");
        let digest = Sha256::digest(canonical.as_bytes());
        hex::encode(&digest[..8])
    }

    /// Number of actions in the discrete action table.
    pub fn num_actions(&self) -> usize {
        self.actions.len()
    }
}

/// The text of a bundled scenario.
pub fn bundled_text(name: &str) -> Option<&'static str> {
    BUNDLED.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}
