//! Where and how a training run goes ([`TrainOptions`]): the run folder, resume, the progress
//! bar and the test hook that stops a run as if it had been killed.

use std::path::PathBuf;

/// Where and how to run.
#[derive(Debug, Clone)]
pub struct TrainOptions {
    /// The run folder (checkpoint, CSV files, plots, summary).
    pub out_dir: PathBuf,
    /// Continue the run in `out_dir` from its checkpoint.
    pub resume: bool,
    /// Show a progress bar on stderr.
    pub progress: bool,
    /// Label of the progress bar and plot.
    pub label: String,
    /// Stop once this many environment steps are done, without a final checkpoint, as if the
    /// process had been killed (for testing resume).
    pub interrupt_at: Option<u64>,
}

impl TrainOptions {
    /// Options for a fresh run in `out_dir`, without a progress bar.
    pub fn new(out_dir: impl Into<PathBuf>) -> Self {
        Self {
            out_dir: out_dir.into(),
            resume: false,
            progress: false,
            label: String::new(),
            interrupt_at: None,
        }
    }
}
