//! The parallel batch run: every unit of the plan (or of one shard) on a rayon pool of `jobs`
//! workers, results streamed to `episodes.csv` in plan order whatever finishes first.
//!
//! Workers take units in plan order from a shared counter, run them and send the rows to the
//! writer (the calling thread), which keeps a small reorder buffer and appends each row as soon
//! as every row before it is written, flushing each one. So the file is always a prefix of the
//! final one: `--resume` re-reads it, drops a partial last line, re-runs the unit that was cut
//! (checking the rows it already had) and continues.

use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Instant;

use shopfloor_core::episode::EpisodeResult;
use shopfloor_core::{Env, PluginSet};

use crate::error::EvalError;
use crate::experiment::Prepared;
use crate::manifest::{MANIFEST, Manifest};
use crate::plan::{EpisodeRef, Shard, Unit};
use crate::report::{self, Summary};
use crate::results::{Row, columns, open_append};
use crate::runner::{LaneObserver, run_lanes};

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
    /// Write PNG plots (trajectory plots re-run a few episodes per arm).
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

/// Builds environments for units, keeping them for reuse (a worker's cache, one list per arm).
#[derive(Default)]
pub(crate) struct EnvCache {
    envs: BTreeMap<usize, Vec<Env>>,
}

impl EnvCache {
    fn get(
        &mut self,
        prepared: &Prepared,
        plugins: &PluginSet,
        arm: usize,
        lanes: usize,
    ) -> Result<&mut [Env], String> {
        let envs = self.envs.entry(arm).or_default();
        while envs.len() < lanes {
            envs.push(prepared.build_env(plugins, arm)?);
        }
        Ok(&mut envs[..lanes])
    }

    fn forget(&mut self, arm: usize) {
        self.envs.remove(&arm);
    }
}

