//! `shopfloor merge DIR... --out OUT`: combines the results folders of the shards of one plan
//! into the folder a single run would have written (same `episodes.csv` and `summary.json`
//! bytes). Every shard folder must hold the same plan; together they must hold every episode
//! exactly once.

use std::path::{Path, PathBuf};

use shopfloor_core::PluginSet;

use crate::batch::{EPISODES_CSV, fill_trajectories};
use crate::error::EvalError;
use crate::experiment::{Prepared, prepare_manifest};
use crate::manifest::{MANIFEST, Manifest};
use crate::plan::{EpisodeRef, Plan};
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
    refuse_other_results(out, &first)?;
    clean_stale_temps(out)?;
    let plan = &first.plan;
    let episodes = plan.episodes();
    let mut slots: Vec<Option<(Row, &Path)>> = vec![None; episodes.len()];
    let mut shards = Vec::new();
    for dir in dirs {
        let m = read_shard_manifest(dir, out, &first, first_dir)?;
        shards.push(m.shard.map_or("all".to_string(), |s| s.to_string()));
        place_rows(dir, plan, &episodes, &mut slots)?;
    }
    let rows = complete_rows(slots, plan, &episodes, &shards, first_dir)?;
    std::fs::create_dir_all(out).map_err(|e| EvalError::io(out, "creating", e))?;
    write_merged_manifest(&first, out)?;
    write_rows(&out.join(EPISODES_CSV), &plan.metrics, &rows)?;
    let prepared = if opts.plots {
        Some(prepare_manifest(&first, first_dir, plugins, policies)?)
    } else {
        None
    };
    let plots = match &prepared {
        Some(p) => Some(rerun_plotted(p, plan, plugins, opts.jobs, &rows)?),
        None => None,
    };
    finalize(plan, &rows, out, None, plots.as_ref())
}

/// Refuses an `out` that already holds results, unless they are those of a merge of these
/// shards.
fn refuse_other_results(out: &Path, first: &Manifest) -> Result<(), EvalError> {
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
    Ok(())
}

/// Removes the temp files a killed merge left in `out`, if it exists.
fn clean_stale_temps(out: &Path) -> Result<(), EvalError> {
    // A merge killed before its first file landed leaves only temp files: clean those too.
    if out.is_dir() {
        shopfloor_core::io::remove_stale_temps(out)
            .map_err(|e| EvalError::io(out, "cleaning up", e))?;
    }
    Ok(())
}

/// The manifest of shard folder `dir`, refusing `out` itself and a folder that holds another
/// plan than `first` (read from `first_dir`).
fn read_shard_manifest(
    dir: &Path,
    out: &Path,
    first: &Manifest,
    first_dir: &Path,
) -> Result<Manifest, EvalError> {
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
    Ok(m)
}

/// Puts each row of `dir`'s `episodes.csv` in the slot of its episode (by position in
/// `episodes`), refusing a row that is no episode of `plan` or whose slot is taken.
fn place_rows<'a>(
    dir: &'a Path,
    plan: &Plan,
    episodes: &[EpisodeRef],
    slots: &mut [Option<(Row, &'a Path)>],
) -> Result<(), EvalError> {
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
        slots[pos] = Some((row, dir));
    }
    Ok(())
}

/// The rows of every slot in plan order; an error naming the missing episodes (and the
/// `shards` found) when a slot is empty.
fn complete_rows(
    slots: Vec<Option<(Row, &Path)>>,
    plan: &Plan,
    episodes: &[EpisodeRef],
    shards: &[String],
    first_dir: &Path,
) -> Result<Vec<Row>, EvalError> {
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
    Ok(slots
        .into_iter()
        .map(|s| s.expect("checked above").0)
        .collect())
}

/// Writes the manifest of the merged folder `out`: `first`'s, of no shard.
fn write_merged_manifest(first: &Manifest, out: &Path) -> Result<(), EvalError> {
    let experiment = Path::new(&first.experiment);
    let merged = Manifest {
        shard: None,
        experiment_from_results: experiment
            .is_absolute()
            .then(|| crate::paths::display_path(experiment, out)),
        ..first.clone()
    };
    merged.write(out)
}

/// The plot data of `rows`, running the plotted episodes again with `jobs` threads.
fn rerun_plotted<'p>(
    p: &'p Prepared,
    plan: &Plan,
    plugins: &PluginSet,
    jobs: usize,
    rows: &[Row],
) -> Result<PlotData<'p>, EvalError> {
    // Shards keep no trajectories: run the plotted episodes again.
    let mut trajectories = TrajectoryPlots::select_rows(plan, rows);
    fill_trajectories(p, plugins, jobs, rows, &mut trajectories)?;
    Ok(PlotData {
        maps: p.arms.iter().map(|a| &a.map).collect(),
        scenarios: p.arms.iter().map(|a| &a.scenario).collect(),
        trajectories,
    })
}
