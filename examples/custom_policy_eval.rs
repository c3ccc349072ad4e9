//! Evaluating your own policy with the evaluator library: a `PolicyResolver` adds the spec
//! `beeline` (steer straight at the next gate, ignoring obstacles) next to the built-in
//! `scripted`, `random` and `checkpoint:PATH`, an experiment compares it with the scripted
//! follower over 10 seeds, and the results folder gets the usual episodes.csv, summary.md,
//! failures.csv and plots. `shopfloor replay KEY --from DIR` needs the same resolver: your own
//! binary hands it to the command line (`examples/custom_cli.rs`), and then `eval`, `merge`
//! and `replay` know `beeline` by name.
//!
//! (factory.ron keeps the straight lines between stations free of machines, so the beeline
//! solves it too; among people, in `factory_people`, both policies collide.)
//!
//! Run it with `cargo run --example custom_policy_eval` (results go to the temp folder).

#[path = "support/beeline.rs"]
mod beeline;

use beeline::WithBeeline;
use shopfloor_eval::RunOptions;
use shopfloor_eval::experiment::{parse_experiment, prepare};

const EXPERIMENT: &str = r#"(
    name: "beeline",
    seeds: Range(start: 0, end: 10),
    arms: [
        (name: "scripted", scenario: "factory", policy: "scripted"),
        (name: "beeline", scenario: "factory", policy: "beeline"),
    ],
    plots: (trajectories: 5),
)"#;

fn main() -> Result<(), shopfloor_eval::EvalError> {
    let plugins = shopfloor::default_plugins();
    let file = parse_experiment(EXPERIMENT, "<beeline experiment>")?;
    let prepared = prepare(
        &file,
        "beeline".into(),
        "<beeline experiment>",
        ".".as_ref(),
        &plugins,
        &WithBeeline,
    )?;
    // A fresh folder each run (kept, so you can open the results): a name built from the
    // process id can collide with a folder an earlier run left behind.
    let out = tempfile::Builder::new()
        .prefix("shopfloor_beeline_")
        .tempdir()
        .expect("a temporary folder")
        .keep();
    let report = shopfloor_eval::run(
        &prepared,
        &plugins,
        &RunOptions {
            jobs: 2,
            out: out.clone(),
            resume: false,
            shard: None,
            plots: true,
            progress: false,
        },
    )?;
    for arm in &report.summary.arms {
        println!(
            "{:>9}: success {}",
            arm.name,
            arm.success_rate.fmt_percent()
        );
    }
    println!("results in {}", out.display());
    Ok(())
}
