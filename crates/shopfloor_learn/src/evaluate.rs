//! Greedy evaluation of a network on held-out seeds: several environments step together, one
//! batched forward pass per step chooses all their actions. Results are ordered by episode
//! index, so they do not depend on the number of environments or threads.

use rayon::ThreadPool;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use shopfloor_core::Env;
use shopfloor_core::episode::EpisodeResult;
use shopfloor_core::lockstep::{LaneActor, LockstepError, LockstepOptions, run_lockstep};
use shopfloor_report::stats::{mean_interval, wilson};

use crate::net::{NetError, QNet, argmax};

/// Why an evaluation failed.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// The network failed.
    #[error("network: {0}")]
    Net(#[from] NetError),
    /// An environment refused a step, or an episode could not be summarised.
    #[error("episode: {0}")]
    Lockstep(#[from] LockstepError),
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
/// the running environments together (on core's lockstep runner, as the evaluator does).
/// Results are in episode order.
pub fn greedy_evaluate(
    net: &QNet,
    envs: &mut [Env],
    pool: Option<&ThreadPool>,
    seed: u64,
    episodes: u64,
) -> Result<Vec<EpisodeResult>, EvalError> {
    let queue: Vec<(u64, u64)> = (0..episodes).map(|e| (seed, e)).collect();
    let options = LockstepOptions {
        pool,
        ..LockstepOptions::default()
    };
    run_lockstep(envs, &queue, &mut Greedy(net), options)
}

/// The network's greedy action for every running lane, from one batched forward pass.
struct Greedy<'n>(&'n QNet);

impl LaneActor for Greedy<'_> {
    type Error = EvalError;

    fn start(&mut self, _lane: usize, _env: &Env) {}

    fn act(
        &mut self,
        _lanes: &[usize],
        envs: &[&Env],
        actions: &mut Vec<usize>,
    ) -> Result<(), EvalError> {
        let images: Vec<&[f32]> = if self.0.spec().image.is_some() {
            envs.iter()
                .map(|env| env.observation().image.as_slice())
                .collect()
        } else {
            Vec::new()
        };
        let vectors: Vec<&[f32]> = envs
            .iter()
            .map(|env| env.observation().vector.as_slice())
            .collect();
        let q = self.0.q_values(&images, &vectors)?;
        actions.extend(q.iter().map(|q| argmax(q)));
        Ok(())
    }
}
