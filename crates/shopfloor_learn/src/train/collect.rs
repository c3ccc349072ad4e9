//! The collect phase, steps (1) to (5) of an iteration: exploration draws in environment
//! order, one batched greedy forward for the others, the environments stepped in parallel,
//! transitions and finished episodes recorded in environment order, and the finished
//! environments reset in parallel.

use rand::RngExt;
use shopfloor_core::mission::Outcome;

use super::context::TrainContext;
use super::error::{TrainError, io_at};
use super::scratch::Scratch;
use super::state::{RunLogs, TrainerState};
use crate::evaluate::for_each_mut;
use crate::metrics::EpisodeRow;
use crate::net::{NetError, NetInput, QNet};

/// Collects one transition from every environment.
pub(super) fn collect(
    ctx: &TrainContext,
    state: &mut TrainerState,
    logs: &mut RunLogs,
    scratch: &mut Scratch,
) -> Result<(), TrainError> {
    choose_actions(ctx, state, scratch)?;
    // (3) step in parallel.
    let enc_ref = ctx.encoder.as_ref();
    for_each_mut(ctx.pool.as_ref(), &mut state.slots, |s| s.step(enc_ref));
    let any_done = record_transitions(ctx, state, logs)?;
    // (5) resets in parallel, then their observations enter the buffer in order.
    if any_done {
        let seed = ctx.cfg.seed;
        for_each_mut(ctx.pool.as_ref(), &mut state.slots, |s| {
            s.reset(seed, enc_ref)
        });
        for s in &mut state.slots {
            if let Some(ep) = s.pending_reset {
                s.start_episode(ep);
                s.obs_id = state.replay.push_obs(&s.enc, &s.vec);
            }
        }
    }
    Ok(())
}

/// (1) and (2): exploration draws in environment order, then one batched forward.
fn choose_actions(
    ctx: &TrainContext,
    state: &mut TrainerState,
    scratch: &mut Scratch,
) -> Result<(), TrainError> {
    let eps = ctx.cfg.exploration.epsilon(state.counters.env_steps);
    let n_actions = ctx.spec.actions;
    let guide = ctx.cfg.exploration.guide;
    let greedy = &mut scratch.greedy;
    greedy.clear();
    for (i, s) in state.slots.iter_mut().enumerate() {
        let u: f64 = state.explore.random();
        if u < eps {
            // The guide's draw is taken only when guiding is on, so plain runs keep their
            // streams.
            if guide > 0.0 && state.explore.random::<f64>() < guide {
                s.action = s.guide_action();
            } else {
                s.action = state.explore.random_range(0..n_actions);
            }
        } else {
            greedy.push(i);
        }
    }
    if greedy.is_empty() {
        return Ok(());
    }
    let slots = &mut state.slots;
    let images: Vec<Vec<f32>> = match &ctx.encoder {
        Some(e) => greedy
            .iter()
            .map(|&i| {
                let mut v = Vec::with_capacity(e.encoded_len());
                e.decode_into(&slots[i].enc, &mut v);
                v
            })
            .collect(),
        None => Vec::new(),
    };
    let input = patches_input(
        state.agent.online(),
        &images,
        greedy.iter().map(|&i| slots[i].vec.as_slice()),
    )?;
    for (&i, a) in greedy.iter().zip(state.agent.greedy(&input)?) {
        slots[i].action = a;
    }
    Ok(())
}

/// (4) bookkeeping in environment order: the transitions enter the replay buffer, finished
/// episodes are logged and handed the next episode index. Whether any episode finished.
fn record_transitions(
    ctx: &TrainContext,
    state: &mut TrainerState,
    logs: &mut RunLogs,
) -> Result<bool, TrainError> {
    let cfg = ctx.cfg;
    let c = &mut state.counters;
    let replay = &mut state.replay;
    let mut any_done = false;
    for s in &mut state.slots {
        if let Some(e) = s.error.take() {
            return Err(e.into());
        }
        let s2 = replay.push_obs(&s.next_enc, &s.next_vec);
        replay.push(s.obs_id, s.action, s.reward as f32, s.terminated, s2);
        s.obs_id = s2;
        std::mem::swap(&mut s.enc, &mut s.next_enc);
        std::mem::swap(&mut s.vec, &mut s.next_vec);
        s.ep_reward += s.reward;
        s.actions.push(s.action as u8);
        c.env_steps += 1;
        if s.done {
            let info = s.env.info();
            let outcome = info.outcome.unwrap_or(Outcome::TimeLimit);
            let row = EpisodeRow {
                episode: logs.episodes.rows(),
                env_steps: c.env_steps,
                seed_episode: s.episode,
                reward: info.episode_reward,
                steps: info.step,
                success: outcome == Outcome::Success,
                gates_passed: info.gates_passed,
                outcome: outcome.label(),
                epsilon: cfg.exploration.epsilon(c.env_steps),
                mean_loss: (s.loss_n > 0).then(|| s.loss_sum / s.loss_n as f64),
            };
            logs.history.push((row.reward, row.success));
            logs.episodes
                .append(&row)
                .map_err(io_at(&ctx.paths.episodes))?;
            s.pending_reset = Some(c.next_episode);
            c.next_episode += 1;
            any_done = true;
        }
    }
    Ok(any_done)
}

/// The network input of a batch of decoded images (conv1 patches) and vectors.
fn patches_input<'a>(
    net: &QNet,
    images: &[Vec<f32>],
    vectors: impl Iterator<Item = &'a [f32]>,
) -> Result<NetInput, NetError> {
    use candle_core::{Device, Tensor};
    let vectors: Vec<&[f32]> = vectors.collect();
    let b = vectors.len();
    let image = match net.encoder() {
        Some(e) => {
            let g = e.geometry();
            let flat: Vec<f32> = images.iter().flatten().copied().collect();
            Some(Tensor::from_vec(
                flat,
                (b * g.patches(), g.patch_len()),
                &Device::Cpu,
            )?)
        }
        None => None,
    };
    let v = net.spec().vector_len;
    let vector = if v > 0 {
        let flat: Vec<f32> = vectors.iter().flat_map(|x| x.iter().copied()).collect();
        Some(Tensor::from_vec(flat, (b, v), &Device::Cpu)?)
    } else {
        None
    };
    Ok(NetInput {
        batch: b,
        image,
        vector,
    })
}
