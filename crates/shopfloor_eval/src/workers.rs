//! The workers of a batch: a rayon pool whose threads take units in plan order from a shared
//! counter, each keeping its own environments for reuse, and run them with
//! [`crate::runner::run_lanes`]; a panic becomes an error naming the unit's first episode.

use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;

use shopfloor_core::episode::EpisodeResult;
use shopfloor_core::{Env, EnvError, PluginSet};

use crate::error::EvalError;
use crate::experiment::Prepared;
use crate::plan::{EpisodeRef, Unit};
use crate::runner::{LaneObserver, RunError, run_lanes};

/// Builds environments for units, keeping them for reuse (a worker's cache, one list per arm).
#[derive(Default)]
pub(crate) struct EnvCache {
    envs: BTreeMap<usize, Vec<Env>>,
}

impl EnvCache {
    pub(crate) fn get(
        &mut self,
        prepared: &Prepared,
        plugins: &PluginSet,
        arm: usize,
        lanes: usize,
    ) -> Result<&mut [Env], EnvError> {
        let envs = self.envs.entry(arm).or_default();
        while envs.len() < lanes {
            envs.push(prepared.build_env(plugins, arm)?);
        }
        Ok(&mut envs[..lanes])
    }

    pub(crate) fn forget(&mut self, arm: usize) {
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
    let outcome = catch_unwind(AssertUnwindSafe(|| -> Result<_, RunError> {
        let envs = cache.get(prepared, plugins, unit.arm, unit.len)?;
        let mut policy = prepared.arms[unit.arm].factory.make_batch(unit.len)?;
        let ids: Vec<(u64, u64)> = eps.iter().map(|e| (e.seed, e.episode)).collect();
        run_lanes(envs, policy.as_mut(), &ids, record_trajectories, watch)
    }));
    match outcome {
        Ok(r) => r.map_err(|e| fail(e.to_string())),
        Err(p) => {
            cache.forget(unit.arm);
            Err(fail(format!("panicked: {}", panic_message(p))))
        }
    }
}

/// Runs units on a pool of `jobs` workers, in parallel, with trajectories on, returning
/// results in unit order.
pub(crate) fn run_units_collect(
    prepared: &Prepared,
    plugins: &PluginSet,
    units: &[Unit],
    jobs: usize,
) -> Result<Vec<Vec<EpisodeResult>>, EvalError> {
    let episodes = prepared.plan.episodes();
    let mut out: Vec<Option<Vec<EpisodeResult>>> = vec![None; units.len()];
    let mut first_error = None;
    let work = UnitWork {
        prepared,
        plugins,
        units,
        episodes: &episodes,
        record: &vec![true; units.len()],
    };
    stream_units(&work, jobs, |i, r| {
        match r {
            Ok(v) => out[i] = Some(v),
            Err(e) => {
                first_error.get_or_insert(e);
                return false;
            }
        }
        true
    });
    if let Some(e) = first_error {
        return Err(e);
    }
    Ok(out
        .into_iter()
        .map(|v| v.expect("every unit ran"))
        .collect())
}

/// Units to run and what they run with.
pub(crate) struct UnitWork<'a> {
    /// The arms.
    pub prepared: &'a Prepared,
    /// The plugins environments are built from.
    pub plugins: &'a PluginSet,
    /// The units, in the order workers take them.
    pub units: &'a [Unit],
    /// The plan's episodes.
    pub episodes: &'a [EpisodeRef],
    /// Per unit, whether to record its trajectories.
    pub record: &'a [bool],
}

/// Runs `work`'s units on `jobs` workers that take them in order; `sink(i, result)` is called
/// on the calling thread as results arrive (in any order). Returning `false` stops the workers
/// after their current unit.
pub(crate) fn stream_units(
    work: &UnitWork<'_>,
    jobs: usize,
    mut sink: impl FnMut(usize, Result<Vec<EpisodeResult>, EvalError>) -> bool,
) {
    let units = work.units;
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
                                work.prepared,
                                work.plugins,
                                &mut cache,
                                unit,
                                work.episodes,
                                work.record[i],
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
