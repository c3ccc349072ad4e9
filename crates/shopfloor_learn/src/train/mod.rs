//! The training loop over the Env API: epsilon-greedy collection from one or more environments
//! (stepped in parallel, actions from one batched forward pass), uniform replay, updates every
//! `train_freq` steps, periodic greedy evaluation on a validation seed that keeps the best
//! parameters (`best.safetensors`), checkpoints, a greedy test evaluation on another seed after
//! training, per-episode CSV, a learning-curve PNG and a progress bar.
//!
//! One iteration: (1) every environment draws `u` from the exploration stream and, if `u < ε`,
//! a random action from it, in environment order; (2) the others get their greedy action from
//! one batched forward; (3) the environments step in parallel; (4) in environment order, the
//! transitions enter the replay buffer and finished episodes are logged and handed the next
//! episode index; (5) finished environments reset (in parallel); (6) due update rounds run,
//! sampling from the replay stream; (7) validation (keeping the parameters if they are the best
//! so far) and checkpoint if due. Every random draw
//! comes from a stream derived from the run's seed, and nothing depends on which thread
//! finished first, so a run is a function of its seed and config.
//!
//! Resuming reloads the newest checkpoint: weights, Adam, RNG positions, counters, the replay
//! buffer, and each environment's unfinished episode, rebuilt by replaying its recorded actions
//! from the episode's seed. The CSV files are cut back to the checkpoint's row counts. The
//! resumed run then continues exactly as the uninterrupted one would have (tested), losing at
//! most the work since that checkpoint.
//!
//! # Layout
//!
//! A `Trainer` runs the phases in order, each in its own module and each timed
//! (`timing`; the split is `summary.json`'s `phase_seconds` and part of the progress bar):
//!
//! 1. `setup`: checks, environments, agent, replay buffer; `resume` on `--resume`;
//! 2. the loop, until `total_steps`: `collect` (steps 1–5), `update` (6), `validate`
//!    and `checkpoint` when due (7), then the `progress` bar;
//! 3. `finish`: the final checkpoint, the test evaluation, the summary.
//!
//! As in rapier's pipeline, what the phases share lives apart by kind: the invocation's fixed
//! parameters (`context`), the state a checkpoint saves (`state`, with the collecting
//! environments in `slot` and the replay file in `replay_file`) and reused buffers
//! (`scratch`). Wall time is only ever reported, never read by training.

mod checkpoint;
mod collect;
mod context;
mod error;
mod finish;
mod options;
mod progress;
mod replay_file;
mod resume;
mod scratch;
mod setup;
mod slot;
mod state;
mod summary;
mod timing;
mod update;
mod validate;

use shopfloor_core::PluginSet;
use shopfloor_core::scenario::Scenario;

pub use self::checkpoint::export_policy;
pub use self::error::TrainError;
pub use self::options::TrainOptions;
pub use self::setup::spec_for;
pub use self::summary::{PhaseSeconds, SelectedParams, TrainSummary};

use self::context::TrainContext;
use self::progress::ProgressDisplay;
use self::scratch::Scratch;
use self::state::{RunLogs, TrainerState};
use self::timing::{Phase, PhaseClock};
use crate::config::TrainConfig;
use crate::net::FusionRegistry;

/// Trains `cfg.fusion` on `scenario` with environments built by `plugins`, writing the run
/// folder `opts.out_dir`: `checkpoint.safetensors` + `checkpoint.json`, `replay-*.bin`,
/// `episodes.csv`, `eval.csv`, `learning_curve.png`, `summary.json`.
pub fn train(
    scenario: &Scenario,
    plugins: &PluginSet,
    cfg: &TrainConfig,
    registry: &FusionRegistry,
    opts: &TrainOptions,
) -> Result<TrainSummary, TrainError> {
    Trainer::open(scenario, plugins, cfg, registry, opts)?.run()
}

/// A training invocation: its parameters, state, logs and scratch buffers, the phase clock and
/// the progress bar.
pub(crate) struct Trainer<'a> {
    ctx: TrainContext<'a>,
    state: TrainerState,
    logs: RunLogs,
    scratch: Scratch,
    clock: PhaseClock,
    progress: ProgressDisplay,
    /// Whether the loop stopped at `opts.interrupt_at`.
    interrupted: bool,
}

impl<'a> Trainer<'a> {
    /// The setup phase: opens the run (fresh, or from its checkpoint with `opts.resume`).
    pub(crate) fn open(
        scenario: &'a Scenario,
        plugins: &'a PluginSet,
        cfg: &'a TrainConfig,
        registry: &'a FusionRegistry,
        opts: &'a TrainOptions,
    ) -> Result<Self, TrainError> {
        let mut clock = PhaseClock::start();
        let (ctx, state, logs) = setup::open(scenario, plugins, cfg, registry, opts)?;
        let progress = ProgressDisplay::new(&ctx, state.counters.env_steps);
        clock.charge_since_start(Phase::Setup);
        Ok(Self {
            ctx,
            state,
            logs,
            scratch: Scratch::default(),
            clock,
            progress,
            interrupted: false,
        })
    }

    /// Runs the loop until `total_steps` (or `opts.interrupt_at`), then the finish phase.
    pub(crate) fn run(mut self) -> Result<TrainSummary, TrainError> {
        while self.state.counters.env_steps < self.ctx.cfg.total_steps {
            let steps = self.state.counters.env_steps;
            if self.ctx.opts.interrupt_at.is_some_and(|s| steps >= s) {
                self.interrupted = true;
                break;
            }
            self.iterate()?;
            self.progress
                .update(&self.ctx, &self.state, &self.logs, &self.clock);
        }
        self.progress.finish();
        self.finish()
    }

    /// One iteration: collect, update, and validation and checkpoint when due.
    fn iterate(&mut self) -> Result<(), TrainError> {
        let Self {
            ctx,
            state,
            logs,
            scratch,
            clock,
            progress,
            ..
        } = self;
        clock.time(Phase::Collect, || {
            collect::collect(ctx, state, logs, scratch)
        })?;
        clock.time(Phase::Update, || update::update(ctx, state))?;
        // Validation first, so that the checkpoint counts the validation's row.
        if validate::due(ctx, state) {
            clock.time(Phase::Validate, || {
                validate::validate(ctx, state, logs, scratch, progress)
            })?;
        }
        if checkpoint::due(ctx, state) {
            checkpoint::schedule_next(ctx, state);
            clock.time(Phase::Checkpoint, || checkpoint::write(ctx, state, logs))?;
        }
        Ok(())
    }
}
