//! Restoring a run from its checkpoint (part of setup): weights, Adam, RNG positions,
//! counters, the replay buffer, and each environment's unfinished episode, rebuilt by
//! replaying its recorded actions from the episode's seed; the CSV files are cut back to the
//! checkpoint's row counts.

use super::context::TrainContext;
use super::error::{TrainError, io_at};
use super::replay_file::read_replay;
use super::slot::{Slot, capture};
use super::state::{Counters, RunLogs, TrainerState};
use crate::checkpoint::{Checkpoint, CheckpointError, SlotState, TrainingState};
use crate::metrics::{CsvLog, EpisodeRow, EvalRow};

/// Restores `state` from `ck` (already checked to be a training checkpoint of this scenario
/// and config) and reopens the logs.
pub(super) fn restore(
    ctx: &TrainContext,
    state: &mut TrainerState,
    ck: &Checkpoint,
) -> Result<RunLogs, TrainError> {
    let st = ck.meta.training.as_ref().expect("checked when read");
    let ckpt_path = &ctx.paths.checkpoint;
    if ck.meta.network != ctx.spec {
        return Err(CheckpointError::Mismatch {
            path: ckpt_path.clone(),
            reason: format!(
                "the saved network {:?} differs from this environment's {:?}",
                ck.meta.network, ctx.spec
            ),
        }
        .into());
    }
    if let Some(reason) = ck.meta.observation.incompatibility(&ctx.obs_meta) {
        return Err(CheckpointError::Mismatch {
            path: ckpt_path.clone(),
            reason,
        }
        .into());
    }
    if st.slots.len() != state.slots.len() {
        return Err(TrainError::RunFolder(
            "saved environment count differs".into(),
        ));
    }
    restore_learner(ctx, state, ck, st)?;
    let restored_replay = match &st.replay {
        Some(r) => {
            let image_bytes = ctx.encoder.as_ref().map_or(0, |e| e.encoded_len());
            state.replay =
                read_replay(&ctx.paths.out, r, ctx.cfg, image_bytes, ctx.spec.vector_len)?;
            true
        }
        None => false,
    };
    state.counters = Counters {
        env_steps: ck.meta.progress.env_steps,
        next_train_at: st.next_train_at,
        next_eval_at: st.next_eval_at,
        next_checkpoint_at: st.next_checkpoint_at,
        next_episode: st.next_episode,
    };
    for (slot, s) in state.slots.iter_mut().zip(&st.slots) {
        replay_episode(ctx, slot, s)?;
        if restored_replay {
            let same = state
                .replay
                .obs(s.obs_id)
                .is_some_and(|(img, v)| img == slot.enc.as_slice() && v == slot.vec.as_slice());
            if !same {
                return Err(TrainError::RunFolder(format!(
                    "resuming: replaying episode {} does not reproduce the saved observation \
                     (scenario, plugins or code changed since the checkpoint?)",
                    s.episode
                )));
            }
            slot.obs_id = s.obs_id;
        } else {
            slot.obs_id = state.replay.push_obs(&slot.enc, &slot.vec);
        }
    }
    let paths = &ctx.paths;
    let (episodes, rows) = CsvLog::<EpisodeRow>::resume(&paths.episodes, ck.meta.progress.episodes)
        .map_err(io_at(&paths.episodes))?;
    let history = rows.iter().map(|r| (r.reward, r.success)).collect();
    let (eval, _) = CsvLog::<EvalRow>::resume(&paths.eval, ck.meta.progress.eval_rows)
        .map_err(io_at(&paths.eval))?;
    Ok(RunLogs {
        episodes,
        eval,
        history,
    })
}

/// The networks, Adam's moments and step, and the two random streams.
fn restore_learner(
    ctx: &TrainContext,
    state: &mut TrainerState,
    ck: &Checkpoint,
    st: &TrainingState,
) -> Result<(), TrainError> {
    let corrupt = |reason: String| CheckpointError::Corrupt {
        path: ctx.paths.checkpoint.clone(),
        reason,
    };
    let agent = &mut state.agent;
    agent
        .online()
        .params()
        .load_from("online.", |n| ck.tensor(n))
        .map_err(corrupt)?;
    agent
        .target()
        .params()
        .load_from("target.", |n| ck.tensor(n))
        .map_err(corrupt)?;
    let mut moments = Vec::new();
    for (name, _) in agent.online().params().iter() {
        let get = |k: String| {
            ck.tensors
                .get(&k)
                .map(|(_, d)| d.clone())
                .ok_or_else(|| corrupt(format!("tensor `{k}` is missing")))
        };
        moments.push((
            get(format!("adam.m.{name}"))?,
            get(format!("adam.v.{name}"))?,
        ));
    }
    agent.restore_optimizer(ck.meta.progress.updates, st.adam_step, moments)?;
    state.explore = st.rng_explore.restore().map_err(corrupt)?;
    state.replay_rng = st.rng_replay.restore().map_err(corrupt)?;
    Ok(())
}

/// Rebuilds `slot`'s unfinished episode `s` by replaying its actions from the episode's seed.
fn replay_episode(ctx: &TrainContext, slot: &mut Slot, s: &SlotState) -> Result<(), TrainError> {
    let seed = ctx.cfg.seed;
    slot.start_episode(s.episode);
    slot.env.reset_episode(seed, s.episode);
    for &a in &s.actions {
        let step = slot.env.step(a as usize)?;
        if step.terminated || step.truncated {
            return Err(TrainError::RunFolder(format!(
                "resuming: episode {} of seed {} ended early while replaying its saved actions \
                 (scenario, plugins or code changed since the checkpoint?)",
                s.episode, seed
            )));
        }
    }
    capture(
        &slot.env,
        ctx.encoder.as_ref(),
        &mut slot.enc,
        &mut slot.vec,
    );
    slot.actions = s.actions.clone();
    slot.ep_reward = s.reward;
    slot.loss_sum = s.loss_sum;
    slot.loss_n = s.loss_n;
    Ok(())
}
