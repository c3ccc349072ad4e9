//! `shopfloor merge DIR... --out OUT`: combines the results folders of the shards of one plan
//! into the folder a single run would have written (same `episodes.csv` and `summary.json`
//! bytes). Every shard folder must hold the same plan; together they must hold every episode
//! exactly once.

use std::path::{Path, PathBuf};

use shopfloor_core::PluginSet;

use crate::batch::{EPISODES_CSV, fill_trajectories};
use crate::error::EvalError;
use crate::experiment::prepare_manifest;
use crate::manifest::{MANIFEST, Manifest};
use crate::policies::PolicyResolver;
use crate::report::finalize;
use crate::results::{Row, read_rows, write_rows};
use crate::summary::Summary;
use crate::trajectories::{PlotData, TrajectoryPlots};

/// How to merge.
#[derive(Debug, Clone)]
pub struct MergeOptions {
    /// The folder to write.
    pub out: PathBuf,
    /// Write PNG plots (re-runs a few episodes per arm).
    pub plots: bool,
    /// Worker threads for those re-runs.
    pub jobs: usize,
}

/// Merges shard folders into `opts.out`.
pub fn merge(
    dirs: &[PathBuf],
    plugins: &PluginSet,
    policies: &dyn PolicyResolver,
    opts: &MergeOptions,
) -> Result<Summary, EvalError> {
    let Some(first_dir) = dirs.first() else {
        return Err(EvalError::results(
            Path::new("."),
            "no results folders to merge",
        ));
    };
    let out = &opts.out;
    let first = Manifest::read(first_dir)?;
    if out.join(MANIFEST).exists() || out.join(EPISODES_CSV).exists() {
        // A merge of these shards that was killed (or finished) is redone: every file it
        // writes is a function of the shards, written atomically.
        let same = Manifest::read(out)
            .is_ok_and(|m| m.shard.is_none() && first.plan_difference(&m).is_none());
        if !same {
            return Err(EvalError::results(
                out,
                "already holds results; choose another --out",
            ));
        }
    }
    // A merge killed before its first file landed leaves only temp files: clean those too.
    if out.is_dir() {
        shopfloor_core::io::remove_stale_temps(out)
            .map_err(|e| EvalError::io(out, "cleaning up", e))?;
    }
    let plan = &first.plan;
    let episodes = plan.episodes();
    let mut slots: Vec<Option<(Row, &Path)>> = vec![None; episodes.len()];
    let mut shards = Vec::new();
    for dir in dirs {
        if let (Ok(a), Ok(b)) = (dir.canonicalize(), out.canonicalize())
            && a == b
        {
            return Err(EvalError::results(
                out,
                "--out must not be one of the folders merged",
            ));
        }
        let m = Manifest::read(dir)?;
        if let Some(diff) = first.plan_difference(&m) {
            return Err(EvalError::results(
                dir,
                format!("holds another plan than {} ({diff})", first_dir.display()),
            ));
        }
        shards.push(m.shard.map_or("all".to_string(), |s| s.to_string()));
        let csv = dir.join(EPISODES_CSV);
        for row in read_rows(&csv, &plan.metrics)? {
            let pos = plan
                .arm_index(&row.key.arm)
                .and_then(|a| plan.position(a, row.key.seed, row.key.episode))
                .filter(|&p| plan.key(&episodes[p]) == row.key)
                .ok_or_else(|| {
                    EvalError::results(&csv, format!("{} is not an episode of the plan", row.key))
                })?;
            if let Some((_, other)) = &slots[pos] {
                return Err(EvalError::results(
                    &csv,
                    format!(
                        "{} is also in {} (was a shard given twice?)",
                        row.key,
                        other.display()
                    ),
                ));
            }
            slots[pos] = Some((row, dir.as_path()));
        }
    }
    let missing: Vec<usize> = (0..slots.len()).filter(|&i| slots[i].is_none()).collect();
    if !missing.is_empty() {
        return Err(EvalError::results(
            first_dir,
            format!(
                "{} of {} episodes are missing, e.g. {} (shards found: {}); is a shard missing or unfinished? Finish it with `shopfloor eval ... --shard I/N --resume`",
                missing.len(),
                slots.len(),
                plan.key(&episodes[missing[0]]),
                shards.join(", ")
            ),
        ));
    }
    let rows: Vec<Row> = slots
        .into_iter()
        .map(|s| s.expect("checked above").0)
        .collect();
    std::fs::create_dir_all(out).map_err(|e| EvalError::io(out, "creating", e))?;
    let experiment = Path::new(&first.experiment);
    let merged = Manifest {
        shard: None,
        experiment_from_results: experiment
            .is_absolute()
            .then(|| crate::paths::display_path(experiment, out)),
        ..first.clone()
    };
    merged.write(out)?;
    write_rows(&out.join(EPISODES_CSV), &plan.metrics, &rows)?;
    let prepared = if opts.plots {
        Some(prepare_manifest(&first, first_dir, plugins, policies)?)
    } else {
        None
    };
    let plots = match &prepared {
        Some(p) => {
            // Shards keep no trajectories: run the plotted episodes again.
            let mut trajectories = TrajectoryPlots::select_rows(plan, &rows);
            fill_trajectories(p, plugins, opts.jobs, &rows, &mut trajectories)?;
            Some(PlotData {
                maps: p.arms.iter().map(|a| &a.map).collect(),
                scenarios: p.arms.iter().map(|a| &a.scenario).collect(),
                trajectories,
            })
        }
        None => None,
    };
    finalize(plan, &rows, out, None, plots.as_ref())
}
