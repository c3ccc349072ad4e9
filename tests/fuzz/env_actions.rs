//! Target (f): the `Env` API with random call sequences: resets with and without seeds, resets
//! of given episodes, steps with valid, out-of-range and huge action indices, steps after the
//! episode ended. Each call must do what the API documents (out-of-range actions and steps of
//! an ended episode are errors that change nothing), observations must stay finite and inside
//! the observation space, rewards finite. One environment per bundled scenario is kept across
//! cases, so sequences continue where the last case left off.

use std::sync::{LazyLock, Mutex};

use proptest::prelude::*;
use proptest::sample::Index;
use shopfloor_core::scenario::Scenario;
use shopfloor_core::{Env, EnvError};

use crate::corpus::SCENARIOS;
use crate::harness::fuzz;
use crate::scenario_struct::finite_observation;

/// One call.
#[derive(Debug, Clone)]
pub enum Op {
    /// `reset(seed)`.
    Reset(Option<u64>),
    /// `reset_episode(seed, episode)`.
    ResetEpisode(u64, u64),
    /// `step(i)` with a valid index (modulo the action count).
    Step(usize),
    /// `step(i)` with any index.
    AnyStep(usize),
}

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        1 => prop::option::of(any::<u64>()).prop_map(Op::Reset),
        1 => (any::<u64>(), any::<u64>()).prop_map(|(s, e)| Op::ResetEpisode(s, e)),
        12 => (0usize..64).prop_map(Op::Step),
        2 => prop_oneof![Just(usize::MAX), 0usize..1000, Just(1 << 40)].prop_map(Op::AnyStep),
    ]
}

static ENVS: LazyLock<Vec<Mutex<Env>>> = LazyLock::new(|| {
    SCENARIOS
        .iter()
        .map(|(name, text)| {
            let s = Scenario::from_ron_str(text, name).unwrap();
            Mutex::new(shopfloor::standard_plugins().build(s).unwrap())
        })
        .collect()
});

fn check_obs(env: &Env, when: &str) -> Result<(), String> {
    finite_observation(env.observation(), when)?;
    if !env.observation_space().contains(&env.observation_value()) {
        return Err(format!(
            "{when}: the observation is outside the observation space"
        ));
    }
    Ok(())
}

fn step(env: &mut Env, a: usize, t: usize) -> Result<(), String> {
    let n = env.scenario().actions.len();
    let (done, before) = (env.is_done(), env.info().step);
    match env.step(a) {
        Ok(s) => {
            if a >= n || done {
                return Err(format!(
                    "op {t}: step({a}) succeeded (n = {n}, done = {done})"
                ));
            }
            if !s.reward.is_finite() {
                return Err(format!("op {t}: reward {}", s.reward));
            }
            if s.info.step != before + 1 {
                return Err(format!("op {t}: step count {} after {before}", s.info.step));
            }
            check_obs(env, &format!("op {t}"))
        }
        Err(EnvError::InvalidAction { .. }) if a >= n => {
            if env.info().step != before || env.is_done() != done {
                return Err(format!(
                    "op {t}: the invalid action {a} changed the episode"
                ));
            }
            Ok(())
        }
        Err(EnvError::NotReset | EnvError::EpisodeOver(_)) if done => Ok(()),
        Err(e) => Err(format!(
            "op {t}: step({a}) failed: {e} (n = {n}, done = {done})"
        )),
    }
}

fn case((which, ops): (Index, Vec<Op>)) -> Result<(), String> {
    let i = which.index(ENVS.len());
    let mut env = ENVS[i].lock().unwrap_or_else(|p| p.into_inner());
    let n = env.scenario().actions.len();
    for (t, op) in ops.iter().enumerate() {
        match op {
            Op::Reset(seed) => {
                env.reset(*seed);
                check_obs(&env, &format!("op {t}: reset"))?;
            }
            Op::ResetEpisode(s, e) => {
                env.reset_episode(*s, *e);
                check_obs(&env, &format!("op {t}: reset_episode"))?;
            }
            Op::Step(a) => step(&mut env, a % n, t)?,
            Op::AnyStep(a) => step(&mut env, *a, t)?,
        }
    }
    Ok(())
}

#[test]
fn env_call_sequences() {
    fuzz(
        "env_actions",
        100,
        (any::<Index>(), prop::collection::vec(op(), 1..40)),
        case,
    );
}

#[test]
fn step_before_reset_is_an_error() {
    for (name, text) in SCENARIOS.iter() {
        let s = Scenario::from_ron_str(text, name).unwrap();
        let mut env = shopfloor::standard_plugins().build(s).unwrap();
        assert!(matches!(env.step(0), Err(EnvError::NotReset)), "{name}");
    }
}
