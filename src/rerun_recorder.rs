//! The rerun plugin as the CLI's episode recorder (`shopfloor replay --record/--spawn`).

use shopfloor_cli::recording::{EpisodeRecorder, RecordTarget};
use shopfloor_core::Env;
use shopfloor_core::episode::StepObserver;
use shopfloor_rerun::RerunRecorder;

/// The application name recordings carry.
const APPLICATION: &str = "shopfloor";

struct Rerun(RerunRecorder);

impl StepObserver for Rerun {
    fn observe(&mut self, env: &Env, reward: f64) {
        self.0.observe(env, reward);
    }
}

impl EpisodeRecorder for Rerun {
    fn finish(self: Box<Self>) -> anyhow::Result<()> {
        Ok(self.0.finish()?)
    }
}

/// Opens a rerun recording into a file or a viewer started for it.
pub(crate) fn open(target: RecordTarget<'_>) -> anyhow::Result<Box<dyn EpisodeRecorder>> {
    let recorder = match target {
        RecordTarget::File(path) => RerunRecorder::save(path, APPLICATION)?,
        RecordTarget::Viewer => RerunRecorder::spawn(APPLICATION)?,
    };
    Ok(Box::new(Rerun(recorder)))
}
