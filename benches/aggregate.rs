//! Aggregate steps per second of many environments stepped together, as a vector env steps
//! them: 1, 16, 64 and 256 environments of one scenario, each with its own seeded uniform
//! actions and reset when its episode ends, stepped in turn on one thread and spread over a
//! two-thread rayon pool; with the camera (factory), with the lidar and no camera
//! (factory_lidar) and with ground truth only (factory, `TruthObservationPlugin`). Also the
//! resident memory per environment (the process's resident set before and after building and
//! stepping 256 of them). Criterion times one representative batch (64 factory environments on
//! two threads); the table after it is the bench's own timing over about a second per cell.
//!
//! Run: `cargo bench --workspace --bench aggregate`.

use std::hint::black_box;
use std::time::Instant;

use criterion::{Criterion, Throughput};
use rand::RngExt;
use rayon::prelude::*;
use shopfloor::core::TruthObservationPlugin;
use shopfloor::core::prelude::*;
use shopfloor::core::rng::{SimRng, derive_rng};
use shopfloor_sensors::SensorsPlugin;

/// Batch sizes of the table.
const SIZES: [usize; 4] = [1, 16, 64, 256];

/// One environment with its action stream.
struct Slot {
    env: Env,
    rng: SimRng,
    actions: usize,
}

impl Slot {
    fn step(&mut self) {
        let a = self.rng.random_range(0..self.actions);
        let s = self.env.step(a).expect("actions are in range");
        if s.terminated || s.truncated {
            self.env.reset(None);
        }
    }
}

fn build(name: &str, truth_only: bool, n: usize) -> Vec<Slot> {
    let scenario = Scenario::bundled(name).expect("a bundled scenario");
    (0..n)
        .map(|i| {
            let mut sim = SimBuilder::new(scenario.clone());
            if truth_only {
                sim.add_plugin(TruthObservationPlugin);
            } else {
                sim.add_plugin(SensorsPlugin);
            }
            let mut env = sim.build().expect("the scenario builds");
            env.reset(Some(i as u64));
            let actions = env.scenario().num_actions();
            Slot {
                env,
                rng: derive_rng(i as u64, 0, "bench.aggregate"),
                actions,
            }
        })
        .collect()
}

/// Steps every environment once, on the calling thread or over `pool`.
fn step_all(slots: &mut [Slot], pool: Option<&rayon::ThreadPool>) {
    match pool {
        None => slots.iter_mut().for_each(Slot::step),
        Some(pool) => pool.install(|| slots.par_iter_mut().for_each(Slot::step)),
    }
}

/// Environment steps per second over about `seconds` (after a warm-up round).
fn rate(slots: &mut [Slot], pool: Option<&rayon::ThreadPool>, seconds: f64) -> f64 {
    step_all(slots, pool);
    let (start, mut rounds) = (Instant::now(), 0usize);
    while start.elapsed().as_secs_f64() < seconds {
        step_all(slots, pool);
        rounds += 1;
    }
    (rounds * slots.len()) as f64 / start.elapsed().as_secs_f64()
}

/// The process's resident set, bytes (Linux; `None` elsewhere).
fn resident_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

fn main() {
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("a two-thread pool");

    let mut c = Criterion::default().configure_from_args();
    let mut group = c.benchmark_group("aggregate");
    let mut batch = build("factory", false, 64);
    group.throughput(Throughput::Elements(64));
    group.bench_function("factory_camera_64_envs_2_threads", |b| {
        b.iter(|| {
            step_all(&mut batch, Some(&two));
            black_box(&batch);
        })
    });
    group.finish();
    c.final_summary();
    drop(batch);

    let before = resident_bytes();
    let mut memory = build("factory", false, 256);
    rate(&mut memory, None, 0.2);
    let after = resident_bytes();
    if let (Some(a), Some(b)) = (before, after) {
        let per_env = b.saturating_sub(a) as f64 / 256.0 / 1e6;
        println!("resident memory, factory with the camera: {per_env:.2} MB per environment (256)");
    }
    drop(memory);

    println!("| scenario | envs | 1 thread, steps/s | 2 threads, steps/s | 2 / 1 |");
    println!("|---|---|---|---|---|");
    for (label, name, truth) in [
        ("factory, camera", "factory", false),
        ("factory_lidar, no camera", "factory_lidar", false),
        ("factory, truth only", "factory", true),
    ] {
        for n in SIZES {
            let mut slots = build(name, truth, n);
            let one = rate(&mut slots, None, 1.0);
            let both = rate(&mut slots, Some(&two), 1.0);
            println!(
                "| {label} | {n} | {one:.0} | {both:.0} | {:.2} |",
                both / one
            );
        }
    }
}
