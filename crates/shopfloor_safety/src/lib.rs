//! # shopfloor_safety
//!
//! The person detector and the safety arbiter (paper sections 5 and 6.3, Table 3).
//!
//! - [`arbiter`]: [`SafetyPlugin`], the arbiter in `SimSystems::Arbitrate`: it asks a
//!   [`Detector`] for the probability that a person is near in the current camera frame,
//!   brakes (zero command) above `safety.threshold` and releases below
//!   `safety.release_threshold` (hysteresis), and records interventions, false brakes and
//!   braking time into the episode metrics;
//! - [`separation`]: [`SeparationPlugin`], speed-and-separation monitoring from the lidar
//!   (`safety.separation`): a warning field that slows the robot and a protective field that
//!   stops its translation, both growing with speed, reacting to what the static map does not
//!   explain (or to anything);
//! - [`shield`]: [`ShieldPlugin`], the route shield (`plugins: {"shield": ()}`): vets any
//!   policy's action on the static map's cost grid and turns toward the route instead when it
//!   would hit a wall, a rack or a gate post;
//! - [`evasion`]: [`EvasionPlugin`], the evasive rule (`safety.evasion`): moves out of the way
//!   of a person walking into the robot, tracked from the lidar by [`tracking`]
//!   ([`PeopleTrackingPlugin`], on whenever the robot has a lidar);
//! - [`detector`]: the [`Detector`] trait, the ground-truth [`OracleDetector`] and the learned
//!   [`CnnDetector`] (a checkpoint, loaded once per process and shared);
//! - [`localise`]: where the person a detector fires on is (bearing and range), from the camera
//!   through the detector by occlusion attribution;
//! - [`lidar_check`]: the lidar's confirmation of the detector's brake (`safety.lidar_check`):
//!   a tracked, unmapped object within reach in the camera's view;
//! - [`input`]: a camera frame as the detector reads it (`4 x H x W`: RGB and depth / range);
//! - [`model`]: the detector networks in candle (a small CNN and a ResNet-style option);
//! - [`checkpoint`]: the detector checkpoint (safetensors) and its JSON sidecar;
//! - [`dataset`]: labelled RGB-D frames rendered from the simulator, in safetensors shards
//!   with a manifest; [`train`]: supervised training with curves and test metrics, resumable
//!   after a kill from the per-epoch state in [`train_state`].
//!
//! ```
//! use shopfloor_core::prelude::*;
//! use shopfloor_core::scenario::SafetyMode;
//!
//! let mut scenario = Scenario::bundled("factory_people").unwrap();
//! scenario.safety.mode = SafetyMode::Oracle;
//! let mut sim = SimBuilder::new(scenario);
//! sim.add_plugin(shopfloor_sensors::SensorsPlugin);
//! sim.add_plugin(shopfloor_safety::SafetyPlugin);
//! let mut env = sim.build().unwrap();
//! env.reset(Some(1));
//! env.step(0).unwrap();
//! assert!(env.info().metrics.contains_key("safety.interventions"));
//! ```

pub mod arbiter;
pub mod checkpoint;
pub mod dataset;
pub mod detector;
mod error;
pub mod evasion;
pub mod input;
pub mod lidar_check;
pub mod localise;
pub mod model;
pub mod separation;
pub mod shield;
pub mod tracking;
pub mod train;
mod train_config;
pub mod train_state;

pub use arbiter::{Arbiter, BRAKE_RULE, SafetyPlugin, SafetyState};
pub use detector::{CnnDetector, Detector, OracleDetector};
pub use error::SafetyError;
pub use evasion::{EvasionPlugin, EvasionState};
pub use separation::{SeparationPlugin, SeparationState};
pub use shield::{ShieldPlugin, ShieldSettings};
pub use tracking::PeopleTrackingPlugin;
