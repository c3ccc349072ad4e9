//! Env steps per second with 0, 3, 30 and 300 social-force people: on the factory floor (the
//! crowd grows denser), and on open square floors sized for a constant density of one person
//! per 9.3 m^2 (the factory's with 30 people), where the cost per person should stay flat.
//! The robot stands still and observations are ground truth (no camera), so the figures are
//! the people's cost on top of the core's. Episodes that end (a person walks into the robot)
//! are reset outside the timed region.
//!
//! Run with `cargo bench --bench people`.

use std::time::{Duration, Instant};

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use shopfloor::core::prelude::*;
use shopfloor::core::scenario::{ActionSpec, Start};
use shopfloor_social_force::SocialForcePlugin;

/// Square metres per person on the open floors.
const AREA_PER_PERSON: f64 = 9.3;

fn stop() -> Vec<ActionSpec> {
    vec![ActionSpec {
        name: "stop".into(),
        v: 0.0,
        w: 0.0,
    }]
}

fn factory(count: u32) -> Scenario {
    let mut s = Scenario::bundled("factory_people").unwrap();
    s.actions = stop();
    s.timing.max_steps = u32::MAX.into();
    s.people.count = count;
    s.people.model = "social_force".into();
    s
}

fn open_floor(count: u32) -> Scenario {
    let side = (count.max(3) as f64 * AREA_PER_PERSON).sqrt().max(6.0);
    let text = format!(
        r#"(
        floor: (size: ({side}, {side}), perimeter: Some(())),
        gates: [(posts: (({g}, {a}), ({g}, {b})), colour: (0.0, 1.0, 0.0))],
        robot: (start: Pose(position: (1.0, 1.0), heading_deg: 0.0)),
        sensors: (camera: (enabled: false)),
        observation: (image: false),
        people: (count: {count}, model: "social_force", start_clearance: 1.0),
    )"#,
        g = side - 1.0,
        a = side - 1.0,
        b = side - 2.0,
    );
    let mut s = Scenario::from_ron_str(&text, "open floor").unwrap();
    s.actions = stop();
    s.timing.max_steps = u32::MAX.into();
    s.robot.start = Start::Pose {
        position: (1.0, 1.0),
        heading_deg: 0.0,
    };
    s
}

fn env_for(s: Scenario) -> Env {
    let mut b = SimBuilder::new(s);
    b.add_plugin(TruthObservationPlugin)
        .add_plugin(SocialForcePlugin::default());
    b.build().unwrap()
}

/// Times `iters` steps, resetting (untimed) whenever an episode ends.
fn timed_steps(env: &mut Env, iters: u64) -> Duration {
    let mut total = Duration::ZERO;
    let mut start = Instant::now();
    for _ in 0..iters {
        let s = env.step(0).unwrap();
        if s.terminated || s.truncated {
            total += start.elapsed();
            env.reset(None);
            start = Instant::now();
        }
    }
    total + start.elapsed()
}

fn people(c: &mut Criterion) {
    for (floor, make) in [
        ("factory", factory as fn(u32) -> Scenario),
        ("open_floor", open_floor),
    ] {
        let mut group = c.benchmark_group(format!("people/{floor}"));
        group.sample_size(10);
        group.measurement_time(Duration::from_secs(6));
        group.throughput(Throughput::Elements(1));
        for count in [0u32, 3, 30, 300] {
            let mut env = env_for(make(count));
            env.reset(Some(0));
            // Walk a while first, so the crowd is spread over the floor.
            timed_steps(&mut env, 200);
            group.bench_with_input(BenchmarkId::from_parameter(count), &count, |b, _| {
                b.iter_custom(|iters| timed_steps(&mut env, iters))
            });
        }
        group.finish();
    }
}

criterion_group!(benches, people);
criterion_main!(benches);
