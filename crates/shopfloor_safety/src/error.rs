//! The errors of the safety crate.

use std::path::PathBuf;

/// Why a detector, a dataset or a training run could not be used.
#[derive(Debug, thiserror::Error)]
pub enum SafetyError {
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A detector checkpoint is missing.
    #[error("detector checkpoint {} does not exist (train one with `shopfloor detector train`)", path.display())]
    MissingCheckpoint {
        /// The file.
        path: PathBuf,
    },
    /// A file exists but is not what it should be.
    #[error("{}: {reason}", path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A detector does not fit the camera it is used with.
    #[error("{0}")]
    Incompatible(String),
    /// Bad arguments (counts, sizes, rates).
    #[error("{0}")]
    Invalid(String),
    /// A tensor operation failed.
    #[error("tensor error: {0}")]
    Candle(#[from] candle_core::Error),
    /// A network could not be built.
    #[error("network: {0}")]
    Net(#[from] shopfloor_nn::NnError),
}

impl SafetyError {
    pub(crate) fn io(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> Self + '_ {
        move |source| SafetyError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}
