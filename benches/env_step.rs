//! Env steps per second on factory.ron with the scripted route's actions (recorded once, so the
//! policy's planning is not timed, nor are resets): (a) ground-truth observations only
//! (`TruthObservationPlugin`, no camera), (b) every sensor and the 64 x 64 camera
//! (`SensorsPlugin`), (c) every sensor but no camera. Then the split of (b) into physics,
//! camera and the rest, timed inside the tick.
//!
//! Run: `cargo bench --bench env_step` (single-threaded: one environment on one core).

use std::time::{Duration, Instant};

use bevy_ecs::prelude::*;
use criterion::{Criterion, Throughput};
use shopfloor::core::physics::physics_step;
use shopfloor::core::policy::{Policy, PolicyContext, ScriptedPolicy};
use shopfloor::core::prelude::*;
use shopfloor::core::scenario::Scenario;
use shopfloor_sensors::{SensorSystems, SensorsPlugin};

/// Wall-clock time spent in the physics and camera phases, accumulated by [`StageTimer`].
#[derive(Resource, Default)]
struct StageClock {
    mark: Option<Instant>,
    physics: Duration,
    camera: Duration,
}

fn mark(mut c: ResMut<StageClock>) {
    c.mark = Some(Instant::now());
}

fn add_physics(mut c: ResMut<StageClock>) {
    if let Some(m) = c.mark.take() {
        c.physics += m.elapsed();
    }
}

fn add_camera(mut c: ResMut<StageClock>) {
    if let Some(m) = c.mark.take() {
        c.camera += m.elapsed();
    }
}

/// Times the physics step and the camera inside the tick (bench only).
struct StageTimer {
    camera: bool,
}

impl Plugin for StageTimer {
    fn build(&self, sim: &mut SimBuilder) {
        sim.init_resource::<StageClock>().add_systems(
            SimSystems::Physics,
            (mark.before(physics_step), add_physics.after(physics_step)),
        );
        if self.camera {
            sim.add_systems(
                SimSystems::Perceive,
                (
                    mark.after(SensorSystems::Estimate)
                        .before(SensorSystems::Camera),
                    add_camera
                        .after(SensorSystems::Camera)
                        .before(SensorSystems::Assemble),
                ),
            );
        }
    }
}

fn build(scenario: &Scenario, sensors: bool) -> Env {
    let mut sim = SimBuilder::new(scenario.clone());
    if sensors {
        sim.add_plugin(SensorsPlugin);
    } else {
        sim.add_plugin(TruthObservationPlugin);
    }
    sim.add_plugin(StageTimer {
        camera: sensors && scenario.sensors.camera.enabled,
    });
    sim.build().expect("factory builds")
}

/// The scripted policy's actions for episodes `0..n` of seed 0.
fn record_actions(scenario: &Scenario, n: u64) -> Vec<Vec<usize>> {
    let mut env = build(scenario, false);
    let mut policy = ScriptedPolicy::default();
    let s = env.scenario_arc();
    (0..n)
        .map(|e| {
            env.reset_episode(0, e);
            policy.reset(&ctx(&env, &s));
            let mut actions = Vec::new();
            while !env.is_done() {
                let a = policy.act(env.observation(), &ctx(&env, &s));
                actions.push(a);
                env.step(a).expect("valid action");
            }
            actions
        })
        .collect()
}

/// Replays the recorded episodes, timing only `step`.
struct Replay<'a> {
    env: Env,
    actions: &'a [Vec<usize>],
    episode: usize,
    k: usize,
}

impl<'a> Replay<'a> {
    fn new(env: Env, actions: &'a [Vec<usize>]) -> Self {
        let mut r = Self {
            env,
            actions,
            episode: 0,
            k: 0,
        };
        r.env.reset_episode(0, 0);
        r
    }

    fn timed_steps(&mut self, n: u64) -> Duration {
        let mut total = Duration::ZERO;
        for _ in 0..n {
            if self.env.is_done() || self.k >= self.actions[self.episode].len() {
                self.episode = (self.episode + 1) % self.actions.len();
                self.k = 0;
                self.env.reset_episode(0, self.episode as u64);
            }
            let a = self.actions[self.episode][self.k];
            self.k += 1;
            let t = Instant::now();
            let _ = self.env.step(a).expect("recorded actions are valid");
            total += t.elapsed();
        }
        total
    }
}

fn main() {
    let factory = Scenario::bundled("factory").expect("bundled factory");
    let mut no_camera = factory.clone();
    no_camera.sensors.camera.enabled = false;
    no_camera.observation.image = false;
    let actions = record_actions(&factory, 4);
    let steps: usize = actions.iter().map(Vec::len).sum();
    println!(
        "replaying {} scripted episodes, {steps} steps",
        actions.len()
    );

    let mut c = Criterion::default().configure_from_args();
    let mut group = c.benchmark_group("env_step");
    group.throughput(Throughput::Elements(1));
    for (name, scenario, sensors) in [
        ("truth_only", &factory, false),
        ("all_sensors_camera", &factory, true),
        ("all_sensors_no_camera", &no_camera, true),
    ] {
        let mut replay = Replay::new(build(scenario, sensors), &actions);
        group.bench_function(name, |b| b.iter_custom(|n| replay.timed_steps(n)));
    }
    group.finish();
    c.final_summary();

    // The split, over 20 000 steps of the full configuration.
    let mut replay = Replay::new(build(&factory, true), &actions);
    replay.timed_steps(2_000);
    *replay.env.world_mut().resource_mut::<StageClock>() = StageClock::default();
    let n = 20_000u64;
    let total = replay.timed_steps(n).as_secs_f64();
    let clock = replay.env.world().resource::<StageClock>();
    let (physics, camera) = (clock.physics.as_secs_f64(), clock.camera.as_secs_f64());
    let us = |t: f64| t / n as f64 * 1e6;
    println!(
        "all sensors + camera: {:.0} steps/s, {:.2} us/step = physics {:.2} us ({:.0}%) + camera {:.2} us ({:.0}%) + rest {:.2} us ({:.0}%)",
        n as f64 / total,
        us(total),
        us(physics),
        100.0 * physics / total,
        us(camera),
        100.0 * camera / total,
        us(total - physics - camera),
        100.0 * (total - physics - camera) / total,
    );
}

fn ctx<'a>(env: &'a Env, scenario: &'a Scenario) -> PolicyContext<'a> {
    PolicyContext {
        truth: env.truth(),
        map: env.floor_map(),
        scenario,
        streams: env.streams(),
    }
}
