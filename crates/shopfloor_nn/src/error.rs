//! Why a network block could not be built or run.

/// Why parameters or a network block could not be built or run.
#[derive(Debug, thiserror::Error)]
pub enum NnError {
    /// Inconsistent shapes or names.
    #[error("{0}")]
    Build(String),
    /// A tensor operation failed.
    #[error("tensor error: {0}")]
    Candle(#[from] candle_core::Error),
}
