//! The parallel batch run: every unit of the plan (or of one shard) on a rayon pool of `jobs`
//! workers, results streamed to `episodes.csv` in plan order whatever finishes first.
//!
//! Workers take units in plan order from a shared counter, run them and send the rows to the
//! writer (the calling thread), which keeps a small reorder buffer and appends each row as soon
//! as every row before it is written, flushing each one. So the file is always a prefix of the
//! final one: `--resume` re-reads it, drops a partial last line, re-runs the unit that was cut
//! (checking the rows it already had) and continues.
//!
//! The batch also records the trajectories the report plots, while it runs their episodes;
//! after a resume it re-runs the units of plotted episodes it did not run now, so the report
//! writes the same plots without running anything.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use indicatif::ProgressBar;
use shopfloor_core::PluginSet;
use shopfloor_core::episode::EpisodeResult;

use crate::error::EvalError;
use crate::experiment::Prepared;
use crate::manifest::{MANIFEST, Manifest};
use crate::plan::{EpisodeRef, Plan, Shard, Unit};
use crate::report::{self, Summary};
use crate::results::{CsvAppender, Row, columns, open_append, read_rows};
use crate::trajectories::{PlotData, TrajectoryPlots};
use crate::workers::{UnitWork, run_units_collect, stream_units};

/// The results file's name inside a results folder.
pub const EPISODES_CSV: &str = "episodes.csv";

/// How to run an experiment.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Worker threads (at least 1).
    pub jobs: usize,
    /// The results folder.
    pub out: PathBuf,
    /// Continue the results already in `out` instead of refusing to touch them.
    pub resume: bool,
    /// Run only this slice of the units.
    pub shard: Option<Shard>,
    /// Write PNG plots (a resumed run re-runs the plotted episodes it did not run now).
    pub plots: bool,
    /// Show a progress bar on a terminal.
    pub progress: bool,
}

/// What a run did.
#[derive(Debug, Clone)]
pub struct RunReport {
    /// The results folder.
    pub out: PathBuf,
    /// Episodes in this run's slice.
    pub episodes: usize,
    /// Episodes found already done (`--resume`).
    pub resumed: usize,
    /// Episodes run now.
    pub ran: usize,
    /// Control steps of the episodes run now.
    pub steps: u64,
    /// Wall-clock seconds spent running episodes (not in any result file).
    pub seconds: f64,
    /// The summary written to `summary.json`.
    pub summary: Summary,
}

impl RunReport {
    /// Episodes per second of the episodes run now.
    pub fn episodes_per_second(&self) -> f64 {
        self.ran as f64 / self.seconds.max(1e-9)
    }
    /// Control steps per second of the episodes run now.
    pub fn steps_per_second(&self) -> f64 {
        self.steps as f64 / self.seconds.max(1e-9)
    }
}

fn check_folder(opts: &RunOptions, manifest: &Manifest) -> Result<(), EvalError> {
    let out = &opts.out;
    let has_manifest = out.join(MANIFEST).exists();
    let has_rows = out.join(EPISODES_CSV).exists();
    if !opts.resume {
        if has_manifest || has_rows {
            return Err(EvalError::results(
                out,
                "already holds results: pass --resume to continue them, or choose another --out",
            ));
        }
        return Ok(());
    }
    if has_manifest {
        let found = Manifest::read(out)?;
        if let Some(diff) = found.plan_difference(manifest) {
            return Err(EvalError::results(
                out,
                format!("holds results of another plan ({diff}); use a fresh --out"),
            ));
        }
        if found.shard != manifest.shard {
            let show = |s: Option<Shard>| s.map_or("all".to_string(), |s| s.to_string());
            return Err(EvalError::results(
                out,
                format!(
                    "holds shard {} but this run is shard {}",
                    show(found.shard),
                    show(manifest.shard)
                ),
            ));
        }
    } else if has_rows {
        return Err(EvalError::results(
            out,
            "has an episodes.csv but no manifest.json, so it cannot be resumed safely",
        ));
    }
    Ok(())
}

/// Writes the manifest into a fresh results folder, or checks the one being resumed.
fn open_folder(prepared: &Prepared, opts: &RunOptions) -> Result<(), EvalError> {
    let plan = &prepared.plan;
    let mut manifest = Manifest {
        format: crate::manifest::MANIFEST_FORMAT,
        experiment: prepared.experiment.clone(),
        experiment_from_results: None,
        shard: opts.shard,
        columns: columns(&plan.metrics),
        plan: plan.clone(),
    };
    check_folder(opts, &manifest)?;
    let out = &opts.out;
    std::fs::create_dir_all(out).map_err(|e| EvalError::io(out, "creating", e))?;
    let experiment = Path::new(&prepared.experiment);
    if experiment.is_absolute() {
        manifest.experiment_from_results = Some(crate::paths::display_path(experiment, out));
    }
    // Temp files of a killed run's atomic writes (the manifest, the summary, plots).
    shopfloor_core::io::remove_stale_temps(out)
        .map_err(|e| EvalError::io(out, "cleaning up", e))?;
    manifest.write(out)
}

