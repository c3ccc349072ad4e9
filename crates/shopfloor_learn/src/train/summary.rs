//! The result of a training run as `summary.json` holds it ([`TrainSummary`]), which
//! parameters are its result ([`SelectedParams`]) and where its wall time went
//! ([`PhaseSeconds`]).

use serde::{Deserialize, Serialize};

use crate::checkpoint::BestEval;
use crate::evaluate::EvalSummary;

/// The result of a training run (`summary.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainSummary {
    /// Scenario name.
    pub scenario: String,
    /// Fusion strategy.
    pub fusion: String,
    /// `ddqn` or `dqn`.
    pub algo: String,
    /// Run seed.
    pub seed: u64,
    /// Environment steps done.
    pub env_steps: u64,
    /// Gradient updates done.
    pub updates: u64,
    /// Finished training episodes.
    pub episodes: u64,
    /// Successful episodes / episodes, during training (paper Table 2's "success rate").
    pub training_success_rate: f64,
    /// Mean episode reward during training (paper Table 2's "global reward average").
    pub training_mean_reward: f64,
    /// Greedy evaluation after training on the held-out test seed, of the parameters in
    /// `selected`.
    pub final_eval: Option<EvalSummary>,
    /// Which parameters the run's result is: the last ones, or the best periodic evaluation's
    /// (`eval.keep_best`, in `best.safetensors`).
    #[serde(default)]
    pub selected: SelectedParams,
    /// The periodic (validation) evaluation the best parameters come from.
    #[serde(default)]
    pub best: Option<BestEval>,
    /// The test-seed evaluation of the last parameters, when the best ones were selected and
    /// differ from them (for comparison only: the selection never looks at it).
    #[serde(default)]
    pub final_eval_last: Option<EvalSummary>,
    /// Wall-clock seconds of this invocation (not of resumed parts before it).
    pub wall_seconds: f64,
    /// Environment steps per wall-clock second in this invocation.
    pub steps_per_second: f64,
    /// Where the wall time of this invocation went, phase by phase (absent, all zero, in
    /// summaries written before it was recorded).
    #[serde(default)]
    pub phase_seconds: PhaseSeconds,
    /// Whether the run stopped at `interrupt_at` instead of finishing.
    pub interrupted: bool,
    /// Environment steps of the checkpoint it resumed from.
    pub resumed_from: Option<u64>,
    /// Rewards of every training episode, in order (for plots).
    #[serde(skip)]
    pub episode_rewards: Vec<f64>,
}

/// Which parameters of a run are its result.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SelectedParams {
    /// The parameters at the end of training (`checkpoint.safetensors`).
    #[default]
    Last,
    /// The parameters of the best periodic evaluation (`best.safetensors`).
    Best,
}

/// Wall-clock seconds of one invocation spent in each phase of the trainer. The phases do not
/// overlap, so they sum to at most `total`; the rest is the loop's own bookkeeping (the
/// progress bar). Measured for reporting only: nothing in training reads them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct PhaseSeconds {
    /// Checking the config, building the environments and the networks, and restoring the
    /// checkpoint on resume (replaying the unfinished episodes included).
    pub setup: f64,
    /// Choosing actions (exploration draws, the batched greedy forward), stepping and
    /// resetting the environments, filling the replay buffer, logging finished episodes.
    pub collect: f64,
    /// Sampling batches and the gradient updates.
    pub update: f64,
    /// The periodic greedy evaluations on the validation seed, saving the best parameters.
    pub validate: f64,
    /// Writing checkpoints (the final one included), replay files and the learning curve.
    pub checkpoint: f64,
    /// The greedy evaluations on the test seed after training.
    pub finish: f64,
    /// The whole invocation (equal to `wall_seconds`).
    pub total: f64,
}
