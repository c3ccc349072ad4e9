//! Checkpoints: the weights in safetensors with a JSON description of everything else.
//!
//! A run folder holds `checkpoint.safetensors` and its sidecar `checkpoint.json`. The JSON
//! ([`CheckpointMeta`]) has the network spec, the observation layout it was trained on, the
//! training config, the scenario's name and content hash, the step counts, and for a training
//! checkpoint the RNG, optimiser and collector state needed for an exact resume. The same JSON
//! is embedded in the safetensors header (`__metadata__["shopfloor"]`), so one atomic rename
//! commits tensors and state together; the sidecar is a readable copy written just after, and
//! loaders read the embedded copy. Tensors are `online.*` (the policy), and for training
//! checkpoints `target.*`, `adam.m.*` and `adam.v.*`. The container (header, format check,
//! atomic write) is `shopfloor_nn::tensor_file`, shared with the detector. The replay buffer, when saved, lives in
//! `replay-<steps>.bin` beside them, named and hashed in the JSON; the previous one is removed
//! only after the new checkpoint is committed.
//!
//! A policy checkpoint (`shopfloor train --export PATH`, and `assets/policy_late.safetensors`)
//! has only the `online.*` tensors and no training state. An ensemble
//! (`shopfloor policy ensemble`, [`crate::ensemble`]) has `member.<i>.online.*` for each member.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use shopfloor_core::scenario::{ObservationSpec, Scenario};
use shopfloor_core::{Env, ObservationLayout};
use shopfloor_nn::tensor_file::{
    self, ContentError, NamedTensor, TensorFile, TensorFileError, TensorFileMeta,
};

use crate::config::TrainConfig;
use crate::net::{NetError, NetSpec};
use crate::rng_state::RngState;

/// `format` of every shopfloor checkpoint.
pub const FORMAT: &str = "shopfloor-checkpoint";
/// The version of the layout described here.
pub const FORMAT_VERSION: u32 = 1;
pub use shopfloor_nn::tensor_file::{METADATA_KEY, sidecar};
/// File name of a run folder's policy of the best periodic evaluation (`eval.keep_best`).
pub const BEST_FILE: &str = "best.safetensors";
/// File name of a run folder's checkpoint.
pub const CHECKPOINT_FILE: &str = "checkpoint.safetensors";

/// Why a checkpoint could not be used.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// No file there.
    #[error(
        "{path}: no checkpoint there (expected a .safetensors file or a run folder with {CHECKPOINT_FILE})"
    )]
    Missing {
        /// The path tried.
        path: PathBuf,
    },
    /// Reading or writing failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Not a valid shopfloor checkpoint.
    #[error("{path}: corrupt or not a shopfloor checkpoint: {reason}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// Valid, but not for this environment or run.
    #[error("{path}: checkpoint does not match: {reason}")]
    Mismatch {
        /// The file.
        path: PathBuf,
        /// What differs.
        reason: String,
    },
    /// The network could not be rebuilt.
    #[error("{path}: {source}")]
    Net {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: NetError,
    },
}

/// The observation a network was trained on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObservationMeta {
    /// Image stack shape, if any.
    pub image_shape: Option<[usize; 3]>,
    /// Names of the vector elements, in order.
    pub vector_names: Vec<String>,
    /// Names of the actions, in order.
    pub actions: Vec<String>,
    /// The scenario's observation section it was trained with: a scenario that does not set
    /// its own adopts it ([`ObservationMeta::adopt_into`]). Absent in older checkpoints.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spec: Option<ObservationSpec>,
}

impl ObservationMeta {
    /// Gives `scenario` the observation section the network was trained with when the scenario
    /// does not set its own (its `observation` is the default one). True when it did.
    pub fn adopt_into(&self, scenario: &mut Scenario) -> bool {
        match &self.spec {
            Some(spec) if scenario.observation == ObservationSpec::default() => {
                scenario.observation = spec.clone();
                true
            }
            _ => false,
        }
    }

