//! What a training run carries from one iteration to the next and saves in its checkpoints:
//! the learner and its random streams, the counters and the collecting environments
//! ([`TrainerState`]), and the CSV logs with the episode history ([`RunLogs`]).

use shopfloor_core::rng::SimRng;

use super::slot::Slot;
use crate::agent::Agent;
use crate::checkpoint::BestEval;
use crate::config::TrainConfig;
use crate::metrics::{CsvLog, EpisodeRow, EvalRow};
use crate::replay::ReplayBuffer;

/// Steps done and when the next scheduled things are due.
pub(super) struct Counters {
    pub(super) env_steps: u64,
    pub(super) next_train_at: u64,
    pub(super) next_eval_at: u64,
    pub(super) next_checkpoint_at: u64,
    /// The seed-episode index the next started episode gets.
    pub(super) next_episode: u64,
}

impl Counters {
    /// The counters of a fresh run.
    pub(super) fn fresh(cfg: &TrainConfig) -> Self {
        Self {
            env_steps: 0,
            next_train_at: cfg.learning_starts.max(cfg.train_freq),
            next_eval_at: cfg.eval.every_steps,
            next_checkpoint_at: cfg.checkpoint_every,
            next_episode: 0,
        }
    }
}

/// The learning state of a run (what its checkpoint saves, besides the logs' row counts).
pub(super) struct TrainerState {
    pub(super) agent: Agent,
    pub(super) replay: ReplayBuffer,
    /// The exploration stream (`learn.explore`): ε draws and random actions.
    pub(super) explore: SimRng,
    /// The replay stream (`learn.replay`): batch sampling.
    pub(super) replay_rng: SimRng,
    pub(super) counters: Counters,
    pub(super) slots: Vec<Slot>,
    /// The best validation so far whose parameters are in `best.safetensors`.
    pub(super) best: Option<BestEval>,
}

/// The run's CSV logs and the `(reward, success)` of every finished training episode.
pub(super) struct RunLogs {
    pub(super) episodes: CsvLog<EpisodeRow>,
    pub(super) eval: CsvLog<EvalRow>,
    pub(super) history: Vec<(f64, bool)>,
}
