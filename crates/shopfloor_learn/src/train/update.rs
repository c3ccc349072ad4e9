//! The update phase, step (6) of an iteration: every update round that is due (one per
//! `train_freq` steps past `learning_starts`) runs `gradient_steps` updates on batches sampled
//! from the replay stream, once the buffer holds a batch. Each loss counts towards the mean
//! loss of every running episode.

use super::context::TrainContext;
use super::error::TrainError;
use super::state::TrainerState;
use crate::net::NetError;

/// Runs the due update rounds.
pub(super) fn update(ctx: &TrainContext, state: &mut TrainerState) -> Result<(), TrainError> {
    let cfg = ctx.cfg;
    let c = &mut state.counters;
    while c.env_steps >= c.next_train_at {
        if state.replay.len() >= cfg.batch_size {
            for _ in 0..cfg.gradient_steps {
                let batch = state
                    .replay
                    .sample(&mut state.replay_rng, cfg.batch_size, ctx.encoder.as_ref())
                    .map_err(NetError::from)?;
                let loss = state.agent.update(&batch)? as f64;
                for s in &mut state.slots {
                    s.loss_sum += loss;
                    s.loss_n += 1;
                }
            }
        }
        c.next_train_at += cfg.train_freq;
    }
    Ok(())
}
