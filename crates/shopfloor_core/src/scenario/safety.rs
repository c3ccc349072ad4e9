//! Scenario section for the safety arbiter (implemented in `shopfloor_safety`), and the pinning
//! of a detector file to its content: [`SafetyConfig::pin_detector`] records the file's SHA-256
//! in `detector_digest`, and `Scenario::content_hash` then hashes that digest instead of the path,
//! so the scenario's identity follows what the detector file holds, not how its path is spelled.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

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
    /// Brake only after this many consecutive frames above `threshold` (default 1: at the
    /// first). A debounce: a single frame's false alarm does not stop the robot, at the cost of
    /// `confirm_frames - 1` control periods of reaction (skipped when 1, so scenarios without it
    /// serialise and hash as before it existed).
    #[serde(default = "default_confirm", skip_serializing_if = "is_one")]
    pub confirm_frames: u32,
    /// Check the range before braking (default false): when the detector fires, find where in
    /// the frame it looked (`shopfloor_safety::localise`) and do not brake when the nearest
    /// surface there lies beyond `near_distance` (the person is not near, whatever the detector
    /// says). Skipped when false, so scenarios without it serialise and hash as before.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub range_check: bool,
    /// Confirm the detector's brake with the lidar (`None`, the default, for no confirmation;
    /// skipped when `None`): brake only while the lidar tracker sees an unmapped object within
    /// `near_distance + margin_m` in the camera's view (`shopfloor_safety::lidar_check`). Needs
    /// `sensors.lidar`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lidar_check: Option<LidarCheckConfig>,
    /// A person counts as near within this distance of the camera, metres (default 2).
    #[serde(default = "default_near")]
    pub near_distance: f64,
    /// SHA-256 (hex) of the `Detector` file, filled by [`SafetyConfig::pin_detector`] (experiments
    /// do it for every arm) and checked when given; absent otherwise, so scenarios that do not
    /// pin a detector serialise and hash exactly as before.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub detector_digest: Option<String>,
    /// Speed-and-separation monitoring from the lidar (`None`, the default, for none; skipped
    /// when `None`, so scenarios without it serialise and hash as before it existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub separation: Option<SeparationConfig>,
    /// Evasion of people walking into the robot, from lidar tracks (`None`, the default, for
    /// none; skipped when `None`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub evasion: Option<EvasionConfig>,
    /// While the detector's brake holds the robot, let the policy turn in place (default
    /// false: the brake stops the robot, as the paper's does; skipped when false). The
    /// footprint is round, so turning in place sweeps nothing new; a policy facing a person who
    /// stands in its way can turn away instead of waiting for good.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub turn_while_braking: bool,
}

/// The lidar's confirmation of a camera brake (`safety.lidar_check`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LidarCheckConfig {
    /// How far beyond `near_distance` a track's near surface may lie and still confirm, metres
    /// (default 0; negative: how far within). The lidar sees a person's physical body, which
    /// encloses the silhouette the camera sees, so a track's near surface lies nearer than the
    /// person's nearest pixel (by 0.08-0.17 m for people at the 2 m boundary on
    /// factory_people, docs/safety.md), and the bundled experiments set -0.1.
    #[serde(default = "default_lidar_check_margin")]
    pub margin_m: f64,
    /// Confirm only a track that is **in the robot's way** (`None`, the default, for any track
    /// near in view; skipped when `None`, so scenarios without it serialise and hash as before
    /// it existed): the robot driving the policy's proposed command for this many seconds and
    /// the track walking straight on at its velocity come within `way_clearance_m` of each other
    /// (footprint to the tracker's person disc). A person walking away faster than the robot
    /// drives, or crossing ahead and gone before the robot gets there, then does not hold the
    /// robot; one standing or walking into its path does. In crowds the brake otherwise holds
    /// the robot for most of an episode (docs/safety.md, "In crowds").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub way_horizon_s: Option<f64>,
    /// With `way_horizon_s`: how near the robot's footprint and a track's disc must come for the
    /// track to be in the way, metres (default 0.3).
    #[serde(
        default = "default_way_clearance",
        skip_serializing_if = "is_default_way_clearance"
    )]
    pub way_clearance_m: f64,
}

fn default_lidar_check_margin() -> f64 {
    0.0
}

