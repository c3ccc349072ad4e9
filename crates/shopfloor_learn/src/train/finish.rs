//! The finish phase, after the loop: the final checkpoint, the greedy test-seed evaluation of
//! the selected parameters (and of the last ones, when the best were selected and differ),
//! the summary with its phase split, and `summary.json`. An interrupted run writes none of
//! them and only returns its summary.

use super::Trainer;
use super::checkpoint;
use super::context::TrainContext;
use super::error::{TrainError, io_at};
use super::scratch::Scratch;
use super::state::TrainerState;
use super::summary::{SelectedParams, TrainSummary};
use super::timing::Phase;
use super::validate::run_eval;
use crate::evaluate::EvalSummary;
use crate::policy::CheckpointPolicy;

/// The test-seed evaluations of a finished run.
#[derive(Default)]
struct TestEvals {
    /// Of the selected parameters.
    selected: Option<EvalSummary>,
    /// Of the last parameters, when the best ones were selected and differ from them.
    last: Option<EvalSummary>,
}

impl Trainer<'_> {
    /// Finishes the run: see the module doc.
    pub(super) fn finish(mut self) -> Result<TrainSummary, TrainError> {
        let cfg = self.ctx.cfg;
        let selected = if cfg.eval.keep_best && self.state.best.is_some() {
            SelectedParams::Best
        } else {
            SelectedParams::Last
        };
        let mut tests = TestEvals::default();
        if !self.interrupted {
            self.clock.time(Phase::Checkpoint, || {
                checkpoint::write(&self.ctx, &self.state, &self.logs)
            })?;
            if cfg.eval.final_episodes > 0 {
                tests = self.clock.time(Phase::Finish, || {
                    test_evals(&self.ctx, &self.state, &mut self.scratch, selected)
                })?;
            }
        }
        let summary = self.summarise(tests, selected);
        if !self.interrupted {
            let path = self.ctx.paths.out.join("summary.json");
            let mut json = serde_json::to_string_pretty(&summary).expect("summaries serialise");
            json.push('\n');
            shopfloor_core::io::write_atomic(&path, json.as_bytes()).map_err(io_at(&path))?;
        }
        Ok(summary)
    }

    /// The summary, with this invocation's wall time measured now.
    fn summarise(&self, tests: TestEvals, selected: SelectedParams) -> TrainSummary {
        let wall = self.clock.elapsed();
        let (ctx, state, history) = (&self.ctx, &self.state, &self.logs.history);
        let cfg = ctx.cfg;
        let episodes = history.len() as u64;
        let wall_seconds = wall.as_secs_f64();
        TrainSummary {
            scenario: ctx.scenario.name.clone(),
            fusion: cfg.fusion.clone(),
            algo: cfg.algo.label().into(),
            seed: cfg.seed,
            env_steps: state.counters.env_steps,
            updates: state.agent.updates(),
            episodes,
            training_success_rate: history.iter().filter(|h| h.1).count() as f64
                / episodes.max(1) as f64,
            training_mean_reward: history.iter().map(|h| h.0).sum::<f64>() / episodes.max(1) as f64,
            final_eval: tests.selected,
            selected,
            best: state.best,
            final_eval_last: tests.last,
            wall_seconds,
            steps_per_second: (state.counters.env_steps - ctx.steps_at_start) as f64
                / wall_seconds.max(1e-9),
            phase_seconds: self.clock.seconds(wall),
            interrupted: self.interrupted,
            resumed_from: ctx.resumed_from,
            episode_rewards: history.iter().map(|h| h.0).collect(),
        }
    }
}

/// The test-seed evaluations: the last parameters first, then (when they are the result
/// and differ) the best ones, read back from `best.safetensors`.
fn test_evals(
    ctx: &TrainContext,
    state: &TrainerState,
    scratch: &mut Scratch,
    selected: SelectedParams,
) -> Result<TestEvals, TrainError> {
    let cfg = ctx.cfg;
    let envs = &mut scratch.eval_envs;
    let last = run_eval(
        ctx,
        state.agent.online(),
        envs,
        cfg.eval.seed,
        cfg.eval.final_episodes,
    )?;
    Ok(match state.best {
        Some(b) if selected == SelectedParams::Best && b.env_steps != state.counters.env_steps => {
            let policy = CheckpointPolicy::load_with(&ctx.paths.best, ctx.registry)?;
            TestEvals {
                selected: Some(run_eval(
                    ctx,
                    policy.net(),
                    envs,
                    cfg.eval.seed,
                    cfg.eval.final_episodes,
                )?),
                last: Some(last),
            }
        }
        _ => TestEvals {
            selected: Some(last),
            last: None,
        },
    })
}
