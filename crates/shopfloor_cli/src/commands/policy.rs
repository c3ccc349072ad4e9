//! `shopfloor policy ensemble MEMBER... --out PATH [--with-last]`: joins trained policies
//! (checkpoint files or run folders, with `--with-last` each folder's best and last parameters)
//! into one ensemble checkpoint that acts on the mean of their Q-values, and prints what went in.

use std::path::PathBuf;

use clap::{Args, Subcommand};
use shopfloor_learn::CheckpointError;
use shopfloor_learn::ensemble;

use crate::BadInput;

/// Arguments of `shopfloor policy`.
#[derive(Debug, Args)]
pub struct PolicyArgs {
    /// What to do.
    #[command(subcommand)]
    pub action: PolicyAction,
}

/// `shopfloor policy` subcommands.
#[derive(Debug, Subcommand)]
pub enum PolicyAction {
    /// Join two or more policies trained on the same observation into one ensemble checkpoint
    /// (greedy on the mean of the members' Q-values); use it as `checkpoint:PATH`.
    Ensemble(EnsembleArgs),
}

/// Arguments of `shopfloor policy ensemble`.
#[derive(Debug, Args)]
pub struct EnsembleArgs {
    /// The members: checkpoint files, or run folders (their kept parameters).
    #[arg(required = true, num_args = 2..)]
    pub members: Vec<PathBuf>,
    /// The ensemble checkpoint to write (atomically, with its `.json` sidecar).
    #[arg(long)]
    pub out: PathBuf,
    /// Also each run folder's last parameters (`checkpoint.safetensors`) beside its kept ones:
    /// two networks from one run's training (left out where they are the same).
    #[arg(long)]
    pub with_last: bool,
}

/// Runs the command.
pub fn run(args: PolicyArgs) -> anyhow::Result<()> {
    match args.action {
        PolicyAction::Ensemble(a) => run_ensemble(a),
    }
}

fn run_ensemble(args: EnsembleArgs) -> anyhow::Result<()> {
    let snapshots = if args.with_last {
        ensemble::Snapshots::KeptAndLast
    } else {
        ensemble::Snapshots::Kept
    };
    let meta = ensemble::member_files(&args.members, snapshots)
        .and_then(|files| ensemble::write(&args.out, &files))
        .map_err(|e| match e {
            CheckpointError::Io { .. } | CheckpointError::Net { .. } => anyhow::Error::from(e),
            _ => BadInput(e.to_string()).into(),
        })?;
    let members = meta.ensemble.map(|e| e.members).unwrap_or_default();
    println!(
        "| member | source | scenario | seed | env steps | sha256 |\n| ---: | --- | --- | ---: | ---: | --- |"
    );
    for (i, m) in members.iter().enumerate() {
        println!(
            "| {i} | {} | {} | {} | {} | {} |",
            m.source,
            m.scenario.name,
            m.seed,
            m.progress.env_steps,
            &m.sha256[..12]
        );
    }
    println!(
        "wrote {} ({} {} networks, {} vector values, {})",
        args.out.display(),
        members.len(),
        meta.network.fusion,
        meta.observation.vector_names.len(),
        shopfloor_learn::checkpoint::describe_image(meta.observation.image_shape)
    );
    Ok(())
}