/// Checks that the rows already on file are the first ones of `order` (plan positions).
fn check_existing(
    plan: &Plan,
    episodes: &[EpisodeRef],
    order: &[usize],
    existing: &[Row],
    csv_path: &Path,
) -> Result<(), EvalError> {
    if existing.len() > order.len() {
        return Err(EvalError::results(
            csv_path,
            format!(
                "has {} rows but the plan has {} episodes",
                existing.len(),
                order.len()
            ),
        ));
    }
    for (i, row) in existing.iter().enumerate() {
        let expected = plan.key(&episodes[order[i]]);
        if row.key != expected {
            return Err(EvalError::results(
                csv_path,
                format!(
                    "line {}: found {} where the plan has {expected}",
                    i + 2,
                    row.key
                ),
            ));
        }
    }
    Ok(())
}

/// Units still to run, with how many of their rows are already on file.
fn units_to_run(units: &[Unit], done: usize) -> Vec<(Unit, usize)> {
    let mut offset = 0;
    let mut todo = Vec::new();
    for u in units {
        if offset + u.len > done {
            todo.push((*u, done.saturating_sub(offset)));
        }
        offset += u.len;
    }
    todo
}

/// The writer's side of a run: puts units' results back in plan order, checks re-run rows
/// against the file, appends the new ones and keeps the plotted trajectories.
struct RowWriter<'a> {
    plan: &'a Plan,
    episodes: &'a [EpisodeRef],
    todo: &'a [(Unit, usize)],
    existing: &'a [Row],
    csv_path: &'a Path,
    appender: CsvAppender,
    plots: Option<&'a mut TrajectoryPlots>,
    pb: &'a ProgressBar,
    pending: BTreeMap<usize, Vec<EpisodeResult>>,
    next_to_write: usize,
    written: usize,
    ran: usize,
    steps: u64,
    failure: Option<EvalError>,
}

impl RowWriter<'_> {
    /// Closes the file; the episodes and steps run now, and the failure if there was one.
    fn finish(self) -> (usize, u64, Option<EvalError>) {
        (self.ran, self.steps, self.failure)
    }

    /// Takes the results of `todo[i]`; `false` stops the run (after a failure).
    fn accept(&mut self, i: usize, result: Result<Vec<EpisodeResult>, EvalError>) -> bool {
        if self.failure.is_some() {
            return false;
        }
        match result {
            Ok(results) => {
                self.pending.insert(i, results);
            }
            Err(e) => {
                self.failure = Some(e);
                return false;
            }
        }
        while let Some(results) = self.pending.remove(&self.next_to_write) {
            if let Err(e) = self.write_unit(self.todo[self.next_to_write], &results) {
                self.failure = Some(e);
                return false;
            }
            self.next_to_write += 1;
        }
        true
    }

    fn write_unit(
        &mut self,
        (unit, skip): (Unit, usize),
        results: &[EpisodeResult],
    ) -> Result<(), EvalError> {
        let metrics = &self.plan.metrics;
        for (lane, result) in results.iter().enumerate() {
            let position = unit.start + lane;
            if let Some(plots) = self.plots.as_mut() {
                plots.record(position, result);
            }
            let row = Row::from_result(self.plan.key(&self.episodes[position]), result);
            if lane < skip {
                // Already on file from the interrupted run: it must come out the same.
                let had = &self.existing[self.written - skip + lane];
                if had.to_record(metrics) != row.to_record(metrics) {
                    return Err(EvalError::results(
                        self.csv_path,
                        format!(
                            "re-running {} gave a different row than the one on file: the code, a scenario or a checkpoint changed since the interrupted run",
                            row.key
                        ),
                    ));
                }
                continue;
            }
            self.appender
                .append(&row)
                .map_err(|err| EvalError::io(self.csv_path, "writing", err))?;
            self.written += 1;
            self.ran += 1;
            self.steps += u64::from(result.steps);
            self.pb
                .set_message(format!("last: {}", result.outcome.label()));
            self.pb.inc(1);
        }
        Ok(())
    }
}

