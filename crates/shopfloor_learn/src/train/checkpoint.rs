//! The checkpoint phase, the second half of step (7), and the last write of a finished run:
//! `checkpoint.safetensors` with its JSON (weights, Adam, RNG positions, counters, each
//! environment's unfinished episode, the logs' row counts, the best validation), the replay
//! file beside it, and the learning curve. Also the policy export (online network only) that
//! `best.safetensors` and `shopfloor train --export` use.

use std::path::Path;

use shopfloor_core::Env;

use super::context::TrainContext;
use super::error::TrainError;
use super::replay_file::write_replay;
use super::slot::Slot;
use super::state::{RunLogs, TrainerState};
use crate::agent::Agent;
use crate::checkpoint::{
    self, CheckpointKind, CheckpointMeta, ObservationMeta, Progress, ScenarioMeta, TrainingState,
};
use crate::config::TrainConfig;
use crate::net::{NetError, QNet};
use crate::rng_state::RngState;

/// Whether a periodic checkpoint is due (none at the end: the finish phase writes that one).
pub(super) fn due(ctx: &TrainContext, state: &TrainerState) -> bool {
    let (cfg, c) = (ctx.cfg, &state.counters);
    cfg.checkpoint_every > 0 && c.env_steps >= c.next_checkpoint_at && c.env_steps < cfg.total_steps
}

/// Schedules the next periodic checkpoint (before writing this one, which saves the schedule).
pub(super) fn schedule_next(ctx: &TrainContext, state: &mut TrainerState) {
    let c = &mut state.counters;
    while c.next_checkpoint_at <= c.env_steps {
        c.next_checkpoint_at += ctx.cfg.checkpoint_every;
    }
}

/// Writes the checkpoint (and the replay file with `save_replay`), removes the replay files it
/// no longer references, and redraws the learning curve.
pub(super) fn write(
    ctx: &TrainContext,
    state: &TrainerState,
    logs: &RunLogs,
) -> Result<(), TrainError> {
    let (cfg, c, out) = (ctx.cfg, &state.counters, ctx.paths.out.as_path());
    let replay_file = if cfg.save_replay {
        Some(write_replay(
            out,
            &format!("replay-{}.bin", c.env_steps),
            &state.replay,
        )?)
    } else {
        None
    };
    let agent = &state.agent;
    let meta = CheckpointMeta {
        format: checkpoint::FORMAT.into(),
        format_version: checkpoint::FORMAT_VERSION,
        shopfloor_version: shopfloor_core::VERSION.into(),
        kind: CheckpointKind::Training,
        network: ctx.spec.clone(),
        observation: ctx.obs_meta.clone(),
        scenario: ScenarioMeta {
            name: ctx.scenario.name.clone(),
            hash: ctx.scenario.content_hash(),
        },
        config: cfg.clone(),
        progress: Progress {
            env_steps: c.env_steps,
            updates: agent.updates(),
            episodes: logs.episodes.rows(),
            eval_rows: logs.eval.rows(),
        },
        training: Some(TrainingState {
            rng_explore: RngState::capture(&state.explore),
            rng_replay: RngState::capture(&state.replay_rng),
            next_train_at: c.next_train_at,
            next_eval_at: c.next_eval_at,
            next_checkpoint_at: c.next_checkpoint_at,
            next_episode: c.next_episode,
            adam_step: agent.optimizer_state().map_or(0, |(s, _)| s),
            slots: state.slots.iter().map(Slot::state).collect(),
            replay: replay_file.clone(),
            best: state.best,
        }),
        ensemble: None,
    };
    checkpoint::write(&ctx.paths.checkpoint, &meta, &tensors_of(agent)?)?;
    // The new checkpoint is committed: older replay files are no longer referenced.
    if let Ok(rd) = std::fs::read_dir(out) {
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            let keep = replay_file.as_ref().is_some_and(|r| r.file == name);
            if name.starts_with("replay-") && name.ends_with(".bin") && !keep {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
    plot_curve(out, &ctx.opts.label, cfg, &logs.history);
    Ok(())
}

/// A tensor as [`checkpoint::write`] takes it: name, shape, values.
type NamedTensor = (String, Vec<usize>, Vec<f32>);

/// The tensors of a training checkpoint: both networks and Adam's moments.
fn tensors_of(agent: &Agent) -> Result<Vec<NamedTensor>, NetError> {
    let mut out = Vec::new();
    for (prefix, net) in [("online.", agent.online()), ("target.", agent.target())] {
        for (name, var) in net.params().iter() {
            out.push((
                format!("{prefix}{name}"),
                var.dims().to_vec(),
                var.as_tensor().flatten_all()?.to_vec1::<f32>()?,
            ));
        }
    }
    if let Some((_, moments)) = agent.optimizer_state() {
        for ((name, var), (m, v)) in agent.online().params().iter().zip(moments) {
            out.push((format!("adam.m.{name}"), var.dims().to_vec(), m.clone()));
            out.push((format!("adam.v.{name}"), var.dims().to_vec(), v.clone()));
        }
    }
    Ok(out)
}

/// A policy checkpoint (only the online network) of a network trained on `env`'s observation.
pub fn export_policy(
    path: &Path,
    net: &QNet,
    env: &Env,
    config: &TrainConfig,
    progress: Progress,
) -> Result<(), TrainError> {
    let meta = CheckpointMeta {
        format: checkpoint::FORMAT.into(),
        format_version: checkpoint::FORMAT_VERSION,
        shopfloor_version: shopfloor_core::VERSION.into(),
        kind: CheckpointKind::Policy,
        network: net.spec().clone(),
        observation: ObservationMeta::of_env(env),
        scenario: ScenarioMeta {
            name: env.scenario().name.clone(),
            hash: env.scenario().content_hash(),
        },
        config: config.clone(),
        progress,
        training: None,
        ensemble: None,
    };
    let mut tensors = Vec::new();
    for (name, var) in net.params().iter() {
        tensors.push((
            format!("online.{name}"),
            var.dims().to_vec(),
            var.as_tensor()
                .flatten_all()
                .map_err(NetError::from)?
                .to_vec1::<f32>()
                .map_err(NetError::from)?,
        ));
    }
    checkpoint::write(path, &meta, &tensors)?;
    Ok(())
}

/// Redraws `learning_curve.png` (a warning, not an error, when it cannot be drawn).
fn plot_curve(out: &Path, label: &str, cfg: &TrainConfig, history: &[(f64, bool)]) {
    if history.is_empty() {
        return;
    }
    let name = if label.is_empty() {
        format!("{} {}", cfg.fusion, cfg.algo.label().to_uppercase())
    } else {
        label.to_string()
    };
    let rewards: Vec<f64> = history.iter().map(|h| h.0).collect();
    if let Err(e) = shopfloor_report::plot::learning_curves(
        &out.join("learning_curve.png"),
        &format!("Rewards per training episode: {name}"),
        &[(name.clone(), rewards)],
        cfg.log_window,
    ) {
        tracing::warn!("learning curve not written: {e:#}");
    }
}
