//! `shopfloor run`: a seeded batch of episodes, a progress bar, a per-episode table and a
//! summary (or JSON).

use std::io::Write;

use anyhow::Context;
use clap::Args;
use serde::Serialize;
use shopfloor_core::Env;
use shopfloor_core::episode::{EpisodeResult, run_episode};
use shopfloor_core::policy::Policy;
use shopfloor_report::Table;
use shopfloor_report::progress::bar;
use shopfloor_report::stats::{Interval, mean_interval, wilson};

use crate::Setup;
use crate::policies::CliPolicy;
use crate::safety::SafetySpec;

/// Arguments of `shopfloor run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Scenario file or bundled name (factory, factory_people, corridor); default factory.
    pub scenario: Option<String>,
    /// Policy: scripted, goal (straight at the due gate, no route), orca (the scripted route
    /// avoiding people with ORCA), orca:perceived,
    /// dwa (the scripted route followed by a dynamic-window planner), dwa:perceived, random or
    /// checkpoint:PATH (a checkpoint file, or a run folder: its kept parameters); a binary of
    /// your own also takes the names its policy resolver knows.
    #[arg(long, default_value = "scripted")]
    pub policy: CliPolicy,
    /// Number of episodes.
    #[arg(long, default_value_t = 10)]
    pub episodes: u64,
    /// Seed; episodes 0..N of this seed are run (default: the scenario's seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Safety arbiter: off, oracle or detector:PATH (default: the scenario's `safety.mode`).
    #[arg(long)]
    pub safety: Option<SafetySpec>,
    /// Print JSON instead of tables.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Serialize)]
struct Summary {
    scenario: String,
    policy: String,
    seed: u64,
    episodes: u64,
    success_rate: f64,
    success_ci: (f64, f64),
    mean_reward: f64,
    reward_ci: (f64, f64),
    mean_steps: f64,
    mean_gates_passed: f64,
    collisions: u64,
    misses: u64,
    timeouts: u64,
    person_collisions: u64,
    /// Brake onsets of the safety arbiter (absent when it is off).
    interventions: Option<f64>,
    safety: String,
}

#[derive(Debug, Serialize)]
struct Report {
    summary: Summary,
    episodes: Vec<EpisodeResult>,
}

/// Runs the command.
pub fn run(args: RunArgs, setup: &Setup) -> anyhow::Result<()> {
    // A checkpoint policy infers one observation at a time, where candle's extra math threads
    // only cost (see `shopfloor_learn::runtime`).
    // SAFETY: called at the start of the command, before this process starts other threads.
    unsafe { shopfloor_learn::runtime::init_cpu_training(1) };
    let mut scenario = super::load_scenario(args.scenario.as_deref())?;
    if let Some(SafetySpec(mode)) = &args.safety {
        scenario.safety.mode = mode.clone();
    }
    args.policy.adopt_observation(&mut scenario, setup)?;
    let seed = args.seed.unwrap_or(scenario.seed);
    let name = scenario.name.clone();
    let mut env = (setup.plugins)().build(scenario)?;
    let mut policy = args.policy.load_for(&env, setup)?;
    let (results, gates_total) = run_episodes(&mut env, policy.as_mut(), seed, args.episodes)?;

    let (summary, sr, rw) = summarize(&results, name, &*policy, seed, &env);
    let mut out = std::io::stdout().lock();
    if args.json {
        serde_json::to_writer_pretty(
            &mut out,
            &Report {
                summary,
                episodes: results,
            },
        )?;
        writeln!(out)?;
        return Ok(());
    }
    writeln!(out, "{}", episode_table(&results, &gates_total))?;
    writeln!(out, "{}", summary_table(&summary, sr, rw))?;
    Ok(())
}

/// Runs episodes `0..episodes` of `seed` behind a progress bar: their results, and the gate
/// count of each one's world.
fn run_episodes(
    env: &mut Env,
    policy: &mut dyn Policy,
    seed: u64,
    episodes: u64,
) -> anyhow::Result<(Vec<EpisodeResult>, Vec<usize>)> {
    let pb = bar(episodes, "episodes");
    let mut results = Vec::new();
    // A scenario distribution draws each episode's world, and with it the gate count.
    let mut gates_total = Vec::new();
    for e in 0..episodes {
        let r = run_episode(env, policy, seed, e, false, &mut ())
            .with_context(|| format!("episode {e} of seed {seed}"))?;
        pb.set_message(format!("last: {}", r.outcome.label()));
        pb.inc(1);
        results.push(r);
        gates_total.push(env.scenario().gates.len());
    }
    pb.finish_and_clear();
    Ok((results, gates_total))
}

