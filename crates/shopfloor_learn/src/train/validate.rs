//! The validate phase, the first half of step (7): when due, a greedy evaluation of the
//! online network on the validation seed, logged to `eval.csv`; with `eval.keep_best`, the
//! parameters go to `best.safetensors` when they beat the best so far (success rate, then
//! mean reward). Also the greedy evaluation itself ([`run_eval`]), which the finish phase
//! runs on the test seed.

use shopfloor_core::Env;

use super::checkpoint::export_policy;
use super::context::TrainContext;
use super::error::{TrainError, io_at};
use super::progress::ProgressDisplay;
use super::scratch::Scratch;
use super::state::{RunLogs, TrainerState};
use crate::checkpoint::{BestEval, Progress};
use crate::evaluate::{EvalSummary, greedy_evaluate};
use crate::metrics::EvalRow;
use crate::net::QNet;

/// Whether a validation is due.
pub(super) fn due(ctx: &TrainContext, state: &TrainerState) -> bool {
    ctx.cfg.eval.every_steps > 0 && state.counters.env_steps >= state.counters.next_eval_at
}

/// Runs the validation, keeps the parameters if they are the best so far, reports it on the
/// progress bar and schedules the next one.
pub(super) fn validate(
    ctx: &TrainContext,
    state: &mut TrainerState,
    logs: &mut RunLogs,
    scratch: &mut Scratch,
    progress: &ProgressDisplay,
) -> Result<(), TrainError> {
    let cfg = ctx.cfg;
    let env_steps = state.counters.env_steps;
    let agent = &state.agent;
    let summary = run_eval(
        ctx,
        agent.online(),
        &mut scratch.eval_envs,
        cfg.eval.validation_seed,
        cfg.eval.episodes,
    )?;
    logs.eval
        .append(&EvalRow {
            env_steps,
            updates: agent.updates(),
            episodes: summary.episodes,
            success_rate: summary.success_rate,
            mean_reward: summary.mean_reward,
            mean_gates: summary.mean_gates,
        })
        .map_err(io_at(&ctx.paths.eval))?;
    let candidate = BestEval {
        env_steps,
        updates: agent.updates(),
        success_rate: summary.success_rate,
        mean_reward: summary.mean_reward,
    };
    let improved = cfg.eval.keep_best && state.best.is_none_or(|b| candidate.beats(&b));
    if improved {
        export_policy(
            &ctx.paths.best,
            agent.online(),
            &state.slots[0].env,
            cfg,
            Progress {
                env_steps,
                updates: agent.updates(),
                episodes: logs.episodes.rows(),
                eval_rows: logs.eval.rows(),
            },
        )?;
        state.best = Some(candidate);
    }
    progress.println(format!(
        "validation at {} steps: success {:.0}% ({}/{}), mean reward {:.2}{}",
        env_steps,
        summary.success_rate * 100.0,
        summary.successes,
        summary.episodes,
        summary.mean_reward,
        if improved { " (best so far)" } else { "" }
    ));
    let c = &mut state.counters;
    while c.next_eval_at <= c.env_steps {
        c.next_eval_at += cfg.eval.every_steps;
    }
    Ok(())
}

/// A greedy evaluation of `net`: `episodes` episodes of `seed`, on as many of `envs` as the
/// config's environments or threads (building the missing ones).
pub(super) fn run_eval(
    ctx: &TrainContext,
    net: &QNet,
    envs: &mut Vec<Env>,
    seed: u64,
    episodes: u64,
) -> Result<EvalSummary, TrainError> {
    let cfg = ctx.cfg;
    let want = cfg.num_envs.max(cfg.threads).min(episodes as usize).max(1);
    while envs.len() < want {
        envs.push(ctx.plugins.build(ctx.scenario.clone())?);
    }
    let results = greedy_evaluate(net, &mut envs[..want], ctx.pool.as_ref(), seed, episodes)?;
    Ok(EvalSummary::of(seed, &results))
}