    /// The observation of an environment.
    pub fn of_env(env: &Env) -> Self {
        let layout = env.world().resource::<ObservationLayout>();
        Self {
            image_shape: layout.image_shape,
            vector_names: layout.vector_names.clone(),
            actions: env
                .scenario()
                .actions
                .iter()
                .map(|a| a.name.clone())
                .collect(),
            spec: Some(env.scenario().observation.clone()),
        }
    }

    /// Why `other` (an environment's) differs in a way the network cannot accept.
    pub fn incompatibility(&self, env: &ObservationMeta) -> Option<String> {
        if self.image_shape != env.image_shape {
            return Some(format!(
                "the network was trained on {} but the environment gives {}",
                describe_image(self.image_shape),
                describe_image(env.image_shape)
            ));
        }
        if self.vector_names != env.vector_names {
            return Some(format!(
                "the network was trained on the vector [{}] but the environment gives [{}]",
                self.vector_names.join(", "),
                env.vector_names.join(", ")
            ));
        }
        if self.actions.len() != env.actions.len() {
            return Some(format!(
                "the network has {} actions but the environment has {}",
                self.actions.len(),
                env.actions.len()
            ));
        }
        None
    }
}

/// An observation's image in words: `no image` or `a CxHxW image`.
pub fn describe_image(shape: Option<[usize; 3]>) -> String {
    shape.map_or("no image".to_string(), |[c, h, w]| {
        format!("a {c}x{h}x{w} image")
    })
}

/// The scenario a checkpoint was trained on.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioMeta {
    /// Scenario name.
    pub name: String,
    /// `Scenario::content_hash()`.
    pub hash: String,
}

/// What a checkpoint is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum CheckpointKind {
    /// A run's full state, for `--resume`.
    Training,
    /// Only the policy network.
    Policy,
    /// Several policy networks acting together (`crate::ensemble`): tensors
    /// `member.<i>.online.*`, the members described in [`CheckpointMeta::ensemble`].
    Ensemble,
}

/// Counters at the moment of the checkpoint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Progress {
    /// Environment steps, all environments together.
    pub env_steps: u64,
    /// Gradient updates.
    pub updates: u64,
    /// Finished training episodes (= rows of `episodes.csv`).
    pub episodes: u64,
    /// Rows of `eval.csv`.
    pub eval_rows: u64,
}

/// One collecting environment's unfinished episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlotState {
    /// Episode index within the training seed.
    pub episode: u64,
    /// Replay id of the current observation.
    pub obs_id: u64,
    /// Actions taken so far; resuming replays them to rebuild the environment exactly.
    pub actions: Vec<u8>,
    /// Reward so far.
    pub reward: f64,
    /// Sum of update losses during the episode.
    pub loss_sum: f64,
    /// Number of those updates.
    pub loss_n: u64,
}

/// The replay file of a checkpoint.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReplayFile {
    /// File name in the run folder.
    pub file: String,
    /// SHA-256 of its bytes, hex.
    pub sha256: String,
    /// Its size.
    pub bytes: u64,
}

/// State for an exact resume.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainingState {
    /// The exploration stream.
    pub rng_explore: RngState,
    /// The replay-sampling stream.
    pub rng_replay: RngState,
    /// Environment step count of the next update round.
    pub next_train_at: u64,
    /// Environment step count of the next periodic evaluation.
    pub next_eval_at: u64,
    /// Environment step count of the next checkpoint.
    pub next_checkpoint_at: u64,
    /// Next episode index to hand to a collecting environment.
    pub next_episode: u64,
    /// Adam's step count.
    pub adam_step: u64,
    /// The collecting environments, in order.
    pub slots: Vec<SlotState>,
    /// The replay buffer, if saved.
    pub replay: Option<ReplayFile>,
    /// The best periodic evaluation so far, whose parameters are in `best.safetensors`.
    #[serde(default)]
    pub best: Option<BestEval>,
}

/// A periodic (validation) evaluation whose parameters were kept as the best so far.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BestEval {
    /// Environment steps when it was evaluated.
    pub env_steps: u64,
    /// Gradient updates when it was evaluated.
    pub updates: u64,
    /// Success rate on the validation episodes.
    pub success_rate: f64,
    /// Mean reward on the validation episodes.
    pub mean_reward: f64,
}

