//! Running one episode of a policy in an environment and summarising it: the building block of
//! `shopfloor run`, evaluation batches, replays and greedy evaluation.
//!
//! [`EpisodeRun`] is the one place an episode is reset, stepped, traced and summarised into an
//! [`EpisodeResult`]; [`run_episode`] drives it with one [`Policy`], and the evaluator's lanes
//! drive several at once.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::components::Collision;
use crate::env::{Env, EnvError};
use crate::mission::Outcome;
use crate::policy::{Policy, PolicyContext};

/// The summary of one finished episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeResult {
    /// Seed of the episode.
    pub seed: u64,
    /// Episode index within the seed.
    pub episode: u64,
    /// How it ended.
    pub outcome: Outcome,
    /// Sum of rewards.
    pub reward: f64,
    /// Control steps taken.
    pub steps: u32,
    /// Gates passed in order.
    pub gates_passed: usize,
    /// Robot path length, metres.
    pub path_length: f64,
    /// The collision that ended it, if one did.
    pub collision: Option<Collision>,
    /// Plugin metrics.
    pub metrics: BTreeMap<String, f64>,
    /// Robot positions after reset and every step, when recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trajectory: Option<Vec<(f64, f64)>>,
}

impl EpisodeResult {
    /// Whether every gate was passed in order.
    pub fn success(&self) -> bool {
        self.outcome == Outcome::Success
    }

    /// The summary of episode `(seed, episode)` that just ended in `env`, from its info.
    pub fn from_env(
        env: &Env,
        seed: u64,
        episode: u64,
        trajectory: Option<Vec<(f64, f64)>>,
    ) -> Result<Self, EpisodeError> {
        let info = env.info();
        Ok(Self {
            seed,
            episode,
            outcome: info
                .outcome
                .ok_or(EpisodeError::NoOutcome { seed, episode })?,
            reward: info.episode_reward,
            steps: info.step,
            gates_passed: info.gates_passed,
            path_length: info.path_length,
            collision: info.collision,
            metrics: info.metrics.clone(),
            trajectory,
        })
    }
}

/// Why an episode could not be run to its end.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EpisodeError {
    /// The environment refused a step; an action outside the table is
    /// [`EnvError::InvalidAction`], which names the action and the table size.
    #[error("{0}")]
    Env(#[from] EnvError),
    /// The episode was summarised before it had an outcome.
    #[error("episode {episode} of seed {seed} has no outcome: it has not ended")]
    NoOutcome {
        /// Seed of the episode.
        seed: u64,
        /// Episode index within the seed.
        episode: u64,
    },
}

/// Called after reset and after every step of [`run_episode`] (recorders, visualisers).
pub trait StepObserver {
    /// The environment after reset (`step = 0`) or after a step, with that step's reward.
    fn observe(&mut self, env: &Env, reward: f64);
}

impl StepObserver for () {
    fn observe(&mut self, _env: &Env, _reward: f64) {}
}

/// One episode in progress in one environment: resets it, steps it, records the robot's
/// positions when asked, and summarises it at the end.
#[derive(Debug, Clone)]
pub struct EpisodeRun {
    seed: u64,
    episode: u64,
    trajectory: Option<Vec<(f64, f64)>>,
}

impl EpisodeRun {
    /// Resets `env` to episode `(seed, episode)`; with `record_trajectory` the robot's
    /// position is kept after the reset and after every step.
    pub fn start(env: &mut Env, seed: u64, episode: u64, record_trajectory: bool) -> Self {
        env.reset_episode(seed, episode);
        let trajectory = record_trajectory.then(|| {
            let p = env.truth().pose;
            vec![(p.x, p.y)]
        });
        Self {
            seed,
            episode,
            trajectory,
        }
    }

    /// Applies `action`; returns the step's reward and whether the episode ended.
    pub fn step(&mut self, env: &mut Env, action: usize) -> Result<(f64, bool), EpisodeError> {
        let step = env.step(action)?;
        let (reward, done) = (step.reward, step.terminated || step.truncated);
        if let Some(t) = self.trajectory.as_mut() {
            let p = env.truth().pose;
            t.push((p.x, p.y));
        }
        Ok((reward, done))
    }

    /// The summary of the episode, which must have ended in `env`.
    pub fn finish(self, env: &Env) -> Result<EpisodeResult, EpisodeError> {
        EpisodeResult::from_env(env, self.seed, self.episode, self.trajectory)
    }
}

/// Resets `env` to episode `(seed, episode)` and runs `policy` until the episode ends.
///
/// A policy that chooses an action outside the action table ends the run with
/// [`EpisodeError::Env`] naming the action and the table size.
pub fn run_episode(
    env: &mut Env,
    policy: &mut dyn Policy,
    seed: u64,
    episode: u64,
    record_trajectory: bool,
    observer: &mut dyn StepObserver,
) -> Result<EpisodeResult, EpisodeError> {
    let mut run = EpisodeRun::start(env, seed, episode, record_trajectory);
    policy.reset(&PolicyContext::from_env(env));
    observer.observe(env, 0.0);
    loop {
        let action = policy.act(env.observation(), &PolicyContext::from_env(env));
        let (reward, done) = run.step(env, action)?;
        observer.observe(env, reward);
        if done {
            return run.finish(env);
        }
    }
}
