//! Running one unit: the episodes of one arm, one per lane, stepped in lockstep so a batched
//! policy sees all running lanes' observations at once, on core's lockstep runner
//! ([`shopfloor_core::lockstep`], which training's validation uses too). With one lane this is
//! exactly [`shopfloor_core::episode::run_episode`] (a test checks it).

use shopfloor_core::episode::{EpisodeResult, StepObserver};
use shopfloor_core::lockstep::{LaneActor, LockstepError, LockstepOptions, run_lockstep};
use shopfloor_core::policy::PolicyContext;
use shopfloor_core::{Env, EnvError};

use crate::policies::BatchPolicy;
use crate::policy_error::PolicyError;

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
    watch: Option<LaneObserver<'_>>,
) -> Result<Vec<EpisodeResult>, RunError> {
    assert!(envs.len() >= episodes.len(), "one environment per lane");
    let options = LockstepOptions {
        record_trajectories,
        pool: None,
        watch: watch.map(|w| (w.lane, w.observer)),
    };
    // As many lanes as episodes, so lane `i` runs episode `i`.
    let lanes = episodes.len();
    run_lockstep(&mut envs[..lanes], episodes, &mut Batch(policy), options)
}

/// A batch policy as the lockstep runner's actor.
struct Batch<'p>(&'p mut dyn BatchPolicy);

/// Why a unit could not be run: an environment could not be built, the policy failed, or the
/// lockstep runner stopped (an environment refused a step, the policy gave the wrong number of
/// actions).
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// An arm's environment could not be built.
    #[error(transparent)]
    Env(#[from] EnvError),
    /// The policy could not be made or could not act.
    #[error(transparent)]
    Policy(#[from] PolicyError),
    /// The lockstep runner stopped.
    #[error(transparent)]
    Lockstep(#[from] LockstepError),
}

impl LaneActor for Batch<'_> {
    type Error = RunError;

    fn start(&mut self, lane: usize, env: &Env) {
        self.0.reset(lane, &PolicyContext::from_env(env));
    }

    fn act(
        &mut self,
        lanes: &[usize],
        envs: &[&Env],
        actions: &mut Vec<usize>,
    ) -> Result<(), RunError> {
        let observations: Vec<_> = envs.iter().map(|env| env.observation()).collect();
        let contexts: Vec<_> = envs
            .iter()
            .map(|env| PolicyContext::from_env(env))
            .collect();
        self.0
            .act_batch(lanes, &observations, &contexts, actions)
            .map_err(RunError::Policy)
    }
}
