//! Soak test: a long run on `factory_people` with 300 social-force people, the camera, the EKF
//! and the shipped detector's arbiter, the heaviest configuration the project ships. It checks
//! that nothing panics, that no observation, reward, pose or person position is ever NaN or
//! infinite, that resident memory stays flat and that a step costs as much at the end as at the
//! start (no slow leak, no growing queue).
//!
//! - `soak_short` (in `cargo test`): 1,000 steps with 30 people, the same checks but memory and
//!   time.
//! - `soak_million` (ignored): 1,000,000 steps by default, or `SHOPFLOOR_SOAK_STEPS`; run it in
//!   release and read its report:
//!
//! ```text
//! cargo test --release --workspace --test soak -- --ignored --nocapture
//! ```
//!
//! Step time is measured as the test thread's CPU time (`/proc/thread-self/schedstat`), not wall
//! time; resident memory is `VmRSS` of `/proc/self/status`, read after a warm-up of one window.
//! Per-window step times still move with the load on the machine (a 2-core box shares caches
//! between whatever runs), so the drift check does not compare the first window with the last:
//! after the long run, the aged env and a fresh one step the same episodes in alternating
//! rounds, and the aged env must cost within 10% of the fresh one and replay every episode
//! bit for bit like it (a million steps leave no state behind that changes an episode).

use shopfloor::core::policy::{Policy, PolicyContext, ScriptedPolicy};
use shopfloor::core::scenario::{SafetyMode, Scenario};
use shopfloor::core::{Env, Observation};
use std::hash::{Hash, Hasher};

/// The soak world: factory_people with `people` social-force walkers and the detector arbiter.
fn soak_env(people: u32) -> Env {
    let mut scenario = Scenario::bundled("factory_people").unwrap();
    scenario.people.count = people;
    scenario.people.model = "social_force".into();
    let detector = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/detector.safetensors");
    scenario.safety.mode = SafetyMode::Detector(detector.into());
    shopfloor::standard_plugins().build(scenario).unwrap()
}

/// Nanoseconds the calling thread has run on a CPU (Linux).
fn thread_cpu_ns() -> u64 {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").unwrap();
    text.split_whitespace().next().unwrap().parse().unwrap()
}

/// Resident set size of this process, KiB (Linux).
fn rss_kib() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let line = status.lines().find(|l| l.starts_with("VmRSS:")).unwrap();
    line.split_whitespace().nth(1).unwrap().parse().unwrap()
}

fn assert_finite_observation(o: &Observation, step: u64) {
    assert!(
        o.vector.iter().all(|v| v.is_finite()),
        "step {step}: non-finite vector observation {:?}",
        o.vector
    );
    assert!(
        o.image.iter().all(|v| v.is_finite()),
        "step {step}: non-finite pixel in the camera image"
    );
}

fn assert_finite_world(env: &Env, step: u64) {
    let truth = env.truth();
    let (x, y) = (truth.pose.x, truth.pose.y);
    assert!(
        x.is_finite() && y.is_finite() && truth.pose.theta.is_finite(),
        "step {step}: non-finite robot pose {:?}",
        truth.pose
    );
    for p in env.people() {
        assert!(
            p.position.x.is_finite() && p.position.y.is_finite(),
            "step {step}: person {} has a non-finite position",
            p.index
        );
    }
}

/// What one soak run measured.
struct SoakReport {
    steps: u64,
    episodes: u64,
    /// Mean CPU microseconds a step over each window.
    window_us: Vec<f64>,
    /// Resident memory after the first window and at the end, KiB.
    rss_start: u64,
    rss_end: u64,
}

/// Runs `steps` steps in windows of `window` steps, resetting episodes as they end, with the
/// scripted gate follower driving.
fn soak(people: u32, steps: u64, window: u64, verbose: bool) -> (SoakReport, Env) {
    let mut env = soak_env(people);
    let mut policy = ScriptedPolicy::default();
    let mut episodes = 0;
    env.reset_episode(0, episodes);
    assert!(
        !env.observation().image.is_empty(),
        "the soak world must render the camera"
    );
    policy.reset(&PolicyContext::from_env(&env));
    let mut window_us = Vec::new();
    let mut rss_start = 0;
    let mut window_start = thread_cpu_ns();
    for step in 1..=steps {
        let action = policy.act(env.observation(), &PolicyContext::from_env(&env));
        let s = env.step(action).unwrap();
        assert!(s.reward.is_finite(), "step {step}: reward {}", s.reward);
        assert_finite_observation(s.observation, step);
        let done = s.terminated || s.truncated;
        if step % 97 == 0 {
            assert_finite_world(&env, step);
        }
        if done {
            episodes += 1;
            env.reset_episode(0, episodes);
            assert_finite_observation(env.observation(), step);
            policy.reset(&PolicyContext::from_env(&env));
        }
        if step % window == 0 {
            let now = thread_cpu_ns();
            window_us.push((now - window_start) as f64 / 1e3 / window as f64);
            if verbose {
                eprintln!(
                    "soak: {step} steps, {episodes} episodes, {:.1} us a step, RSS {} KiB",
                    window_us.last().unwrap(),
                    rss_kib()
                );
            }
            if window_us.len() == 1 {
                rss_start = rss_kib();
            }
            window_start = thread_cpu_ns();
        }
    }
    let report = SoakReport {
        steps,
        episodes,
        window_us,
        rss_start,
        rss_end: rss_kib(),
    };
    (report, env)
}

