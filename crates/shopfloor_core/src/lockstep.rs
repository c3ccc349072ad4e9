//! Several environments stepped in lockstep through a queue of episodes: the one episode
//! runner behind the evaluator's units (`shopfloor_eval`) and training's greedy validation
//! (`shopfloor_learn`).
//!
//! At every step one [`LaneActor::act`] call chooses the actions of every running lane (one
//! batched network forward, or each lane's own policy), then the lanes step, on a thread pool
//! when one is given. A lane whose episode ends takes the next episode of the queue. Results
//! come in queue order, and every episode runs alone in its environment, so they depend neither
//! on the number of lanes nor on which lane ran which episode nor on the thread count. With one
//! lane and one episode this is [`run_episode`](crate::episode::run_episode).

use rayon::ThreadPool;
use rayon::prelude::*;

use crate::env::Env;
use crate::episode::{EpisodeError, EpisodeResult, EpisodeRun, StepObserver};

/// Chooses the actions of the running lanes.
pub trait LaneActor {
    /// Why it could not act; a lockstep run also stops with its own [`LockstepError`]s.
    type Error: From<LockstepError>;

    /// Lane `lane` has started an episode in `env` (reset).
    fn start(&mut self, lane: usize, env: &Env);

    /// Appends one action for each of `lanes` (ascending; `envs[k]` is lane `lanes[k]`'s
    /// environment) to `actions`, which the caller cleared.
    fn act(
        &mut self,
        lanes: &[usize],
        envs: &[&Env],
        actions: &mut Vec<usize>,
    ) -> Result<(), Self::Error>;
}

/// Why a lockstep run stopped, other than its actor's own errors.
#[derive(Debug, thiserror::Error)]
pub enum LockstepError {
    /// The actor gave a different number of actions than there are running lanes.
    #[error("the policy returned {got} actions for {want} environments")]
    ActionCount {
        /// Actions given.
        got: usize,
        /// Lanes running.
        want: usize,
    },
    /// An environment refused a step, or an episode could not be summarised.
    #[error(transparent)]
    Episode(#[from] EpisodeError),
}

/// How a lockstep run runs.
#[derive(Default)]
pub struct LockstepOptions<'a> {
    /// Keep the robot's trajectory in every result.
    pub record_trajectories: bool,
    /// Step the lanes on this pool (in parallel); `None` steps them in order on this thread.
    pub pool: Option<&'a ThreadPool>,
    /// An observer of one episode (its index in the queue): called after its reset with reward
    /// 0 and after every step with the step's reward.
    pub watch: Option<(usize, &'a mut dyn StepObserver)>,
}

/// One environment and the episode it is running.
struct Lane<'e> {
    env: &'e mut Env,
    /// The queue index of its episode and the run, while one is running.
    job: Option<(usize, EpisodeRun)>,
    action: usize,
    stepped: Option<Result<(f64, bool), EpisodeError>>,
}

/// Runs every episode `(seed, episode)` of `episodes` in one of `envs`, lanes stepped together,
/// and returns their results in the order of `episodes`, or the first error (lanes in order).
///
/// # Panics
/// When `envs` is empty and `episodes` is not.
pub fn run_lockstep<A: LaneActor>(
    envs: &mut [Env],
    episodes: &[(u64, u64)],
    actor: &mut A,
    mut options: LockstepOptions<'_>,
) -> Result<Vec<EpisodeResult>, A::Error> {
    assert!(
        !envs.is_empty() || episodes.is_empty(),
        "a lockstep run needs an environment"
    );
    let mut results: Vec<Option<EpisodeResult>> = (0..episodes.len()).map(|_| None).collect();
    let mut lanes: Vec<Lane> = envs
        .iter_mut()
        .map(|env| Lane {
            env,
            job: None,
            action: 0,
            stepped: None,
        })
        .collect();
    let mut next = 0;
    for (i, lane) in lanes.iter_mut().enumerate() {
        if next < episodes.len() {
            start(lane, i, next, episodes[next], actor, &mut options);
            next += 1;
        }
    }
    let mut actions = Vec::with_capacity(lanes.len());
    loop {
        let active: Vec<usize> = (0..lanes.len())
            .filter(|&i| lanes[i].job.is_some())
            .collect();
        if active.is_empty() {
            break;
        }
        actions.clear();
        {
            let views: Vec<&Env> = active.iter().map(|&i| &*lanes[i].env).collect();
            actor.act(&active, &views, &mut actions)?;
        }
        if actions.len() != active.len() {
            return Err(LockstepError::ActionCount {
                got: actions.len(),
                want: active.len(),
            }
            .into());
        }
        for (&i, &a) in active.iter().zip(&actions) {
            lanes[i].action = a;
        }
        step_lanes(options.pool, &mut lanes);
        for (i, lane) in lanes.iter_mut().enumerate() {
            let Some(stepped) = lane.stepped.take() else {
                continue;
            };
            let (reward, done) = stepped.map_err(LockstepError::from)?;
            let k = lane.job.as_ref().expect("a stepped lane runs an episode").0;
            if let Some((_, observer)) = options.watch.as_mut().filter(|(w, _)| *w == k) {
                observer.observe(lane.env, reward);
            }
            if done {
                let (k, run) = lane.job.take().expect("a stepped lane runs an episode");
                results[k] = Some(run.finish(lane.env).map_err(LockstepError::from)?);
                if next < episodes.len() {
                    start(lane, i, next, episodes[next], actor, &mut options);
                    next += 1;
                }
            }
        }
    }
    Ok(results
        .into_iter()
        .map(|r| r.expect("every episode ran"))
        .collect())
}

