//! Running one unit: the episodes of one arm, one per lane, stepped in lockstep so a batched
//! policy sees all running lanes' observations at once. With one lane this is exactly
//! [`shopfloor_core::episode::run_episode`] (a test checks it).

use shopfloor_core::Env;
use shopfloor_core::episode::{EpisodeResult, StepObserver};
use shopfloor_core::policy::PolicyContext;

use crate::policies::BatchPolicy;

fn context(env: &Env) -> PolicyContext<'_> {
    PolicyContext {
        truth: env.truth(),
        map: env.floor_map(),
        scenario: env.scenario(),
        streams: env.streams(),
    }
}

/// Where a unit's per-step observer goes: lane `lane`'s environment.
pub struct LaneObserver<'a> {
    /// The lane to watch.
    pub lane: usize,
    /// The observer.
    pub observer: &'a mut dyn StepObserver,
}

/// Runs episode `episodes[i] = (seed, episode)` in `envs[i]` for every lane, in lockstep.
///
/// Returns one result per lane, in lane order, or the first environment error.
pub fn run_lanes(
    envs: &mut [Env],
    policy: &mut dyn BatchPolicy,
    episodes: &[(u64, u64)],
    record_trajectories: bool,
    mut watch: Option<LaneObserver<'_>>,
) -> Result<Vec<EpisodeResult>, String> {
    let n = episodes.len();
    assert!(envs.len() >= n, "one environment per lane");
    let mut trajectories: Vec<Option<Vec<(f64, f64)>>> = vec![None; n];
    for (lane, &(seed, episode)) in episodes.iter().enumerate() {
        let env = &mut envs[lane];
        env.reset_episode(seed, episode);
        policy.reset(lane, &context(env));
        if let Some(w) = watch.as_mut().filter(|w| w.lane == lane) {
            w.observer.observe(env, 0.0);
        }
        if record_trajectories {
            let p = env.truth().pose;
            trajectories[lane] = Some(vec![(p.x, p.y)]);
        }
    }
    let mut active: Vec<usize> = (0..n).collect();
    let mut actions = Vec::with_capacity(n);
    while !active.is_empty() {
        actions.clear();
        {
            let observations: Vec<_> = active.iter().map(|&l| envs[l].observation()).collect();
            let contexts: Vec<_> = active.iter().map(|&l| context(&envs[l])).collect();
            policy.act_batch(&active, &observations, &contexts, &mut actions)?;
        }
        if actions.len() != active.len() {
            return Err(format!(
                "the policy returned {} actions for {} environments",
                actions.len(),
                active.len()
            ));
        }
        let mut still = Vec::with_capacity(active.len());
        for (&lane, &action) in active.iter().zip(&actions) {
            let env = &mut envs[lane];
            let step = env.step(action).map_err(|e| e.to_string())?;
            let (reward, done) = (step.reward, step.terminated || step.truncated);
            if let Some(w) = watch.as_mut().filter(|w| w.lane == lane) {
                w.observer.observe(env, reward);
            }
            if let Some(t) = trajectories[lane].as_mut() {
                let p = env.truth().pose;
                t.push((p.x, p.y));
            }
            if !done {
                still.push(lane);
            }
        }
        active = still;
    }
    let mut out = Vec::with_capacity(n);
    for (lane, &(seed, episode)) in episodes.iter().enumerate() {
        let info = envs[lane].info();
        out.push(EpisodeResult {
            seed,
            episode,
            outcome: info.outcome.ok_or("a finished episode has no outcome")?,
            reward: info.episode_reward,
            steps: info.step,
            gates_passed: info.gates_passed,
            path_length: info.path_length,
            collision: info.collision,
            metrics: info.metrics.clone(),
            trajectory: trajectories[lane].take(),
        });
    }
    Ok(out)
}