/// Records the plotted trajectories `plots` still lacks (episodes not run now: a resumed run's
/// earlier ones, a merge's) by re-running their units, warning when a re-run differs from its
/// row.
pub(crate) fn fill_trajectories(
    prepared: &Prepared,
    plugins: &PluginSet,
    jobs: usize,
    rows: &[Row],
    plots: &mut TrajectoryPlots,
) -> Result<(), EvalError> {
    let plan = &prepared.plan;
    let missing = plots.missing();
    if missing.is_empty() {
        return Ok(());
    }
    let units: Vec<Unit> = plan
        .units()
        .into_iter()
        .filter(|u| plots.lacks(u))
        .collect();
    let results = run_units_collect(prepared, plugins, &units, jobs)?;
    let episodes = plan.episodes();
    for (unit, results) in units.iter().zip(results) {
        for (lane, result) in results.iter().enumerate() {
            let position = unit.start + lane;
            if missing.binary_search(&position).is_err() {
                continue;
            }
            let again = Row::from_result(plan.key(&episodes[position]), result);
            let recorded = rows.iter().find(|r| r.key == again.key);
            if recorded
                .is_some_and(|r| r.to_record(&plan.metrics) != again.to_record(&plan.metrics))
            {
                tracing::warn!(
                    "{}: re-running it for the trajectory plot gave a different row than episodes.csv",
                    again.key
                );
            }
            plots.record(position, result);
        }
    }
    Ok(())
}

/// Runs an experiment (or one shard of it) into `opts.out`, then writes the summary, failures
/// and plots.
pub fn run(
    prepared: &Prepared,
    plugins: &PluginSet,
    opts: &RunOptions,
) -> Result<RunReport, EvalError> {
    let plan = &prepared.plan;
    let out = &opts.out;
    open_folder(prepared, opts)?;
    let episodes = plan.episodes();
    let units: Vec<Unit> = plan
        .units()
        .into_iter()
        .filter(|u| opts.shard.is_none_or(|s| s.contains(u)))
        .collect();
    // Rows of this slice, in the order they are written.
    let order: Vec<usize> = units
        .iter()
        .flat_map(|u| u.start..u.start + u.len)
        .collect();
    let csv_path = out.join(EPISODES_CSV);
    let (existing, appender) = open_append(&csv_path, &plan.metrics)?;
    check_existing(plan, &episodes, &order, &existing, &csv_path)?;
    let done = existing.len();
    let todo = units_to_run(&units, done);
    let mut plots = opts
        .plots
        .then(|| TrajectoryPlots::select(plan, order.iter().copied()));

    let pb = shopfloor_report::progress::bar(order.len() as u64, "episodes");
    if !opts.progress {
        pb.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    pb.set_position(done as u64);
    let started = Instant::now();
    let todo_units: Vec<Unit> = todo.iter().map(|(u, _)| *u).collect();
    let record: Vec<bool> = todo_units
        .iter()
        .map(|u| plots.as_ref().is_some_and(|p| p.wants(u)))
        .collect();
    let mut writer = RowWriter {
        plan,
        episodes: &episodes,
        todo: &todo,
        existing: &existing,
        csv_path: &csv_path,
        appender,
        plots: plots.as_mut(),
        pb: &pb,
        pending: BTreeMap::new(),
        next_to_write: 0,
        written: done,
        ran: 0,
        steps: 0,
        failure: None,
    };
    let work = UnitWork {
        prepared,
        plugins,
        units: &todo_units,
        episodes: &episodes,
        record: &record,
    };
    stream_units(&work, opts.jobs, |i, r| writer.accept(i, r));
    let seconds = started.elapsed().as_secs_f64();
    pb.finish_and_clear();
    let (ran, steps, failure) = writer.finish();
    if let Some(e) = failure {
        return Err(e);
    }
    let rows = read_rows(&csv_path, &plan.metrics)?;
    let plot_data = match plots {
        Some(mut trajectories) => {
            fill_trajectories(prepared, plugins, opts.jobs, &rows, &mut trajectories)?;
            Some(PlotData {
                maps: prepared.arms.iter().map(|a| &a.map).collect(),
                scenarios: prepared.arms.iter().map(|a| &a.scenario).collect(),
                trajectories,
            })
        }
        None => None,
    };
    let summary = report::finalize(plan, &rows, out, opts.shard, plot_data.as_ref())?;
    Ok(RunReport {
        out: out.clone(),
        episodes: order.len(),
        resumed: done,
        ran,
        steps,
        seconds,
        summary,
    })
}

/// `DIR/episodes.csv`.
pub fn episodes_path(dir: &Path) -> PathBuf {
    dir.join(EPISODES_CSV)
}
