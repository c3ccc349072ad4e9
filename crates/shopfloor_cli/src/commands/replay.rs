//! `shopfloor replay KEY --from DIR [--record FILE.rrd | --spawn]`: re-runs exactly the episode a
//! replay key names and checks it against its row in `DIR/episodes.csv` (exit code 1 when it no
//! longer reproduces), optionally recording it with rerun.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;
use shopfloor_core::episode::StepObserver;
use shopfloor_eval::{BuiltinPolicies, ReplayKey};
use shopfloor_report::Table;

use super::eval_error;
use crate::BadInput;

/// Arguments of `shopfloor replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The replay key, from episodes.csv or failures.csv (`sf1:...`).
    pub key: ReplayKey,
    /// The results folder the key comes from (it holds manifest.json).
    #[arg(long = "from", default_value = ".")]
    pub from: PathBuf,
    /// Record the episode into a rerun file (needs the `rerun` feature).
    #[arg(long, value_name = "FILE.rrd")]
    pub record: Option<PathBuf>,
    /// Stream the episode to a rerun viewer started for it (needs the `rerun` feature and a
    /// `rerun` executable on the PATH).
    #[arg(long, conflicts_with = "record")]
    pub spawn: bool,
    /// Print the row as JSON.
    #[arg(long)]
    pub json: bool,
}

#[cfg(feature = "rerun")]
type Recorder = shopfloor_rerun::RerunRecorder;

#[cfg(feature = "rerun")]
fn recorder(args: &ReplayArgs) -> anyhow::Result<Option<Recorder>> {
    Ok(match (&args.record, args.spawn) {
        (Some(path), _) => Some(Recorder::save(path, "shopfloor")?),
        (None, true) => Some(Recorder::spawn("shopfloor")?),
        (None, false) => None,
    })
}

#[cfg(feature = "rerun")]
fn finish(recorder: Option<Recorder>) -> anyhow::Result<()> {
    recorder.map_or(Ok(()), Recorder::finish)
}

#[cfg(not(feature = "rerun"))]
type Recorder = ();

#[cfg(not(feature = "rerun"))]
fn recorder(args: &ReplayArgs) -> anyhow::Result<Option<Recorder>> {
    if args.record.is_some() || args.spawn {
        return Err(BadInput(
            "this shopfloor was built without rerun support: rebuild it with `cargo build --release --features rerun`"
                .into(),
        )
        .into());
    }
    Ok(None)
}

#[cfg(not(feature = "rerun"))]
fn finish(_recorder: Option<Recorder>) -> anyhow::Result<()> {
    Ok(())
}

/// Runs the command.
pub fn run(args: ReplayArgs) -> anyhow::Result<()> {
    let mut rec = recorder(&args)?;
    let plugins = crate::standard_plugins();
    let observer = rec.as_mut().map(|r| r as &mut dyn StepObserver);
    let replay =
        shopfloor_eval::replay(&args.key, &args.from, &plugins, &BuiltinPolicies, observer)
            .map_err(eval_error)?;
    finish(rec)?;
    let mut out = std::io::stdout().lock();
    let columns = shopfloor_eval::results::columns(&replay.metrics);
    let cells = replay.row.to_record(&replay.metrics);
    if args.json {
        let map: serde_json::Map<String, serde_json::Value> = columns
            .iter()
            .zip(&cells)
            .map(|(c, v)| (c.clone(), serde_json::Value::String(v.clone())))
            .collect();
        serde_json::to_writer_pretty(&mut out, &map)?;
        writeln!(out)?;
    } else {
        let mut t = Table::new(["column", "value"]);
        for (c, v) in columns.iter().zip(&cells) {
            if !v.is_empty() {
                t.row([c.clone(), v.clone()]);
            }
        }
        writeln!(out, "{t}")?;
    }
    if let Some(path) = &args.record {
        eprintln!(
            "recorded {} steps into {}",
            replay.row.steps,
            path.display()
        );
    }
    match replay.matches() {
        Some(true) => {
            eprintln!(
                "reproduces its row in {}",
                args.from.join("episodes.csv").display()
            );
            Ok(())
        }
        Some(false) => {
            let diffs: Vec<String> = replay
                .differences()
                .into_iter()
                .map(|(c, was, now)| format!("  {c}: recorded `{was}`, now `{now}`"))
                .collect();
            anyhow::bail!(
                "{} no longer reproduces its row in {}:\n{}",
                args.key,
                args.from.join("episodes.csv").display(),
                diffs.join("\n")
            )
        }
        None => {
            eprintln!(
                "(no row for this key in {} to compare with)",
                args.from.display()
            );
            Ok(())
        }
    }
}