/// Drives `env` for `steps` steps through episodes `first_episode, first_episode + 1, ...` with a
/// fresh scripted follower; returns the thread CPU nanoseconds it took and a digest of every
/// reward and observation vector.
fn probe(env: &mut Env, first_episode: u64, steps: u64) -> (u64, u64) {
    let mut policy = ScriptedPolicy::default();
    let mut digest = std::collections::hash_map::DefaultHasher::new();
    let mut episode = first_episode;
    env.reset_episode(0, episode);
    policy.reset(&PolicyContext::from_env(env));
    let start = thread_cpu_ns();
    for _ in 0..steps {
        let action = policy.act(env.observation(), &PolicyContext::from_env(env));
        let s = env.step(action).unwrap();
        s.reward.to_bits().hash(&mut digest);
        for v in &s.observation.vector {
            v.to_bits().hash(&mut digest);
        }
        if s.terminated || s.truncated {
            episode += 1;
            env.reset_episode(0, episode);
            policy.reset(&PolicyContext::from_env(env));
        }
    }
    (thread_cpu_ns() - start, digest.finish())
}

/// The aged env against a fresh one on the same episodes: `rounds` rounds of `steps` steps each,
/// the order of the two swapped every round so that load on the machine falls on both alike.
/// Returns (aged / fresh CPU time, whether every round's digests matched).
fn aged_against_fresh(aged: &mut Env, people: u32, rounds: u64, steps: u64) -> (f64, bool) {
    let mut fresh = soak_env(people);
    let (mut aged_ns, mut fresh_ns, mut identical) = (0, 0, true);
    for round in 0..rounds {
        let first_episode = 1_000_000_000 + round * 10_000;
        let (a, f) = if round % 2 == 0 {
            let a = probe(aged, first_episode, steps);
            (a, probe(&mut fresh, first_episode, steps))
        } else {
            let f = probe(&mut fresh, first_episode, steps);
            (probe(aged, first_episode, steps), f)
        };
        aged_ns += a.0;
        fresh_ns += f.0;
        identical &= a.1 == f.1;
    }
    (aged_ns as f64 / fresh_ns as f64, identical)
}

#[test]
fn soak_short() {
    let (r, mut aged) = soak(30, 1_000, 250, false);
    assert_eq!(r.window_us.len(), 4);
    assert!(r.episodes < r.steps);
    let (_, identical) = aged_against_fresh(&mut aged, 30, 2, 100);
    assert!(
        identical,
        "the aged env replays episodes differently from a fresh one"
    );
}

#[test]
#[ignore = "long: 1,000,000 steps; run in release with --ignored --nocapture"]
fn soak_million() {
    let steps: u64 = std::env::var("SHOPFLOOR_SOAK_STEPS")
        .map(|s| s.parse().expect("SHOPFLOOR_SOAK_STEPS must be an integer"))
        .unwrap_or(1_000_000);
    let window = (steps / 20).max(1);
    let (r, mut aged) = soak(300, steps, window, true);
    let first = r.window_us[1];
    let last = *r.window_us.last().unwrap();
    let window_drift = last / first - 1.0;
    let probe_steps = (steps / 100).clamp(50, 2_500);
    let (ratio, identical) = aged_against_fresh(&mut aged, 300, 8, probe_steps);
    let drift = ratio - 1.0;
    let growth = r.rss_end as f64 / r.rss_start as f64 - 1.0;
    println!(
        "soak: {} steps, {} episodes, 300 social-force people, camera, EKF, detector arbiter",
        r.steps, r.episodes
    );
    println!(
        "step CPU time per window (us): {}",
        r.window_us
            .iter()
            .map(|u| format!("{u:.1}"))
            .collect::<Vec<_>>()
            .join(" ")
    );
    println!(
        "step time: window 2 {first:.1} us, last window {last:.1} us ({:+.1}%, load included)",
        window_drift * 100.0
    );
    println!(
        "aged env against a fresh one, 8 alternating rounds of {probe_steps} steps on the same \
         episodes: {:+.1}% CPU time, episodes {}",
        drift * 100.0,
        if identical {
            "bit-identical"
        } else {
            "DIFFERENT"
        }
    );
    println!(
        "RSS: {} KiB after the first window, {} KiB at the end, growth {:+.2}%",
        r.rss_start,
        r.rss_end,
        growth * 100.0
    );
    assert!(
        growth < 0.05,
        "resident memory grew by {:.1}%",
        growth * 100.0
    );
    assert!(
        identical,
        "after {steps} steps the env replays episodes differently from a fresh one"
    );
    assert!(
        drift.abs() < 0.10,
        "the aged env steps {:.1}% slower than a fresh one",
        drift * 100.0
    );
}