impl BestEval {
    /// Whether `self` beats `other`: a higher success rate, or the same and a higher mean reward.
    pub fn beats(&self, other: &BestEval) -> bool {
        self.success_rate > other.success_rate
            || (self.success_rate == other.success_rate && self.mean_reward > other.mean_reward)
    }
}

/// The JSON part of a checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckpointMeta {
    /// Always [`FORMAT`].
    pub format: String,
    /// [`FORMAT_VERSION`] when written.
    pub format_version: u32,
    /// shopfloor's version when written.
    pub shopfloor_version: String,
    /// Training or policy.
    pub kind: CheckpointKind,
    /// The network.
    pub network: NetSpec,
    /// The observation it reads.
    pub observation: ObservationMeta,
    /// The training scenario.
    pub scenario: ScenarioMeta,
    /// The training config.
    pub config: TrainConfig,
    /// Counters.
    pub progress: Progress,
    /// Resume state (training checkpoints only).
    pub training: Option<TrainingState>,
    /// The members of an ensemble (ensembles only; absent from other checkpoints' JSON).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ensemble: Option<EnsembleMeta>,
}

/// The members of an ensemble checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnsembleMeta {
    /// One entry per member, in the order of their tensors (`member.0`, `member.1`, ...).
    pub members: Vec<EnsembleMember>,
}

/// Where one member of an ensemble came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnsembleMember {
    /// The checkpoint file it was read from, as given.
    pub source: String,
    /// SHA-256 of that file's bytes, hex.
    pub sha256: String,
    /// Its training scenario.
    pub scenario: ScenarioMeta,
    /// Its training seed (`config.seed`).
    pub seed: u64,
    /// Its counters when it was written.
    pub progress: Progress,
}

impl TensorFileMeta for CheckpointMeta {
    const FORMAT: &'static str = FORMAT;
    const FORMAT_VERSION: u32 = FORMAT_VERSION;
}

/// A loaded checkpoint: its JSON (`meta`) and its tensors (`tensors`, `name -> (shape, values)`).
pub type Checkpoint = TensorFile<CheckpointMeta>;

/// The checkpoint file for a path: a run folder means its `checkpoint.safetensors`.
pub fn resolve(path: &Path) -> PathBuf {
    if path.is_dir() {
        path.join(CHECKPOINT_FILE)
    } else {
        path.to_path_buf()
    }
}

/// The policy a path means: a run folder means its selected parameters, `best.safetensors`
/// when the run kept a best validation (`eval.keep_best`), else `checkpoint.safetensors`.
pub fn resolve_policy(path: &Path) -> PathBuf {
    if path.is_dir() && path.join(BEST_FILE).is_file() {
        path.join(BEST_FILE)
    } else {
        resolve(path)
    }
}

/// Serialises a checkpoint to safetensors bytes (JSON embedded).
pub fn to_bytes(meta: &CheckpointMeta, tensors: &[NamedTensor]) -> Result<Vec<u8>, ContentError> {
    tensor_file::to_bytes(meta, tensors)
}

/// Writes `path` (atomically) and its sidecar.
pub fn write(
    path: &Path,
    meta: &CheckpointMeta,
    tensors: &[NamedTensor],
) -> Result<(), CheckpointError> {
    tensor_file::write(path, meta, tensors).map_err(CheckpointError::from)
}

/// Reads a checkpoint (a file, or a run folder's `checkpoint.safetensors`).
pub fn read(path: &Path) -> Result<Checkpoint, CheckpointError> {
    tensor_file::read(&resolve(path)).map_err(CheckpointError::from)
}

/// Parses safetensors bytes written by [`to_bytes`].
pub fn from_bytes(bytes: &[u8]) -> Result<Checkpoint, ContentError> {
    tensor_file::from_bytes(bytes)
}

impl From<TensorFileError> for CheckpointError {
    fn from(e: TensorFileError) -> Self {
        match e {
            TensorFileError::Missing { path } => CheckpointError::Missing { path },
            TensorFileError::Io { path, source } => CheckpointError::Io { path, source },
            TensorFileError::Corrupt { path, reason } => CheckpointError::Corrupt {
                path,
                reason: reason.to_string(),
            },
        }
    }
}