fn panic_message(p: Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// Runs one unit in a worker's environments; panics become errors naming the first episode.
pub(crate) fn run_unit(
    prepared: &Prepared,
    plugins: &PluginSet,
    cache: &mut EnvCache,
    unit: &Unit,
    episodes: &[EpisodeRef],
    record_trajectories: bool,
    watch: Option<LaneObserver<'_>>,
) -> Result<Vec<EpisodeResult>, EvalError> {
    let eps = &episodes[unit.start..unit.start + unit.len];
    let key = || prepared.plan.key(&eps[0]).to_string();
    let fail = |message: String| EvalError::Episode {
        key: if unit.len > 1 {
            format!("{} (unit of {} lanes)", key(), unit.len)
        } else {
            key()
        },
        message,
    };
    let outcome = catch_unwind(AssertUnwindSafe(|| -> Result<_, String> {
        let envs = cache.get(prepared, plugins, unit.arm, unit.len)?;
        let mut policy = prepared.arms[unit.arm].factory.make_batch(unit.len)?;
        let ids: Vec<(u64, u64)> = eps.iter().map(|e| (e.seed, e.episode)).collect();
        run_lanes(envs, policy.as_mut(), &ids, record_trajectories, watch)
    }));
    match outcome {
        Ok(r) => r.map_err(fail),
        Err(p) => {
            cache.forget(unit.arm);
            Err(fail(format!("panicked: {}", panic_message(p))))
        }
    }
}

/// Runs units on a pool of `jobs` workers, in parallel, returning results in unit order.
pub(crate) fn run_units_collect(
    prepared: &Prepared,
    plugins: &PluginSet,
    units: &[Unit],
    jobs: usize,
    record_trajectories: bool,
) -> Result<Vec<Vec<EpisodeResult>>, EvalError> {
    let episodes = prepared.plan.episodes();
    let mut out: Vec<Option<Vec<EpisodeResult>>> = vec![None; units.len()];
    let mut first_error = None;
    stream_units(
        prepared,
        plugins,
        units,
        &episodes,
        jobs,
        record_trajectories,
        |i, r| {
            match r {
                Ok(v) => out[i] = Some(v),
                Err(e) => {
                    first_error.get_or_insert(e);
                    return false;
                }
            }
            true
        },
    );
    if let Some(e) = first_error {
        return Err(e);
    }
    Ok(out
        .into_iter()
        .map(|v| v.expect("every unit ran"))
        .collect())
}

/// Runs `units` on `jobs` workers that take them in order; `sink(i, result)` is called on the
/// calling thread as results arrive (in any order). Returning `false` stops the workers after
/// their current unit.
fn stream_units(
    prepared: &Prepared,
    plugins: &PluginSet,
    units: &[Unit],
    episodes: &[EpisodeRef],
    jobs: usize,
    record_trajectories: bool,
    mut sink: impl FnMut(usize, Result<Vec<EpisodeResult>, EvalError>) -> bool,
) {
    let jobs = jobs.clamp(1, units.len().max(1));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .thread_name(|i| format!("shopfloor-eval-{i}"))
        .build()
        .expect("a rayon pool can be built");
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let (tx, rx) = mpsc::channel();
    std::thread::scope(|s| {
        let (next, stop) = (&next, &stop);
        s.spawn(move || {
            pool.scope(move |ps| {
                for _ in 0..jobs {
                    let tx = tx.clone();
                    ps.spawn(move |_| {
                        let mut cache = EnvCache::default();
                        loop {
                            if stop.load(Ordering::Relaxed) {
                                break;
                            }
                            let i = next.fetch_add(1, Ordering::Relaxed);
                            let Some(unit) = units.get(i) else { break };
                            let r = run_unit(
                                prepared,
                                plugins,
                                &mut cache,
                                unit,
                                episodes,
                                record_trajectories,
                                None,
                            );
                            if tx.send((i, r)).is_err() {
                                break;
                            }
                        }
                    });
                }
            });
        });
        for (i, r) in rx {
            if !sink(i, r) {
                stop.store(true, Ordering::Relaxed);
            }
        }
    });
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

/// Runs an experiment (or one shard of it) into `opts.out`, then writes the summary, failures
/// and plots.
pub fn run(
    prepared: &Prepared,
    plugins: &PluginSet,
    opts: &RunOptions,
) -> Result<RunReport, EvalError> {
    let plan = &prepared.plan;
    let out = &opts.out;
    let manifest = Manifest {
        format: crate::manifest::MANIFEST_FORMAT,
        experiment: prepared.experiment.clone(),
        shard: opts.shard,
        columns: columns(&plan.metrics),
        plan: plan.clone(),
    };
    check_folder(opts, &manifest)?;
    std::fs::create_dir_all(out).map_err(|e| EvalError::io(out, "creating", e))?;
    manifest.write(out)?;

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
    let (existing, mut appender) = open_append(&csv_path, &plan.metrics)?;
    if existing.len() > order.len() {
        return Err(EvalError::results(
            &csv_path,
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
                &csv_path,
                format!(
                    "line {}: found {} where the plan has {expected}",
                    i + 2,
                    row.key
                ),
            ));
        }
    }
    let done = existing.len();
    // Units still to run, with how many of their rows are already on file.
    let mut offset = 0;
    let mut todo: Vec<(Unit, usize)> = Vec::new();
    for u in &units {
        if offset + u.len > done {
            todo.push((*u, done.saturating_sub(offset)));
        }
        offset += u.len;
    }

    let pb = shopfloor_report::progress::bar(order.len() as u64, "episodes");
    if !opts.progress {
        pb.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    pb.set_position(done as u64);
    let started = Instant::now();
    let mut pending: BTreeMap<usize, Vec<EpisodeResult>> = BTreeMap::new();
    let mut next_to_write = 0;
    let mut written = done;
    let (mut ran, mut steps) = (0usize, 0u64);
    let mut failure: Option<EvalError> = None;
    let todo_units: Vec<Unit> = todo.iter().map(|(u, _)| *u).collect();
    stream_units(
        prepared,
        plugins,
        &todo_units,
        &episodes,
        opts.jobs,
        false,
        |i, r| {
            if failure.is_some() {
                return false;
            }
            match r {
                Ok(results) => {
                    pending.insert(i, results);
                }
                Err(e) => {
                    failure = Some(e);
                    return false;
                }
            }
            while let Some(results) = pending.remove(&next_to_write) {
                let (unit, skip) = todo[next_to_write];
                for (lane, result) in results.iter().enumerate() {
                    let e = &episodes[unit.start + lane];
                    let row = Row::from_result(plan.key(e), result);
                    if lane < skip {
                        // Already on file from the interrupted run: it must come out the same.
                        let had = &existing[written - skip + lane];
                        if had.to_record(&plan.metrics) != row.to_record(&plan.metrics) {
                            failure = Some(EvalError::results(
                                &csv_path,
                                format!(
                                    "re-running {} gave a different row than the one on file: the code, a scenario or a checkpoint changed since the interrupted run",
                                    row.key
                                ),
                            ));
                            return false;
                        }
                        continue;
                    }
                    if let Err(err) = appender.append(&row) {
                        failure = Some(EvalError::io(&csv_path, "writing", err));
                        return false;
                    }
                    written += 1;
                    ran += 1;
                    steps += u64::from(result.steps);
                    pb.set_message(format!("last: {}", result.outcome.label()));
                    pb.inc(1);
                }
                next_to_write += 1;
            }
            true
        },
    );
    let seconds = started.elapsed().as_secs_f64();
    pb.finish_and_clear();
    drop(appender);
    if let Some(e) = failure {
        return Err(e);
    }
    let rows = crate::results::read_rows(&csv_path, &plan.metrics)?;
    let plots = opts.plots.then_some(report::PlotContext {
        prepared,
        plugins,
        jobs: opts.jobs,
    });
    let summary = report::finalize(plan, &rows, out, opts.shard, plots)?;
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
