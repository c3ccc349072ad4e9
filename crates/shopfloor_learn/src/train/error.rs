//! Why training failed ([`TrainError`]), and the helper that names the file of an I/O error.

use std::path::{Path, PathBuf};

use shopfloor_core::EnvError;

use crate::checkpoint::CheckpointError;
use crate::evaluate::EvalError;
use crate::net::NetError;
use crate::replay::ReplayError;

/// Why training failed.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// Building or stepping an environment failed.
    #[error("environment: {0}")]
    Env(#[from] EnvError),
    /// The network could not be built or run.
    #[error("{0}")]
    Net(#[from] NetError),
    /// A checkpoint could not be read or written.
    #[error("{0}")]
    Checkpoint(#[from] CheckpointError),
    /// The replay file is bad.
    #[error("{0}")]
    Replay(#[from] ReplayError),
    /// Evaluation failed.
    #[error("evaluation: {0}")]
    Eval(#[from] EvalError),
    /// A file of the run folder could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The run folder cannot be used as asked.
    #[error("{0}")]
    RunFolder(String),
    /// The configuration cannot be used with this environment.
    #[error("{0}")]
    Config(String),
}

/// Turns an I/O error on `path` into a [`TrainError::Io`] naming it (for `map_err`).
pub(super) fn io_at(path: &Path) -> impl FnOnce(std::io::Error) -> TrainError + use<> {
    let path = path.to_path_buf();
    move |source| TrainError::Io { path, source }
}