/// Resets lane `i` to queue entry `k`, tells the actor, and shows the watched episode's start.
fn start<A: LaneActor>(
    lane: &mut Lane<'_>,
    i: usize,
    k: usize,
    (seed, episode): (u64, u64),
    actor: &mut A,
    options: &mut LockstepOptions<'_>,
) {
    let run = EpisodeRun::start(lane.env, seed, episode, options.record_trajectories);
    lane.job = Some((k, run));
    actor.start(i, lane.env);
    if let Some((_, observer)) = options.watch.as_mut().filter(|(w, _)| *w == k) {
        observer.observe(lane.env, 0.0);
    }
}

/// Steps every lane that runs an episode with its action, on `pool` if given.
fn step_lanes(pool: Option<&ThreadPool>, lanes: &mut [Lane<'_>]) {
    let step = |lane: &mut Lane<'_>| {
        if let Some((_, run)) = lane.job.as_mut() {
            lane.stepped = Some(run.step(lane.env, lane.action));
        }
    };
    match pool {
        Some(p) if lanes.len() > 1 => p.install(|| lanes.par_iter_mut().for_each(step)),
        _ => lanes.iter_mut().for_each(step),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::episode::run_episode;
    use crate::policy::{Policy, PolicyContext, ScriptedPolicy};
    use crate::prelude::*;

    /// Each lane's own scripted policy.
    struct Scripted(Vec<ScriptedPolicy>);

    impl LaneActor for Scripted {
        type Error = LockstepError;

        fn start(&mut self, lane: usize, env: &Env) {
            self.0[lane].reset(&PolicyContext::from_env(env));
        }

        fn act(
            &mut self,
            lanes: &[usize],
            envs: &[&Env],
            actions: &mut Vec<usize>,
        ) -> Result<(), LockstepError> {
            for (&lane, env) in lanes.iter().zip(envs) {
                let ctx = PolicyContext::from_env(env);
                actions.push(self.0[lane].act(env.observation(), &ctx));
            }
            Ok(())
        }
    }

    fn envs(n: usize) -> Vec<Env> {
        let mut s = Scenario::bundled("factory").unwrap();
        s.sensors.camera.enabled = false;
        s.observation.image = false;
        s.timing.max_steps = crate::scenario::StepLimit::Steps(150);
        (0..n)
            .map(|_| {
                PluginSet::new()
                    .with(TruthObservationPlugin)
                    .build(s.clone())
                    .unwrap()
            })
            .collect()
    }

    fn run(lanes: usize, pool: Option<&ThreadPool>, episodes: &[(u64, u64)]) -> Vec<EpisodeResult> {
        let mut envs = envs(lanes);
        let mut actor = Scripted(vec![ScriptedPolicy::default(); lanes]);
        let options = LockstepOptions {
            record_trajectories: true,
            pool,
            watch: None,
        };
        run_lockstep(&mut envs, episodes, &mut actor, options).unwrap()
    }

    #[test]
    fn results_do_not_depend_on_lanes_or_threads_and_match_run_episode() {
        let episodes: Vec<(u64, u64)> = (0..5).map(|e| (7, e)).collect();
        let one = run(1, None, &episodes);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        assert_eq!(run(3, None, &episodes), one);
        assert_eq!(run(2, Some(&pool), &episodes), one);
        assert_eq!(
            run(8, Some(&pool), &episodes),
            one,
            "more lanes than episodes"
        );
        let mut env = envs(1).remove(0);
        for (r, &(seed, e)) in one.iter().zip(&episodes) {
            let alone = run_episode(
                &mut env,
                &mut ScriptedPolicy::default(),
                seed,
                e,
                true,
                &mut (),
            )
            .unwrap();
            assert_eq!(*r, alone);
        }
    }

    #[test]
    fn a_wrong_number_of_actions_is_an_error() {
        struct Silent;
        impl LaneActor for Silent {
            type Error = LockstepError;
            fn start(&mut self, _: usize, _: &Env) {}
            fn act(
                &mut self,
                _: &[usize],
                _: &[&Env],
                _: &mut Vec<usize>,
            ) -> Result<(), LockstepError> {
                Ok(())
            }
        }
        let mut envs = envs(2);
        let e = run_lockstep(
            &mut envs,
            &[(0, 0), (0, 1)],
            &mut Silent,
            LockstepOptions::default(),
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "the policy returned 0 actions for 2 environments"
        );
    }
}
