//! Running one unit: the episodes of one arm, one per lane, stepped in lockstep so a batched
//! policy sees all running lanes' observations at once. Each lane is a
//! [`shopfloor_core::episode::EpisodeRun`], so with one lane this is exactly
//! [`shopfloor_core::episode::run_episode`] (a test checks it).

use shopfloor_core::Env;
use shopfloor_core::episode::{EpisodeResult, EpisodeRun, StepObserver};
use shopfloor_core::policy::PolicyContext;

use crate::policies::BatchPolicy;

/// Where a unit's per-step observer goes: lane `lane`'s environment.
pub struct LaneObserver<'a> {
    /// The lane to watch.
    pub lane: usize,
    /// The observer.
    pub observer: &'a mut dyn StepObserver,
}

/// Runs episode `episodes[i] = (seed, episode)` in `envs[i]` for every lane, in lockstep.
///
/// Returns one result per lane, in lane order, or the first error (an environment's, or the
/// policy's, e.g. an action outside the action table).
pub fn run_lanes(
    envs: &mut [Env],
    policy: &mut dyn BatchPolicy,
    episodes: &[(u64, u64)],
    record_trajectories: bool,
    mut watch: Option<LaneObserver<'_>>,
) -> Result<Vec<EpisodeResult>, String> {
    let n = episodes.len();
    assert!(envs.len() >= n, "one environment per lane");
    let mut runs = Vec::with_capacity(n);
    for (lane, &(seed, episode)) in episodes.iter().enumerate() {
        let env = &mut envs[lane];
        runs.push(EpisodeRun::start(env, seed, episode, record_trajectories));
        policy.reset(lane, &PolicyContext::from_env(env));
        if let Some(w) = watch.as_mut().filter(|w| w.lane == lane) {
            w.observer.observe(env, 0.0);
        }
    }
    let mut active: Vec<usize> = (0..n).collect();
    let mut actions = Vec::with_capacity(n);
    while !active.is_empty() {
        actions.clear();
        {
            let observations: Vec<_> = active.iter().map(|&l| envs[l].observation()).collect();
            let contexts: Vec<_> = active
                .iter()
                .map(|&l| PolicyContext::from_env(&envs[l]))
                .collect();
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
            let (reward, done) = runs[lane].step(env, action).map_err(|e| e.to_string())?;
            if let Some(w) = watch.as_mut().filter(|w| w.lane == lane) {
                w.observer.observe(env, reward);
            }
            if !done {
                still.push(lane);
            }
        }
        active = still;
    }
    runs.into_iter()
        .zip(envs.iter())
        .map(|(run, env)| run.finish(env).map_err(|e| e.to_string()))
        .collect()
}
