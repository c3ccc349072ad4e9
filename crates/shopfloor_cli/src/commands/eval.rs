//! `shopfloor eval EXPERIMENT --jobs N --out DIR [--resume] [--shard I/N]`: every arm x seed
//! episode of an experiment file, in parallel, into a results folder (see docs/eval.md).

use std::io::Write;
use std::path::PathBuf;

use clap::Args;
use shopfloor_eval::{RunOptions, Shard};
use shopfloor_report::Table;

use super::eval_error;
use crate::Setup;

/// Arguments of `shopfloor eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Experiment file (RON), e.g. experiments/baselines.ron.
    pub experiment: PathBuf,
    /// Worker threads (default: the number of CPUs).
    #[arg(long, short = 'j')]
    pub jobs: Option<usize>,
    /// Results folder (default: runs/<experiment name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Continue the results already in the folder (after an interruption).
    #[arg(long)]
    pub resume: bool,
    /// Run only shard I of N (0-based), e.g. `--shard $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT`.
    #[arg(long)]
    pub shard: Option<Shard>,
    /// Skip the PNG plots.
    #[arg(long)]
    pub no_plots: bool,
    /// Print the summary as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Runs the command.
pub fn run(args: EvalArgs, setup: &Setup) -> anyhow::Result<()> {
    // Episodes run in parallel on `--jobs` workers, so candle's matmul gets one thread of its
    // own instead of every core (which oversubscribes the workers and scales worse).
    // SAFETY: called at the start of the command, before this process starts other threads.
    unsafe { shopfloor_learn::runtime::init_cpu_training(1) };
    let plugins = (setup.plugins)();
    let prepared = shopfloor_eval::load_experiment(&args.experiment, &plugins, setup.policies)
        .map_err(eval_error)?;
    let jobs = match args.jobs {
        Some(0) => return Err(crate::BadInput("--jobs must be at least 1".into()).into()),
        Some(j) => j,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let out = args
        .out
        .unwrap_or_else(|| PathBuf::from("runs").join(&prepared.plan.name));
    let report = shopfloor_eval::run(
        &prepared,
        &plugins,
        &RunOptions {
            jobs,
            out: out.clone(),
            resume: args.resume,
            shard: args.shard,
            plots: !args.no_plots,
            progress: true,
        },
    )
    .map_err(eval_error)?;
    let mut stdout = std::io::stdout().lock();
    if args.json {
        serde_json::to_writer_pretty(&mut stdout, &report.summary)?;
        writeln!(stdout)?;
    } else {
        let mut t = Table::new([
            "arm",
            "episodes",
            "success (95% CI)",
            "person collisions",
            "reward (95% CI)",
            "steps",
        ]);
        for a in &report.summary.arms {
            let persons = a
                .collisions
                .get("person")
                .map_or(0.0, |r| r.value * a.episodes as f64);
            t.row([
                a.name.clone(),
                a.episodes.to_string(),
                a.success_rate.fmt_percent(),
                format!("{persons:.0}"),
                a.reward.fmt(2),
                format!("{:.1}", a.steps.value),
            ]);
        }
        writeln!(stdout, "{t}")?;
        if let Some(paired) = shopfloor_eval::report::paired_table(&report.summary) {
            writeln!(
                stdout,
                "paired differences over shared seeds (Newcombe 95% CI, McNemar exact p; reward: paired t):\n{paired}"
            )?;
        }
        writeln!(
            stdout,
            "results in {} (summary.md, episodes.csv, failures.csv: {} failed)",
            out.display(),
            report.summary.failures
        )?;
    }
    let shard = args
        .shard
        .map(|s| format!(" (shard {s})"))
        .unwrap_or_default();
    eprintln!(
        "ran {} episodes{shard} in {:.2} s with {jobs} jobs: {:.2} episodes/s, {:.0} steps/s{}",
        report.ran,
        report.seconds,
        report.episodes_per_second(),
        report.steps_per_second(),
        if report.resumed > 0 {
            format!("; {} were already done", report.resumed)
        } else {
            String::new()
        }
    );
    Ok(())
}
