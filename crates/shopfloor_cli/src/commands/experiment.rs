//! `shopfloor experiment FILE`: trains every arm of a learning experiment (e.g.
//! `experiments/table2.ron`) with the same seeds and budget, and prints the paper's Table 2
//! plus greedy success after training, as Markdown (or JSON), with one PNG of the learning
//! curves beside it.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;
use shopfloor_learn::FusionRegistry;
use shopfloor_learn::experiment::{Experiment, ExperimentError, run_experiment};

use super::train::train_error_is_bad_input;
use crate::BadInput;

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
}

/// Runs the command.
pub fn run(args: ExperimentArgs) -> anyhow::Result<()> {
    // SAFETY: called at the start of the command, before this process starts other threads.
    unsafe { shopfloor_learn::runtime::init_cpu_training(1) };
    let mut exp = Experiment::from_path(&args.file).map_err(|e| BadInput(e.to_string()))?;
    if let Some(j) = args.jobs {
        if j == 0 {
            return Err(BadInput("--jobs must be at least 1".into()).into());
        }
        exp.jobs = j;
    }
    let registry = FusionRegistry::builtin();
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
    let scenario = super::load_scenario(Some(&exp.scenario))?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(&exp.name));
    std::fs::create_dir_all(&out).map_err(|e| anyhow::anyhow!("{}: {e}", out.display()))?;
    let report = match run_experiment(
        &exp,
        &scenario,
        &crate::standard_plugins(),
        &registry,
        &out,
        true,
    ) {
        Ok(r) => r,
        Err(ExperimentError::Run {
            label,
            seed,
            source,
        }) if train_error_is_bad_input(&source) => {
            return Err(BadInput(format!("run `{label}` seed {seed}: {source}")).into());
        }
        Err(e) => return Err(e.into()),
    };
    let mut stdout = std::io::stdout().lock();
    if args.json {
        serde_json::to_writer_pretty(&mut stdout, &report)?;
        writeln!(stdout)?;
    } else {
        write!(stdout, "{}", report.to_markdown())?;
        writeln!(
            stdout,
            "\nwritten: {0}/{1}.md, {0}/{1}.json, {0}/{1}_learning_curves.png",
            out.display(),
            exp.name
        )?;
    }
    Ok(())
}
