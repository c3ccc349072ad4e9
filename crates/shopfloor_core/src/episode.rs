//! Running one episode of a policy in an environment and summarising it: the building block of
//! `shopfloor run`, evaluation batches and replays.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::components::Collision;
use crate::env::Env;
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
}

/// Called after reset and after every step of [`run_episode`] (recorders, visualisers).
pub trait StepObserver {
    /// The environment after reset (`step = 0`) or after a step, with that step's reward.
    fn observe(&mut self, env: &Env, reward: f64);
}

impl StepObserver for () {
    fn observe(&mut self, _env: &Env, _reward: f64) {}
}

/// Resets `env` to episode `(seed, episode)` and runs `policy` until the episode ends.
pub fn run_episode(
    env: &mut Env,
    policy: &mut dyn Policy,
    seed: u64,
    episode: u64,
    record_trajectory: bool,
    observer: &mut dyn StepObserver,
) -> EpisodeResult {
    env.reset_episode(seed, episode);
    let scenario = env.scenario_arc();
    fn ctx<'a>(env: &'a Env, scenario: &'a crate::scenario::Scenario) -> PolicyContext<'a> {
        PolicyContext {
            truth: env.truth(),
            map: env.floor_map(),
            scenario,
            streams: env.streams(),
        }
    }
    policy.reset(&ctx(env, &scenario));
    observer.observe(env, 0.0);
    let mut trajectory = record_trajectory.then(|| {
        let p = env.truth().pose;
        vec![(p.x, p.y)]
    });
    loop {
        let action = policy.act(env.observation(), &ctx(env, &scenario));
        let step = env
            .step(action)
            .expect("the policy chose an action inside the action space");
        let (reward, done) = (step.reward, step.terminated || step.truncated);
        observer.observe(env, reward);
        if let Some(t) = trajectory.as_mut() {
            let p = env.truth().pose;
            t.push((p.x, p.y));
        }
        if done {
            break;
        }
    }
    let info = env.info();
    EpisodeResult {
        seed,
        episode,
        outcome: info.outcome.expect("a finished episode has an outcome"),
        reward: info.episode_reward,
        steps: info.step,
        gates_passed: info.gates_passed,
        path_length: info.path_length,
        collision: info.collision,
        metrics: info.metrics.clone(),
        trajectory,
    }
}
