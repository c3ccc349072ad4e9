//! The runner every fuzz target shares: proptest's `TestRunner` with a case count and seed from
//! the environment, each case on its own thread under `catch_unwind` and a watchdog (5 s in
//! long runs).
//!
//! - `SHOPFLOOR_FUZZ_CASES=N` runs every target with `N` cases (default: each target's own
//!   bounded count, a few hundred, so `cargo test` stays short);
//! - `SHOPFLOOR_FUZZ_SEED=S` seeds the generator (default 0: the bounded run is the same every
//!   time); `SHOPFLOOR_FUZZ_SEED=random` draws one and prints it.
//!
//! A panic is a failing case (proptest shrinks it and prints the smallest input). A case that
//! runs longer than [`hang_limit`] is a hang: its input is printed and the process exits at once
//! (the stuck thread cannot be stopped, and shrinking would hang again). Each target prints
//! `fuzz <target>: <cases> cases in <secs> s (seed <S>)` to stderr.

use std::fmt::Debug;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::time::{Duration, Instant};

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};

/// A case running longer than this is a hang: `SHOPFLOOR_FUZZ_HANG_S` seconds if set; else 5 s
/// in a long run (`SHOPFLOOR_FUZZ_CASES` set), the hang criterion; else 120 s. The
/// bounded run in `cargo test` runs every target at once on a 2-core CI machine beside other
/// test binaries, where wall time says little about a case's cost, so there the watchdog only
/// turns a real hang into a failure instead of a stuck CI job.
pub fn hang_limit() -> Duration {
    if let Ok(v) = std::env::var("SHOPFLOOR_FUZZ_HANG_S") {
        let s: u64 = v
            .trim()
            .parse()
            .unwrap_or_else(|_| panic!("SHOPFLOOR_FUZZ_HANG_S={v} is not a number"));
        return Duration::from_secs(s);
    }
    if std::env::var("SHOPFLOOR_FUZZ_CASES").is_ok() {
        Duration::from_secs(5)
    } else {
        Duration::from_secs(120)
    }
}

/// Cases for a target whose bounded count is `default`.
pub fn cases(default: u32) -> u32 {
    match std::env::var("SHOPFLOOR_FUZZ_CASES") {
        Ok(v) => v
            .trim()
            .parse()
            .unwrap_or_else(|_| panic!("SHOPFLOOR_FUZZ_CASES={v} is not a number")),
        Err(_) => default,
    }
}

fn seed() -> u64 {
    match std::env::var("SHOPFLOOR_FUZZ_SEED").as_deref() {
        Err(_) => 0,
        Ok("random") => std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos() as u64)
            .unwrap_or(1),
        Ok(v) => v
            .trim()
            .parse()
            .unwrap_or_else(|_| panic!("SHOPFLOOR_FUZZ_SEED={v} is neither a number nor random")),
    }
}

fn panic_message(p: Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "(non-string panic payload)".into()
    }
}

/// Runs `check(input)` on its own thread: its result, a panic as an error, or (past [`hang_limit`])
/// the input printed and the process ended with exit code 3.
pub fn guarded<I, F>(target: &str, input: I, check: F) -> Result<(), String>
where
    I: Debug + Clone + Send + 'static,
    F: FnOnce(I) -> Result<(), String> + Send + 'static,
{
    let kept = input.clone();
    let (tx, rx) = mpsc::channel();
    let worker = std::thread::Builder::new()
        .name(format!("fuzz-{target}"))
        .stack_size(16 << 20)
        .spawn(move || {
            let r = catch_unwind(AssertUnwindSafe(|| check(input)));
            let _ = tx.send(r.map_err(panic_message));
        })
        .expect("spawning a fuzz case thread");
    match rx.recv_timeout(hang_limit()) {
        Ok(Ok(r)) => {
            let _ = worker.join();
            r
        }
        Ok(Err(message)) => {
            let _ = worker.join();
            Err(format!("panicked: {message}"))
        }
        Err(RecvTimeoutError::Disconnected) => Err("the case thread died".into()),
        Err(RecvTimeoutError::Timeout) => {
            eprintln!(
                "HANG in fuzz target {target}: a case ran over {} s; input:\n{kept:#?}",
                hang_limit().as_secs()
            );
            std::process::exit(3);
        }
    }
}

/// Runs `check` on `cases(default_cases)` inputs of `strategy`, each [`guarded`].
pub fn fuzz<S, F>(target: &'static str, default_cases: u32, strategy: S, check: F)
where
    S: Strategy,
    S::Value: Debug + Clone + Send + 'static,
    F: Fn(S::Value) -> Result<(), String> + Clone + Send + 'static,
{
    let seed = seed();
    let config = Config {
        cases: cases(default_cases),
        failure_persistence: None,
        max_shrink_iters: 512,
        ..Config::default()
    };
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&seed.to_le_bytes());
    let rng = TestRng::from_seed(RngAlgorithm::ChaCha, &bytes);
    let mut runner = TestRunner::new_with_rng(config, rng);
    let count = AtomicU64::new(0);
    let start = Instant::now();
    let result = runner.run(&strategy, |input| {
        count.fetch_add(1, Ordering::Relaxed);
        guarded(target, input, check.clone()).map_err(TestCaseError::fail)
    });
    eprintln!(
        "fuzz {target}: {} cases in {:.1} s (seed {seed})",
        count.load(Ordering::Relaxed),
        start.elapsed().as_secs_f64()
    );
    if let Err(e) = result {
        panic!("fuzz target {target} (seed {seed}) failed: {e}");
    }
}
