//! Greedy evaluation of a network on held-out seeds: several environments step together, one
//! batched forward pass per step chooses all their actions. Results are ordered by episode
//! index, so they do not depend on the number of environments or threads.

use rayon::ThreadPool;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use shopfloor_core::episode::{EpisodeError, EpisodeResult};
use shopfloor_core::{Env, EnvError};
use shopfloor_report::stats::{mean_interval, wilson};

use crate::net::{NetError, QNet, argmax};

/// Why an evaluation failed.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// The environment refused a step.
    #[error("environment: {0}")]
    Env(#[from] EnvError),
    /// The network failed.
    #[error("network: {0}")]
    Net(#[from] NetError),
    /// An episode could not be summarised.
    #[error("episode: {0}")]
    Episode(#[from] EpisodeError),
}

/// Runs `f` on every item, on `pool` if given (in parallel), else in order on this thread.
pub(crate) fn for_each_mut<T: Send>(
    pool: Option<&ThreadPool>,
    items: &mut [T],
    f: impl Fn(&mut T) + Sync + Send,
) {
    match pool {
        Some(p) if items.len() > 1 => p.install(|| items.par_iter_mut().for_each(&f)),
        _ => items.iter_mut().for_each(f),
    }
}

/// Aggregates of an evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalSummary {
    /// Seed of the episodes.
    pub seed: u64,
    /// Episodes run.
    pub episodes: u64,
    /// Successful episodes.
    pub successes: u64,
    /// Success rate.
    pub success_rate: f64,
    /// Its 95% Wilson interval.
    pub success_ci: (f64, f64),
    /// Mean episode reward.
    pub mean_reward: f64,
    /// Its 95% t interval.
    pub reward_ci: (f64, f64),
    /// Mean gates passed.
    pub mean_gates: f64,
    /// Mean episode length in steps.
    pub mean_steps: f64,
}

impl EvalSummary {
    /// Summarises results.
    pub fn of(seed: u64, results: &[EpisodeResult]) -> Self {
        let n = results.len() as u64;
        let successes = results.iter().filter(|r| r.success()).count() as u64;
        let rewards: Vec<f64> = results.iter().map(|r| r.reward).collect();
        let sr = wilson(successes, n);
        let rw = mean_interval(&rewards);
        let mean = |f: &dyn Fn(&EpisodeResult) -> f64| {
            results.iter().map(f).sum::<f64>() / n.max(1) as f64
        };
        Self {
            seed,
            episodes: n,
            successes,
            success_rate: sr.value,
            success_ci: (sr.lo, sr.hi),
            mean_reward: rw.value,
            reward_ci: (rw.lo, rw.hi),
            mean_gates: mean(&|r| r.gates_passed as f64),
            mean_steps: mean(&|r| r.steps as f64),
        }
    }
}

/// Runs episodes `0..episodes` of `seed` greedily with `net` on `envs` (at least one), stepping
/// the running environments together. Results are in episode order.
pub fn greedy_evaluate(
    net: &QNet,
    envs: &mut [Env],
    pool: Option<&ThreadPool>,
    seed: u64,
    episodes: u64,
) -> Result<Vec<EpisodeResult>, EvalError> {
    struct Running<'a> {
        env: &'a mut Env,
        episode: Option<u64>,
        action: usize,
        error: Option<EnvError>,
    }
    let mut results: Vec<Option<EpisodeResult>> = vec![None; episodes as usize];
    let mut next = 0u64;
    let mut running: Vec<Running> = envs
        .iter_mut()
        .map(|env| Running {
            env,
            episode: None,
            action: 0,
            error: None,
        })
        .collect();
    for r in &mut running {
        if next < episodes {
            r.env.reset_episode(seed, next);
            r.episode = Some(next);
            next += 1;
        }
    }
    let with_image = net.spec().image.is_some();
    loop {
        let active: Vec<usize> = (0..running.len())
            .filter(|&i| running[i].episode.is_some())
            .collect();
        if active.is_empty() {
            break;
        }
        let q = {
            let images: Vec<&[f32]> = if with_image {
                active
                    .iter()
                    .map(|&i| running[i].env.observation().image.as_slice())
                    .collect()
            } else {
                Vec::new()
            };
            let vectors: Vec<&[f32]> = active
                .iter()
                .map(|&i| running[i].env.observation().vector.as_slice())
                .collect();
            net.q_values(&images, &vectors)?
        };
        for (&i, q) in active.iter().zip(&q) {
            running[i].action = argmax(q);
        }
        for_each_mut(pool, &mut running, |r| {
            if r.episode.is_some()
                && let Err(e) = r.env.step(r.action)
            {
                r.error = Some(e);
            }
        });
        for r in &mut running {
            if let Some(e) = r.error.take() {
                return Err(e.into());
            }
            let Some(ep) = r.episode else { continue };
            if r.env.is_done() {
                results[ep as usize] = Some(EpisodeResult::from_env(r.env, seed, ep, None)?);
                if next < episodes {
                    r.env.reset_episode(seed, next);
                    r.episode = Some(next);
                    next += 1;
                } else {
                    r.episode = None;
                }
            }
        }
    }
    Ok(results
        .into_iter()
        .map(|r| r.expect("every episode ran"))
        .collect())
}