/// The summary of `results` (episodes of `seed` on the scenario named `scenario`, run by
/// `policy` in `env`), with the intervals of its success rate and mean reward.
fn summarize(
    results: &[EpisodeResult],
    scenario: String,
    policy: &dyn Policy,
    seed: u64,
    env: &Env,
) -> (Summary, Interval, Interval) {
    let n = results.len() as u64;
    let successes = results.iter().filter(|r| r.success()).count() as u64;
    let rewards: Vec<f64> = results.iter().map(|r| r.reward).collect();
    let sr = wilson(successes, n);
    let rw = mean_interval(&rewards);
    let count = |f: &dyn Fn(&EpisodeResult) -> bool| results.iter().filter(|r| f(r)).count() as u64;
    let summary = Summary {
        scenario,
        policy: policy.name(),
        seed,
        episodes: n,
        success_rate: sr.value,
        success_ci: (sr.lo, sr.hi),
        mean_reward: rw.value,
        reward_ci: (rw.lo, rw.hi),
        mean_steps: results.iter().map(|r| r.steps as f64).sum::<f64>() / n.max(1) as f64,
        mean_gates_passed: results.iter().map(|r| r.gates_passed as f64).sum::<f64>()
            / n.max(1) as f64,
        collisions: count(&|r| r.collision.is_some()),
        misses: count(&|r| {
            matches!(
                r.outcome,
                shopfloor_core::mission::Outcome::MissedGate { .. }
            )
        }),
        timeouts: count(&|r| r.outcome == shopfloor_core::mission::Outcome::TimeLimit),
        person_collisions: count(&|r| {
            r.collision
                .is_some_and(|c| c.kind == shopfloor_core::components::CollisionKind::Person)
        }),
        interventions: results
            .iter()
            .map(|r| r.metrics.get("safety.interventions").copied())
            .sum::<Option<f64>>(),
        safety: match &env.scenario().safety.mode {
            shopfloor_core::scenario::SafetyMode::Off => "off".into(),
            shopfloor_core::scenario::SafetyMode::Oracle => "oracle".into(),
            shopfloor_core::scenario::SafetyMode::Detector(p) => format!("detector:{p}"),
        },
    };
    (summary, sr, rw)
}

/// The per-episode table: outcome, reward, steps, gates passed (of its world's) and path length.
fn episode_table(results: &[EpisodeResult], gates_total: &[usize]) -> Table {
    let mut t = Table::new(["episode", "outcome", "reward", "steps", "gates", "path (m)"]);
    for (r, total) in results.iter().zip(gates_total) {
        t.row([
            r.episode.to_string(),
            r.outcome.label(),
            format!("{:.2}", r.reward),
            r.steps.to_string(),
            format!("{}/{}", r.gates_passed, total),
            format!("{:.1}", r.path_length),
        ]);
    }
    t
}

/// The summary table, with the success rate `sr` and mean reward `rw` and their intervals.
fn summary_table(summary: &Summary, sr: Interval, rw: Interval) -> Table {
    let mut s = Table::new(["metric", "value"]);
    s.row(["scenario", &summary.scenario])
        .row(["policy", &summary.policy])
        .row(["seed", &summary.seed.to_string()])
        .row(["episodes", &summary.episodes.to_string()])
        .row(["success rate (95% CI)", &sr.fmt_percent()])
        .row(["mean reward (95% CI)", &rw.fmt(2)])
        .row(["mean steps", &format!("{:.1}", summary.mean_steps)])
        .row([
            "mean gates passed",
            &format!("{:.2}", summary.mean_gates_passed),
        ])
        .row(["collisions", &summary.collisions.to_string()])
        .row(["missed gates", &summary.misses.to_string()])
        .row(["timeouts", &summary.timeouts.to_string()])
        .row(["person collisions", &summary.person_collisions.to_string()])
        .row(["safety", &summary.safety]);
    if let Some(i) = summary.interventions {
        s.row(["safety interventions", &format!("{i}")]);
    }
    s
}
