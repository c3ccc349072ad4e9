//! Episode recorders for `shopfloor replay --record FILE.rrd | --spawn`. The CLI depends on no
//! recorder (plugins depend on crates, never the reverse): the binary hands one in through
//! [`Setup::recorder`](crate::Setup::recorder), the rerun one when the root crate is built with
//! `--features rerun`.

use std::path::Path;

use shopfloor_core::episode::StepObserver;

/// Where a recording goes.
#[derive(Debug, Clone, Copy)]
pub enum RecordTarget<'a> {
    /// A recording file (`--record FILE.rrd`).
    File(&'a Path),
    /// A viewer started for it (`--spawn`).
    Viewer,
}

/// A step observer that records an episode and must be finished to flush it.
pub trait EpisodeRecorder: StepObserver {
    /// Flushes and closes the recording, reporting any error met while recording.
    fn finish(self: Box<Self>) -> anyhow::Result<()>;
}

/// Opens a recorder for a target.
pub type RecorderFactory = fn(RecordTarget<'_>) -> anyhow::Result<Box<dyn EpisodeRecorder>>;
