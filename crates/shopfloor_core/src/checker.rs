//! An env checker in the spirit of Gymnasium's `check_env`: small named checks of the Env
//! contract (reset determinism, step determinism, observations in their space, stepping before
//! reset or after the end is an error, truncation only at the episode limit).

use rand::RngExt;

use crate::env::{Env, EnvError};
use crate::rng::derive_rng;
use crate::spaces::Space;

/// One failed check.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("env check `{check}` failed: {message}")]
pub struct CheckFailure {
    /// Name of the check.
    pub check: &'static str,
    /// What went wrong.
    pub message: String,
}

fn fail(check: &'static str, message: impl Into<String>) -> CheckFailure {
    CheckFailure {
        check,
        message: message.into(),
    }
}

/// A record of one episode under a fixed action sequence.
#[derive(Debug, Clone, PartialEq)]
struct Trace {
    observations: Vec<(Vec<f32>, Vec<f32>)>,
    rewards: Vec<f64>,
    flags: Vec<(bool, bool)>,
}

fn observation_in_space(env: &Env, when: &str) -> Result<(), CheckFailure> {
    let space = env.observation_space();
    let obs = env.observation();
    if let Some(Space::Box { low, .. }) = space.get("image")
        && obs.image.len() != low.len()
    {
        return Err(fail(
            "observation_in_space",
            format!(
                "{when}: image has {} values, space has {}",
                obs.image.len(),
                low.len()
            ),
        ));
    }
    if let Some(s) = space.get("image")
        && let Some((i, v, l, h)) = s.first_violation(&obs.image)
    {
        return Err(fail(
            "observation_in_space",
            format!("{when}: image[{i}] = {v} outside [{l}, {h}]"),
        ));
    }
    let vs = space
        .get("vector")
        .expect("observation spaces have a vector");
    if vs.flat_len() != obs.vector.len() {
        return Err(fail(
            "observation_in_space",
            format!(
                "{when}: vector has {} values, space has {}",
                obs.vector.len(),
                vs.flat_len()
            ),
        ));
    }
    if let Some((i, v, l, h)) = vs.first_violation(&obs.vector) {
        return Err(fail(
            "observation_in_space",
            format!("{when}: vector[{i}] = {v} outside [{l}, {h}]"),
        ));
    }
    if !space.contains(&env.observation_value()) {
        return Err(fail(
            "observation_in_space",
            format!("{when}: not a member"),
        ));
    }
    Ok(())
}

fn run_trace(env: &mut Env, seed: u64, actions: &[usize]) -> Result<Trace, CheckFailure> {
    env.reset(Some(seed));
    observation_in_space(env, "after reset")?;
    let mut t = Trace {
        observations: vec![(
            env.observation().image.clone(),
            env.observation().vector.clone(),
        )],
        rewards: Vec::new(),
        flags: Vec::new(),
    };
    let max_steps = env.episode_limit();
    for (k, &a) in actions.iter().enumerate() {
        let step = env
            .step(a)
            .map_err(|e| fail("step", format!("step {k}: {e}")))?;
        if !step.reward.is_finite() {
            return Err(fail(
                "reward_finite",
                format!("step {k}: reward {}", step.reward),
            ));
        }
        if step.terminated && step.truncated {
            return Err(fail(
                "terminated_xor_truncated",
                format!("step {k}: both terminated and truncated"),
            ));
        }
        let (reward, terminated, truncated, n) =
            (step.reward, step.terminated, step.truncated, step.info.step);
        if truncated && n != max_steps {
            return Err(fail(
                "truncation_at_limit",
                format!("truncated at step {n}, the episode limit is {max_steps}"),
            ));
        }
        if !terminated && !truncated && n >= max_steps {
            return Err(fail(
                "truncation_at_limit",
                format!("still running at step {n} past the limit {max_steps}"),
            ));
        }
        observation_in_space(env, &format!("after step {k}"))?;
        t.observations.push((
            env.observation().image.clone(),
            env.observation().vector.clone(),
        ));
        t.rewards.push(reward);
        t.flags.push((terminated, truncated));
        if terminated || truncated {
            match env.step(a) {
                Err(EnvError::EpisodeOver(_)) => {}
                other => {
                    return Err(fail(
                        "step_after_end_is_error",
                        format!("step after the end returned {other:?}"),
                    ));
                }
            }
            break;
        }
    }
    Ok(t)
}

/// Runs every check on environments made by `make`, for `seed`, with up to `steps` random
/// actions per episode.
pub fn check_env(make: &dyn Fn() -> Env, seed: u64, steps: usize) -> Result<(), CheckFailure> {
    let mut env = make();
    match env.step(0) {
        Err(EnvError::NotReset) => {}
        other => {
            return Err(fail(
                "step_before_reset_is_error",
                format!("step before reset returned {other:?}"),
            ));
        }
    }
    let n = match env.action_space() {
        Space::Discrete { n } => *n,
        other => return Err(fail("action_space", format!("not discrete: {other:?}"))),
    };
    env.reset(Some(seed));
    match env.step(n) {
        Err(EnvError::InvalidAction { .. }) => {}
        other => {
            return Err(fail(
                "invalid_action_is_error",
                format!("action {n} returned {other:?}"),
            ));
        }
    }

    // Reset with a seed is deterministic.
    let first = {
        let (o, i) = env.reset(Some(seed));
        (o.clone(), i.clone())
    };
    let second = {
        let (o, i) = env.reset(Some(seed));
        (o.clone(), i.clone())
    };
    if first != second {
        return Err(fail(
            "reset_deterministic",
            "two resets with one seed differ",
        ));
    }

    // Step is deterministic, on the same env and on a fresh one.
    let mut rng = derive_rng(seed, 0, "checker.actions");
    let actions: Vec<usize> = (0..steps).map(|_| rng.random_range(0..n)).collect();
    let a = run_trace(&mut env, seed, &actions)?;
    let b = run_trace(&mut env, seed, &actions)?;
    let c = run_trace(&mut make(), seed, &actions)?;
    if a != b {
        return Err(fail(
            "step_deterministic",
            "the same env replayed differently",
        ));
    }
    if a != c {
        return Err(fail(
            "step_deterministic",
            "a fresh env replayed differently",
        ));
    }

    // The space's own samples are members.
    let mut srng = derive_rng(seed, 0, "checker.space");
    for _ in 0..8 {
        let v = env.observation_space().sample(&mut srng);
        if !env.observation_space().contains(&v) {
            return Err(fail("space_sample_member", "a sample is not a member"));
        }
    }
    Ok(())
}