fn default_way_clearance() -> f64 {
    0.3
}

fn is_default_way_clearance(v: &f64) -> bool {
    *v == default_way_clearance()
}

impl Default for LidarCheckConfig {
    fn default() -> Self {
        Self {
            margin_m: default_lidar_check_margin(),
            way_horizon_s: None,
            way_clearance_m: default_way_clearance(),
        }
    }
}

/// The evasive rule: people are tracked from the lidar's hits that the static map does not
/// explain; when a tracked person walking at `min_person_speed` or more will pass within
/// `margin_m` of the robot's footprint in the next `horizon_s` if the robot stands still, the
/// rule searches a small set of commands (forward, back, turning) for the one that keeps the
/// most distance from every track over the horizon without coming within `map_margin_m` of the
/// static map, and requests it as an evasive manoeuvre, which outranks stops.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvasionConfig {
    /// Look-ahead, seconds (default 2).
    #[serde(default = "default_horizon")]
    pub horizon_s: f64,
    /// A pass nearer than this to the footprint is a threat, metres (default 0.2).
    #[serde(default = "default_evasion_margin")]
    pub margin_m: f64,
    /// Slower tracks are no threat, m/s (default 0.2).
    #[serde(default = "default_min_person_speed")]
    pub min_person_speed: f64,
    /// Radius assumed for a tracked person, metres (default 0.25).
    #[serde(default = "default_person_radius")]
    pub person_radius_m: f64,
    /// Escapes keep at least this much clearance from the static map, metres (default 0.05).
    #[serde(default = "default_map_margin")]
    pub map_margin_m: f64,
    /// A lidar hit within this distance of a solid of the static map is the map, metres
    /// (default 0.1).
    #[serde(default = "default_map_tolerance")]
    pub map_tolerance_m: f64,
    /// The fastest escape, as a fraction of the robot's top speed, in [0.4, 1] (default 0.4:
    /// the slow escapes only, the fastest of which is 0.4). Above 0.4 the rule also tries straight and arcing escapes at this speed
    /// (`shopfloor_safety::evasion::FAST_ESCAPES`), which get the robot out of the way of a
    /// person walking faster than it backs away. Skipped when 0.4, so scenarios without it
    /// serialise and hash as before it existed.
    #[serde(
        default = "default_escape_speed",
        skip_serializing_if = "is_default_escape_speed"
    )]
    pub escape_speed: f64,
    /// A distance from every track that is enough, metres, in [0, 2] (default `None`: the
    /// rule always requests the escape that keeps the most). With it the rule leaves the
    /// policy's command alone while that command keeps this much, and otherwise requests, of
    /// the escapes that keep this much, the one nearest the policy's command (the most distance
    /// only when none does): in an aisle it steps aside instead of backing out.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub enough_clearance_m: Option<f64>,
}

fn default_escape_speed() -> f64 {
    0.4
}

fn is_default_escape_speed(v: &f64) -> bool {
    *v == default_escape_speed()
}

fn default_horizon() -> f64 {
    2.0
}
fn default_evasion_margin() -> f64 {
    0.2
}
fn default_min_person_speed() -> f64 {
    0.2
}
fn default_person_radius() -> f64 {
    0.25
}
fn default_map_margin() -> f64 {
    0.05
}

impl Default for EvasionConfig {
    fn default() -> Self {
        Self {
            horizon_s: default_horizon(),
            margin_m: default_evasion_margin(),
            min_person_speed: default_min_person_speed(),
            person_radius_m: default_person_radius(),
            map_margin_m: default_map_margin(),
            map_tolerance_m: default_map_tolerance(),
            escape_speed: default_escape_speed(),
            enough_clearance_m: None,
        }
    }
}

