//! `shopfloor experiment FILE`: trains every arm of a learning experiment (e.g.
//! `experiments/table2.ron`) with the same seeds and budget, and prints the paper's Table 2
//! plus greedy success after training, as Markdown (or JSON), with one PNG of the learning
//! curves beside it.
//!
//! For a cluster sweep (one job array task per arm × seed, see docs/cluster.md), `--list`
//! prints the cells, `--cell I` trains only cell `I` into its run folder, and `--collect`
//! builds the same report from the finished run folders without training.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;
use shopfloor_learn::experiment::{
    Experiment, ExperimentError, ExperimentReport, collect_experiment, run_cell, run_experiment,
};

use super::train::train_error_is_bad_input;
use crate::BadInput;
use crate::Setup;

/// Arguments of `shopfloor experiment`.
#[derive(Debug, Args)]
pub struct ExperimentArgs {
    /// The experiment file (RON), e.g. experiments/table2.ron.
    pub file: PathBuf,
    /// Output folder; default runs/NAME.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Runs trained at the same time (overrides the file's `jobs`).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Print the report as JSON instead of Markdown.
    #[arg(long)]
    pub json: bool,
    /// Print the experiment's cells (one arm × seed run each: index, run folder, label, seed)
    /// and exit; a job array has one task per cell.
    #[arg(long, conflicts_with_all = ["cell", "collect"])]
    pub list: bool,
    /// Train only cell I of `--list` (e.g. `--cell $SLURM_ARRAY_TASK_ID`) into OUT/<run folder>.
    #[arg(long, value_name = "I", conflicts_with = "collect")]
    pub cell: Option<usize>,
    /// Train nothing: build the report from the finished run folders in OUT (written by
    /// `--cell` tasks); names every cell that has not finished.
    #[arg(long)]
    pub collect: bool,
}

/// Runs the command.
pub fn run(args: ExperimentArgs, setup: &Setup) -> anyhow::Result<()> {
    // SAFETY: called at the start of the command, before this process starts other threads.
    unsafe { shopfloor_learn::runtime::init_cpu_training(1) };
    let mut exp = Experiment::from_path(&args.file).map_err(|e| BadInput(e.to_string()))?;
    if let Some(j) = args.jobs {
        if j == 0 {
            return Err(BadInput("--jobs must be at least 1".into()).into());
        }
        exp.jobs = j;
    }
    let registry = setup.policies.fusions();
    for (i, arm) in exp.arms.iter().enumerate() {
        if !registry.contains(&arm.fusion) {
            return Err(BadInput(format!(
                "{}: arms[{i}].fusion: unknown strategy `{}` (known: {})",
                args.file.display(),
                arm.fusion,
                registry.names().join(", ")
            ))
            .into());
        }
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(&exp.name));
    let mut stdout = std::io::stdout().lock();
    if args.list {
        for c in exp.cells() {
            writeln!(
                stdout,
                "{}\t{}\t{}\t{}",
                c.index, c.dir_name, c.label, c.seed
            )?;
        }
        return Ok(());
    }
    let scenario = super::load_scenario(Some(&exp.scenario))?;
    let scenario = exp
        .apply_overrides(&scenario)
        .map_err(|m| crate::BadInput(format!("{}: {m}", args_origin(&exp))))?;
    std::fs::create_dir_all(&out).map_err(|e| anyhow::anyhow!("{}: {e}", out.display()))?;
    let plugins = (setup.plugins)();
    if let Some(i) = args.cell {
        let run = run_cell(&exp, i, &scenario, &plugins, &registry, &out, true)
            .map_err(experiment_error)?;
        writeln!(
            stdout,
            "cell {i} ({} seed {}): {} episodes, success rate {:.1}%, global reward average {:.2}; run folder {}",
            run.label,
            run.seed,
            run.summary.episodes,
            run.summary.training_success_rate * 100.0,
            run.summary.training_mean_reward,
            run.dir.display()
        )?;
        return Ok(());
    }
    let report = if args.collect {
        collect_experiment(&exp, &scenario, &out)
    } else {
        run_experiment(&exp, &scenario, &plugins, &registry, &out, true)
    }
    .map_err(experiment_error)?;
    print_report(&mut stdout, &report, &out, args.json)
}

/// An experiment error as a CLI error: a bad config or cell index is bad input (exit code 2).
fn experiment_error(e: ExperimentError) -> anyhow::Error {
    match e {
        ExperimentError::Run {
            label,
            seed,
            source,
        } if train_error_is_bad_input(&source) => {
            BadInput(format!("run `{label}` seed {seed}: {source}")).into()
        }
        e @ ExperimentError::NoCell { .. } => BadInput(e.to_string()).into(),
        e => e.into(),
    }
}

fn print_report(
    out_stream: &mut impl Write,
    report: &ExperimentReport,
    out: &std::path::Path,
    json: bool,
) -> anyhow::Result<()> {
    if json {
        serde_json::to_writer_pretty(&mut *out_stream, report)?;
        writeln!(out_stream)?;
    } else {
        write!(out_stream, "{}", report.to_markdown())?;
        writeln!(
            out_stream,
            "\nwritten: {0}/{1}.md, {0}/{1}.json, {0}/{1}_learning_curves.png",
            out.display(),
            report.name
        )?;
    }
    Ok(())
}

fn args_origin(exp: &shopfloor_learn::experiment::Experiment) -> String {
    format!("experiment `{}`", exp.name)
}
