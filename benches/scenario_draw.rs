//! Scenario distributions (issue 14): (a) drawing and validating one world of
//! `scenarios/procedural.ron`, (b) drawing it and building its environment from scratch, (c) a
//! reset into a new episode's world (drawn, the environment's world refilled in place, its
//! schedules kept) against (d) a reset in a fixed world, and (e) env steps per second over
//! whole episodes with a new world every episode against the very same episodes, each run in an
//! environment built beforehand for its world. Two kinds of episodes: a fixed action pattern
//! (runs of forward, left and right of uneven length, at most 300 steps: most end early in a
//! collision) and the scripted follower's actions (recorded once; it drives most worlds to the
//! end), so both arms take the same steps and the difference is the draw and rebuild alone.
//!
//! Run: `cargo bench --bench scenario_draw` (one environment on one core).

use std::time::Duration;

use criterion::{Criterion, Throughput};
use shopfloor::core::Env;
use shopfloor::core::episode::run_episode;
use shopfloor::core::observation::Observation;
use shopfloor::core::policy::{Policy, PolicyContext, ScriptedPolicy};
use shopfloor::core::scenario::Scenario;

const EPISODES: u64 = 24;
const MAX_STEPS: usize = 300;

fn procedural() -> Scenario {
    Scenario::bundled("procedural").expect("bundled procedural.ron")
}

/// The actions of the fixed pattern (runs of forward, left and right of uneven length), at most
/// `MAX_STEPS` of them.
fn pattern() -> Vec<usize> {
    (0..MAX_STEPS).map(|k| (k / 9 + k / 31) % 3).collect()
}

/// Records the actions of the scripted follower, which drives most worlds to the end.
struct Recording {
    follower: ScriptedPolicy,
    actions: Vec<usize>,
}

impl Policy for Recording {
    fn name(&self) -> String {
        "recording".into()
    }
    fn reset(&mut self, ctx: &PolicyContext) {
        self.actions.clear();
        self.follower.reset(ctx);
    }
    fn act(&mut self, observation: &Observation, ctx: &PolicyContext) -> usize {
        let a = self.follower.act(observation, ctx);
        self.actions.push(a);
        a
    }
}

/// Runs episode `e` of seed 1 with `actions` until it ends; the steps taken.
fn replay(env: &mut Env, e: u64, actions: &[usize]) -> u64 {
    env.reset_episode(1, e);
    let mut steps = 0;
    for &a in actions {
        steps += 1;
        let s = env.step(a).expect("a running episode");
        if s.terminated || s.truncated {
            break;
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

    // The same episodes both ways: in one environment that draws each episode's world at its
    // reset, and each in an environment built beforehand for its world (so the difference is
    // the draw and the rebuild alone).
    let mut fixed: Vec<Env> = (0..EPISODES)
        .map(|e| {
            plugins
                .build(s.draw_world(1, e).expect("a world"))
                .expect("an environment")
        })
        .collect();
    let mut recording = Recording {
        follower: ScriptedPolicy::default(),
        actions: Vec::new(),
    };
    let followed: Vec<Vec<usize>> = (0..EPISODES)
        .map(|e| {
            run_episode(&mut drawn, &mut recording, 1, e, false, &mut ()).expect("an episode");
            recording.actions.clone()
        })
        .collect();
    let patterned: Vec<Vec<usize>> = (0..EPISODES).map(|_| pattern()).collect();
    for (name, actions) in [
        ("episodes_pattern", patterned),
        ("episodes_follower", followed),
    ] {
        let steps: u64 = (0..EPISODES)
            .map(|e| replay(&mut drawn, e, &actions[e as usize]))
            .sum();
        let mut g = c.benchmark_group(name);
        g.throughput(Throughput::Elements(steps));
        g.bench_function("new_world_each_episode", |b| {
            b.iter(|| {
                (0..EPISODES)
                    .map(|e| replay(&mut drawn, e, &actions[e as usize]))
                    .sum::<u64>()
            })
        });
        g.bench_function("same_world_each_episode", |b| {
            b.iter(|| {
                (0..EPISODES)
                    .map(|e| replay(&mut fixed[e as usize], e, &actions[e as usize]))
                    .sum::<u64>()
            })
        });
        g.finish();
    }
}

fn main() {
    let mut c = Criterion::default()
        .configure_from_args()
        .measurement_time(Duration::from_secs(5))
        .warm_up_time(Duration::from_secs(1));
    bench(&mut c);
    c.final_summary();
}