/// Speed-and-separation monitoring, as safety laser scanners on industrial AMRs do it
/// (ISO 3691-4): two fields ahead of the robot in its direction of travel, as wide as its
/// footprint plus `width_margin`, that grow with its speed. Something in the warning field
/// scales the command down; something in the protective field stops translation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeparationConfig {
    /// Length of the protective field at standstill, metres beyond the footprint (default 0.3).
    #[serde(default = "default_protective")]
    pub protective_m: f64,
    /// Length of the warning field beyond the protective one, metres (default 1.0).
    #[serde(default = "default_warning")]
    pub warning_m: f64,
    /// Both fields grow by the robot's speed times this, seconds (default 0.5): the distance
    /// it covers before a stop takes effect.
    #[serde(default = "default_stopping_time")]
    pub stopping_time_s: f64,
    /// Each side of the fields lies this far outside the footprint, metres (default 0.1).
    #[serde(default = "default_width_margin")]
    pub width_margin_m: f64,
    /// Speed scale at the protective field's edge, rising linearly to 1 at the warning field's
    /// far edge (default 0.2).
    #[serde(default = "default_min_speed_scale")]
    pub min_speed_scale: f64,
    /// What the fields react to (default `Unmapped`).
    #[serde(default)]
    pub react_to: SeparationTarget,
    /// With `react_to: Unmapped`, a lidar hit within this distance of a solid of the static map
    /// is the map, metres (default 0.1).
    #[serde(default = "default_map_tolerance")]
    pub map_tolerance_m: f64,
}

/// What the separation fields react to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum SeparationTarget {
    /// Lidar hits the static map does not explain (people, in the bundled worlds): walls,
    /// obstacles and gate posts are left to the policy, so the robot still threads gates.
    #[default]
    Unmapped,
    /// Every lidar hit, as a safety laser scanner without field muting.
    Anything,
}

fn default_protective() -> f64 {
    0.3
}
fn default_warning() -> f64 {
    1.0
}
fn default_stopping_time() -> f64 {
    0.5
}
fn default_width_margin() -> f64 {
    0.1
}
fn default_min_speed_scale() -> f64 {
    0.2
}
fn default_map_tolerance() -> f64 {
    0.1
}

impl Default for SeparationConfig {
    fn default() -> Self {
        Self {
            protective_m: default_protective(),
            warning_m: default_warning(),
            stopping_time_s: default_stopping_time(),
            width_margin_m: default_width_margin(),
            min_speed_scale: default_min_speed_scale(),
            react_to: SeparationTarget::default(),
            map_tolerance_m: default_map_tolerance(),
        }
    }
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
fn default_confirm() -> u32 {
    1
}
fn is_one(v: &u32) -> bool {
    *v == 1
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
            confirm_frames: 1,
            range_check: false,
            lidar_check: None,
            near_distance: default_near(),
            detector_digest: None,
            separation: None,
            evasion: None,
            turn_while_braking: false,
        }
    }
}

/// SHA-256 of a file's bytes, as 64 hex digits.
pub fn sha256_file(path: &Path) -> Result<String, PinError> {
    let bytes = std::fs::read(path).map_err(|source| PinError::Unreadable {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(hex::encode(Sha256::digest(&bytes)))
}

/// Why a file could not be pinned to its digest.
#[derive(Debug, thiserror::Error)]
pub enum PinError {
    /// The file could not be read.
    #[error("cannot read {}: {source}", path.display())]
    Unreadable {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file no longer hashes to the digest recorded for it.
    #[error(
        "the detector file {} now hashes to {found}, not {expected}: it changed since this \
         scenario was recorded",
        path.display()
    )]
    Changed {
        /// The file.
        path: PathBuf,
        /// Its digest now.
        found: String,
        /// The digest recorded.
        expected: String,
    },
}

impl SafetyConfig {
    /// Makes `file` the detector (`mode` becomes `Detector(file)`, as given) and records its
    /// SHA-256 in `detector_digest`. When a digest was already recorded, the file must still
    /// hash to it: the error says the detector changed since the scenario was recorded.
    pub fn pin_detector(&mut self, file: &Path) -> Result<(), PinError> {
        let digest = sha256_file(file)?;
        if let Some(expected) = &self.detector_digest
            && *expected != digest
        {
            return Err(PinError::Changed {
                path: file.to_path_buf(),
                found: digest,
                expected: expected.clone(),
            });
        }
        self.mode = SafetyMode::Detector(file.display().to_string());
        self.detector_digest = Some(digest);
        Ok(())
    }

    /// The form hashed by `Scenario::content_hash`: with a pinned detector, the path left out
    /// and the digest kept.
    pub fn canonical(&self) -> Self {
        let mut c = self.clone();
        if c.detector_digest.is_some() && matches!(c.mode, SafetyMode::Detector(_)) {
            c.mode = SafetyMode::Detector(String::new());
        }
        c
    }
}
