//! `shopfloor merge DIR... --out DIR`: combines the results folders of an experiment's shards
//! into the folder one unsharded run would have written.

use std::path::PathBuf;

use clap::Args;
use shopfloor_eval::MergeOptions;

use super::eval_error;
use crate::Setup;

/// Arguments of `shopfloor merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The shard folders (each written by `shopfloor eval ... --shard I/N`).
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// The merged results folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Skip the PNG plots (they re-run a few episodes per arm).
    #[arg(long)]
    pub no_plots: bool,
    /// Worker threads for those re-runs (default: the number of CPUs).
    #[arg(long, short = 'j')]
    pub jobs: Option<usize>,
}

/// Runs the command.
pub fn run(args: MergeArgs, setup: &Setup) -> anyhow::Result<()> {
    let plugins = (setup.plugins)();
    let jobs = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1);
    let summary = shopfloor_eval::merge(
        &args.dirs,
        &plugins,
        setup.policies,
        &MergeOptions {
            out: args.out.clone(),
            plots: !args.no_plots,
            jobs,
        },
    )
    .map_err(eval_error)?;
    println!(
        "merged {} folders: {} episodes ({} failed) into {}",
        args.dirs.len(),
        summary.episodes,
        summary.failures,
        args.out.display()
    );
    Ok(())
}
