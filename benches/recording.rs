//! The cost of recording with rerun: control steps per second of a scripted episode on
//! factory_people without an observer and with the rerun recorder writing an `.rrd` file.
//!
//! Run it with `cargo bench --bench recording --features rerun`; criterion reports
//! "elements/s" = steps per second.

use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use shopfloor::core::episode::run_episode;
use shopfloor::core::policy::ScriptedPolicy;
use shopfloor::core::scenario::Scenario;

fn bench(c: &mut Criterion) {
    let scenario = Scenario::bundled("factory_people").expect("bundled");
    let plugins = shopfloor::default_plugins();
    let mut env = plugins.build(scenario).expect("env");
    // Seed 3 is a full scripted run among the walkers (all four gates).
    let (seed, episode) = (3, 0);
    let steps = run_episode(
        &mut env,
        &mut ScriptedPolicy::default(),
        seed,
        episode,
        false,
        &mut (),
    )
    .expect("the episode runs")
    .steps;
    let mut group = c.benchmark_group("recording");
    group
        .sample_size(20)
        .measurement_time(Duration::from_secs(10))
        .throughput(Throughput::Elements(u64::from(steps)));
    group.bench_function("off", |b| {
        b.iter(|| {
            run_episode(
                &mut env,
                &mut ScriptedPolicy::default(),
                seed,
                episode,
                false,
                &mut (),
            )
            .expect("the episode runs")
        })
    });
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("bench.rrd");
    group.bench_function("rerun_file", |b| {
        b.iter(|| {
            let mut rec =
                shopfloor_rerun::RerunRecorder::save(&path, "shopfloor_bench").expect("recorder");
            let r = run_episode(
                &mut env,
                &mut ScriptedPolicy::default(),
                seed,
                episode,
                false,
                &mut rec,
            )
            .expect("the episode runs");
            rec.finish().expect("flushed");
            r
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
