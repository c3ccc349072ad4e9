//! What stays fixed for a whole training invocation ([`TrainContext`]): the caller's inputs,
//! the network spec and observation layout of the environments, the image encoder, the thread
//! pool and the run folder's file names. The phases read it and never change it.

use std::path::{Path, PathBuf};

use shopfloor_core::PluginSet;
use shopfloor_core::scenario::Scenario;

use super::options::TrainOptions;
use crate::checkpoint::{self, ObservationMeta};
use crate::config::TrainConfig;
use crate::encode::ImageEncoder;
use crate::net::{FusionRegistry, NetSpec};

/// The parameters of a training invocation.
pub(super) struct TrainContext<'a> {
    pub(super) scenario: &'a Scenario,
    pub(super) plugins: &'a PluginSet,
    pub(super) cfg: &'a TrainConfig,
    pub(super) registry: &'a FusionRegistry,
    pub(super) opts: &'a TrainOptions,
    pub(super) paths: RunPaths,
    pub(super) spec: NetSpec,
    pub(super) obs_meta: ObservationMeta,
    /// The online network's image encoder (observations are stored encoded).
    pub(super) encoder: Option<ImageEncoder>,
    /// The threads stepping the environments (`None`: the calling thread).
    pub(super) pool: Option<rayon::ThreadPool>,
    /// Environment steps of the checkpoint this invocation resumed from.
    pub(super) resumed_from: Option<u64>,
    /// Environment steps done when the loop started (for steps per second).
    pub(super) steps_at_start: u64,
}

/// The files of a run folder.
pub(super) struct RunPaths {
    pub(super) out: PathBuf,
    pub(super) checkpoint: PathBuf,
    pub(super) best: PathBuf,
    pub(super) episodes: PathBuf,
    pub(super) eval: PathBuf,
}

impl RunPaths {
    pub(super) fn in_folder(out: &Path) -> Self {
        Self {
            out: out.to_path_buf(),
            checkpoint: out.join(checkpoint::CHECKPOINT_FILE),
            best: out.join(checkpoint::BEST_FILE),
            episodes: out.join("episodes.csv"),
            eval: out.join("eval.csv"),
        }
    }
}
