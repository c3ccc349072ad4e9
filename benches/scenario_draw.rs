//! Scenario distributions (issue 14): (a) drawing and validating one world of
//! `scenarios/procedural.ron`, (b) drawing it and building its environment from scratch, (c) a
//! reset into a new episode's world (drawn, the environment's world refilled in place, its
//! schedules kept) against (d) a reset in a fixed world, and (e) env steps per second over whole episodes with a new world
//! every episode against the same episodes all in one fixed world. Episodes run a fixed action
//! pattern (runs of forward, left and right of uneven length) for at most 300 steps, so both
//! arms take the same kind of steps and the difference is the rebuild.
//!
//! Run: `cargo bench --bench scenario_draw` (one environment on one core).

use std::time::Duration;

use criterion::{Criterion, Throughput};
use shopfloor::core::Env;
use shopfloor::core::scenario::Scenario;

const EPISODES: u64 = 24;
const MAX_STEPS: usize = 300;

fn procedural() -> Scenario {
    Scenario::bundled("procedural").expect("bundled procedural.ron")
}

/// Runs `EPISODES` episodes of seed 1; the steps taken.
fn run_episodes(env: &mut Env) -> u64 {
    let mut steps = 0;
    for e in 0..EPISODES {
        env.reset_episode(1, e);
        for k in 0..MAX_STEPS {
            let action = (k / 9 + k / 31) % 3;
            steps += 1;
            let s = env.step(action).expect("a running episode");
            if s.terminated || s.truncated {
                break;
            }
        }
    }
    steps
}

fn bench(c: &mut Criterion) {
    let s = procedural();
    let plugins = shopfloor::default_plugins();
    let mut g = c.benchmark_group("world");
    let mut e = 0u64;
    g.bench_function("draw", |b| {
        b.iter(|| {
            e += 1;
            s.draw_world(1, e).expect("a world")
        })
    });
    g.bench_function("draw_and_build", |b| {
        b.iter(|| {
            e += 1;
            let world = s.draw_world(1, e).expect("a world");
            plugins.build(world).expect("an environment")
        })
    });
    let mut drawn = plugins.build(s.clone()).expect("an environment");
    g.bench_function("reset_into_new_world", |b| {
        b.iter(|| {
            e += 1;
            drawn.reset_episode(1, e);
        })
    });
    let mut fixed = plugins
        .build(s.draw_world(1, 0).expect("a world"))
        .expect("an environment");
    g.bench_function("reset_in_fixed_world", |b| {
        b.iter(|| {
            e += 1;
            fixed.reset_episode(1, e);
        })
    });
    g.finish();

    let steps = run_episodes(&mut drawn).max(1);
    let mut g = c.benchmark_group("episodes");
    g.throughput(Throughput::Elements(steps));
    g.bench_function("new_world_each_episode", |b| {
        b.iter(|| run_episodes(&mut drawn))
    });
    let fixed_steps = run_episodes(&mut fixed).max(1);
    g.throughput(Throughput::Elements(fixed_steps));
    g.bench_function("fixed_world", |b| b.iter(|| run_episodes(&mut fixed)));
    g.finish();
}

fn main() {
    let mut c = Criterion::default()
        .configure_from_args()
        .measurement_time(Duration::from_secs(5))
        .warm_up_time(Duration::from_secs(1));
    bench(&mut c);
    c.final_summary();
}
