//! `shopfloor replay KEY --from DIR [--record FILE.rrd | --spawn]`: re-runs exactly the episode a
//! replay key names and checks it against its row in `DIR/episodes.csv` (exit code 1 when it no
//! longer reproduces), optionally recording it with rerun.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;
use shopfloor_core::episode::StepObserver;
use shopfloor_eval::ReplayKey;
use shopfloor_report::Table;

use super::eval_error;
use crate::BadInput;
use crate::Setup;
use crate::recording::{EpisodeRecorder, RecordTarget};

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

/// The recorder `--record` or `--spawn` asks for, if any.
fn recorder(args: &ReplayArgs, setup: &Setup) -> anyhow::Result<Option<Box<dyn EpisodeRecorder>>> {
    let target = match (&args.record, args.spawn) {
        (Some(path), _) => RecordTarget::File(path),
        (None, true) => RecordTarget::Viewer,
        (None, false) => return Ok(None),
    };
    let Some(open) = setup.recorder else {
        return Err(BadInput(
            "this shopfloor was built without rerun support: rebuild it with `cargo build --release --features rerun`"
                .into(),
        )
        .into());
    };
    Ok(Some(open(target)?))
}

/// Runs the command.
pub fn run(args: ReplayArgs, setup: &Setup) -> anyhow::Result<()> {
    let mut rec = recorder(&args, setup)?;
    let plugins = (setup.plugins)();
    let observer = rec.as_deref_mut().map(|r| r as &mut dyn StepObserver);
    let replay = shopfloor_eval::replay(&args.key, &args.from, &plugins, setup.policies, observer)
        .map_err(eval_error)?;
    if let Some(rec) = rec {
        rec.finish()?;
    }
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
