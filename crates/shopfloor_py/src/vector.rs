//! `shopfloor._native.VecEnv`: many Rust [`Env`]s stepped in parallel with the GIL released (the
//! calling thread and a rayon pool of helpers, one chunk of sub-environments each), returning
//! batched NumPy arrays: each environment copies its observation straight into its row of a new
//! NumPy array (one copy, no per-environment Python).
//!
//! Autoreset follows Gymnasium's `NEXT_STEP` mode: the step that ends a sub-environment's
//! episode returns its last observation with `terminated`/`truncated` set; the next `step` call
//! ignores that sub-environment's action, resets it to the next episode of its seed and returns
//! the reset observation with reward 0 and both flags false.
//!
//! Handing work to the helpers and waiting for them costs tens of microseconds, more than a few
//! cheap steps: the calling thread times the sub-environments it steps, and a call whose
//! expected work (sub-environments x the running mean cost of one) is under
//! [`PARALLEL_MIN_NS`] runs on the calling thread alone. Results never depend on it.

use numpy::{PyArray1, PyArray2, PyArray4, PyArrayMethods, PyReadonlyArray1};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use shopfloor_core::Env;
use shopfloor_core::mission::Outcome;

use crate::convert::{image_shape, space_to_py};
use crate::env::checked_action;
use crate::errors::{catch, env_error};
use crate::world::{build_scenario, load_scenario_for};

/// One sub-environment and whether its next step is an autoreset.
/// Most sub-environments one vector env holds (each world takes about a megabyte with the
/// camera; beyond this a typo such as `10**6` would build worlds until memory runs out).
pub const MAX_NUM_ENVS: usize = 4096;

/// Most threads a vector env starts.
pub const MAX_NUM_THREADS: usize = 1024;

struct Slot {
    env: Env,
    autoreset: bool,
}

/// What one sub-environment reports for a reset or step.
#[derive(Debug, Clone, Copy, Default)]
struct Out {
    reward: f64,
    terminated: bool,
    truncated: bool,
    step: u32,
    gates_passed: usize,
    path_length: f64,
    episode_reward: f64,
    outcome: Option<Outcome>,
    seed: u64,
    episode: u64,
}

impl Out {
    /// Copies `env`'s observation into its rows and reads its info.
    fn record(env: &Env, image: &mut [f32], vector: &mut [f32]) -> Result<Self, String> {
        let obs = env.observation();
        if obs.image.len() != image.len() || obs.vector.len() != vector.len() {
            return Err(format!(
                "observation has {} image and {} vector values, the space {} and {}",
                obs.image.len(),
                obs.vector.len(),
                image.len(),
                vector.len()
            ));
        }
        image.copy_from_slice(&obs.image);
        vector.copy_from_slice(&obs.vector);
        let info = env.info();
        let (seed, episode) = env.episode_id();
        Ok(Self {
            step: info.step,
            gates_passed: info.gates_passed,
            path_length: info.path_length,
            episode_reward: info.episode_reward,
            outcome: info.outcome,
            seed,
            episode,
            ..Self::default()
        })
    }
}

/// What to do with one sub-environment in a `reset` call.
#[derive(Debug, Clone, Copy)]
enum ResetKind {
    /// Leave it as it is (masked out).
    Keep,
    /// Episode `episode` of `seed`.
    Episode(u64, u64),
    /// The next episode of its current seed.
    Next,
}

/// `n` rows of `len` values of `buf` (empty rows when `len` is 0).
/// One sub-environment's work: its index, its slot, its image and vector rows, its result.
type WorkItem<'a> = (
    usize,
    (
        ((&'a mut Slot, &'a mut [f32]), &'a mut [f32]),
        &'a mut Result<Out, String>,
    ),
);

fn rows(buf: &mut [f32], len: usize, n: usize) -> Vec<&mut [f32]> {
    if len == 0 {
        (0..n).map(|_| <&mut [f32]>::default()).collect()
    } else {
        buf.chunks_mut(len).collect()
    }
}

/// Expected work of one call below which the calling thread steps every sub-environment
/// itself (measured on a 2-core machine: a factory step with the camera is about 36 us, a
/// corridor step 4 us; 2 factory envs or 32 corridor envs ran faster inline, 8 factory envs
/// faster on two threads).
pub const PARALLEL_MIN_NS: f64 = 150_000.0;

/// Many shopfloor environments stepped in parallel (the native half of
/// `shopfloor.ShopfloorVecEnv`).
#[pyclass(name = "VecEnv", module = "shopfloor._native")]
pub struct PyVecEnv {
    slots: Vec<Slot>,
    /// Helpers beside the calling thread (`None` when stepping on it alone).
    pool: Option<rayon::ThreadPool>,
    threads: usize,
    /// Running mean of one sub-environment's share of a call, nanoseconds (`None` until the
    /// first call has measured it).
    cost_ns: Option<f64>,
    image_shape: Option<[usize; 3]>,
    image_len: usize,
    vector_len: usize,
    n_actions: usize,
    base_seed: u64,
    started: bool,
}

impl PyVecEnv {
    /// Runs `f` on every slot in parallel (GIL released), each writing its observation into its
    /// rows of new NumPy arrays; returns the observation dict and each slot's report.
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        what: &'static str,
        f: impl Fn(usize, &mut Slot, &mut [f32], &mut [f32]) -> Result<Out, String> + Sync,
    ) -> PyResult<(Bound<'py, PyDict>, Vec<Out>)> {
        let n = self.slots.len();
        let (il, vl) = (self.image_len, self.vector_len);
        // SAFETY: the arrays are new and not shared with Python until this returns; `f` fills
        // every row (`Out::record` checks the lengths) or the call fails and they are dropped.
        let images = self
            .image_shape
            .map(|[c, h, w]| unsafe { PyArray4::<f32>::new(py, [n, c, h, w], false) });
        let vectors = unsafe { PyArray2::<f32>::new(py, [n, vl], false) };
        let image_buf: &mut [f32] = match &images {
            Some(a) => unsafe { a.as_slice_mut() }.expect("new arrays are contiguous"),
            None => &mut [],
        };
        let vector_buf = unsafe { vectors.as_slice_mut() }.expect("new arrays are contiguous");
        let pool = self.pool.as_ref();
        let threads = self.threads.min(n);
        let mut outs: Vec<Result<Out, String>> = vec![Err(String::new()); n];
        let mut work: Vec<_> = self
            .slots
            .iter_mut()
            .zip(rows(image_buf, il, n))
            .zip(rows(vector_buf, vl, n))
            .zip(outs.iter_mut())
            .enumerate()
            .collect();
        let run_chunk = |chunk: &mut [WorkItem]| {
            for (i, (((slot, img), vec), out)) in chunk.iter_mut() {
                let i = *i;
                **out = catch(what, || f(i, slot, img, vec))
                    .inspect_err(|_| {
                        // The world may be half-stepped: reset it before its next step.
                        slot.autoreset = true;
                    })
                    .and_then(|r| r)
                    .map_err(|e| format!("sub-environment {i}: {e}"));
            }
        };
        let worth_it = self.cost_ns.is_none_or(|c| c * n as f64 >= PARALLEL_MIN_NS);
        let (elapsed, stepped) = py.detach(|| {
            let timed = |chunk: &mut [_]| {
                let t = std::time::Instant::now();
                run_chunk(chunk);
                (t.elapsed().as_nanos() as f64, chunk.len())
            };
            match pool {
                // The calling thread steps the first chunk itself while the helpers take the
                // others: no hand-off to the pool and back for the caller's share.
                Some(pool) if threads > 1 && worth_it => pool.in_place_scope(|scope| {
                    let mut chunks = work.chunks_mut(n.div_ceil(threads));
                    let first = chunks.next().expect("n >= 1");
                    for chunk in chunks {
                        scope.spawn(|_| run_chunk(chunk));
                    }
                    timed(first)
                }),
                _ => timed(&mut work),
            }
        });
        let per_env = elapsed / stepped.max(1) as f64;
        self.cost_ns = Some(self.cost_ns.map_or(per_env, |c| 0.9 * c + 0.1 * per_env));
        drop(work);
        let outs = outs
            .into_iter()
            .collect::<Result<Vec<_>, _>>()
            .map_err(PyRuntimeError::new_err)?;
        let d = PyDict::new(py);
        if let Some(images) = images {
            d.set_item(intern!(py, "image"), images)?;
        }
        d.set_item(intern!(py, "vector"), vectors)?;
        Ok((d, outs))
    }
}

/// Gymnasium's vector info: each key an array over the sub-environments and `_key` a mask of
/// the sub-environments that have it (the always-present keys share one all-true mask).
fn info_dict<'py>(py: Python<'py>, outs: &[Out]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let all = PyArray1::from_vec(py, vec![true; outs.len()]);
    macro_rules! column {
        ($key:literal, $mask:literal, $f:expr) => {{
            let v: Vec<_> = outs.iter().map($f).collect();
            d.set_item(intern!(py, $key), PyArray1::from_slice(py, &v))?;
            d.set_item(intern!(py, $mask), &all)?;
        }};
    }
    column!("step", "_step", |o: &Out| o.step as i64);
    column!("gates_passed", "_gates_passed", |o: &Out| o.gates_passed
        as i64);
    column!("path_length", "_path_length", |o: &Out| o.path_length);
    column!("episode_reward", "_episode_reward", |o: &Out| o
        .episode_reward);
    column!("episode_seed", "_episode_seed", |o: &Out| o.seed);
    column!("episode_index", "_episode_index", |o: &Out| o.episode);
    if outs.iter().any(|o| o.outcome.is_some()) {
        let mask: Vec<bool> = outs.iter().map(|o| o.outcome.is_some()).collect();
        let labels: Vec<Py<PyAny>> = outs
            .iter()
            .map(|o| match o.outcome {
                Some(x) => pyo3::types::PyString::new(py, &x.label())
                    .into_any()
                    .unbind(),
                None => py.None(),
            })
            .collect();
        let success: Vec<bool> = outs
            .iter()
            .map(|o| o.outcome == Some(Outcome::Success))
            .collect();
        d.set_item(intern!(py, "outcome"), PyArray1::from_vec(py, labels))?;
        d.set_item(intern!(py, "_outcome"), PyArray1::from_slice(py, &mask))?;
        d.set_item(
            intern!(py, "is_success"),
            PyArray1::from_slice(py, &success),
        )?;
        d.set_item(intern!(py, "_is_success"), PyArray1::from_slice(py, &mask))?;
    }
    Ok(d)
}

#[pymethods]
impl PyVecEnv {
    /// Builds `num_envs` environments of `scenario` (path or bundled name, `overrides` as JSON
    /// text) and a pool of `num_threads` threads (0: one per core).
    #[new]
    #[pyo3(signature = (scenario, num_envs, overrides=None, num_threads=0, observation_from=None))]
    fn new(
        py: Python<'_>,
        scenario: &str,
        num_envs: usize,
        overrides: Option<&str>,
        num_threads: usize,
        observation_from: Option<&str>,
    ) -> PyResult<Self> {
        if !(1..=MAX_NUM_ENVS).contains(&num_envs) {
            return Err(PyValueError::new_err(format!(
                "num_envs must be in [1, {MAX_NUM_ENVS}], got {num_envs}"
            )));
        }
        if num_threads > MAX_NUM_THREADS {
            return Err(PyValueError::new_err(format!(
                "num_threads must be in [0, {MAX_NUM_THREADS}] (0: one per core), got {num_threads}"
            )));
        }
        let threads = if num_threads == 0 {
            std::thread::available_parallelism().map_or(1, |n| n.get())
        } else {
            num_threads
        };
        let pool = if threads > 1 {
            Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads - 1)
                    .thread_name(|i| format!("shopfloor-vec-{i}"))
                    .build()
                    .map_err(|e| {
                        PyRuntimeError::new_err(format!("cannot start the thread pool: {e}"))
                    })?,
            )
        } else {
            None
        };
        let origin = scenario;
        let scenario = py.detach(|| load_scenario_for(origin, overrides, observation_from))?;
        let base_seed = scenario.seed;
        let build = |_| build_scenario(scenario.clone(), origin);
        let envs: Vec<Env> = py.detach(|| match &pool {
            Some(pool) => pool.install(|| (0..num_envs).into_par_iter().map(build).collect()),
            None => (0..num_envs).map(build).collect::<PyResult<Vec<_>>>(),
        })?;
        let space = envs[0].observation_space().clone();
        let image_shape = image_shape(&space);
        let vector_len = space.get("vector").map_or(0, |s| s.flat_len());
        Ok(Self {
            n_actions: envs[0].scenario().num_actions(),
            slots: envs
                .into_iter()
                .map(|env| Slot {
                    env,
                    autoreset: false,
                })
                .collect(),
            pool,
            threads,
            cost_ns: None,
            image_shape,
            image_len: image_shape.map_or(0, |s| s.iter().product()),
            vector_len,
            base_seed,
            started: false,
        })
    }

    /// Resets sub-environments and returns `(observation, info)` for all of them.
    /// `seeds[i]` starts episode 0 of that seed in sub-environment `i`; without a seed (no list,
    /// or `None` in it) a sub-environment starts its next episode (the first reset uses the scenario's seed plus `i`). With
    /// `mask`, only the sub-environments where it is true are reset; the others keep their
    /// current state and report it.
    #[pyo3(signature = (seeds=None, mask=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Option<Vec<Option<u64>>>,
        mask: Option<Vec<bool>>,
    ) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
        let n = self.slots.len();
        for (name, len) in [
            ("seeds", seeds.as_ref().map(Vec::len)),
            ("reset_mask", mask.as_ref().map(Vec::len)),
        ] {
            if let Some(len) = len
                && len != n
            {
                return Err(PyValueError::new_err(format!(
                    "{name} has {len} entries, the vector env has {n} sub-environments"
                )));
            }
        }
        let mask = mask.unwrap_or_else(|| vec![true; n]);
        if !self.started && mask.iter().any(|m| !m) {
            return Err(PyRuntimeError::new_err(
                "the first reset must reset every sub-environment (no reset_mask)",
            ));
        }
        let kinds: Vec<ResetKind> = (0..n)
            .map(|i| {
                let seed = seeds.as_ref().and_then(|s| s[i]);
                match (mask[i], seed, self.started) {
                    (false, _, _) => ResetKind::Keep,
                    (true, Some(s), _) => ResetKind::Episode(s, 0),
                    (true, None, false) => {
                        ResetKind::Episode(self.base_seed.wrapping_add(i as u64), 0)
                    }
                    (true, None, true) => ResetKind::Next,
                }
            })
            .collect();
        let (obs, outs) = self.run(py, "reset", |i, slot, img, vec| {
            match kinds[i] {
                ResetKind::Keep => {}
                ResetKind::Episode(seed, episode) => {
                    slot.env.reset_episode(seed, episode);
                    slot.autoreset = false;
                }
                ResetKind::Next => {
                    slot.env.reset(None);
                    slot.autoreset = false;
                }
            }
            Out::record(&slot.env, img, vec)
        })?;
        self.started = true;
        Ok((obs, info_dict(py, &outs)?))
    }

    /// Steps every sub-environment with its action (an int64 array of length `num_envs`);
    /// returns `(observation, rewards, terminated, truncated, info)` as batched arrays.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray1<'py, i64>,
    ) -> PyResult<(
        Bound<'py, PyDict>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyDict>,
    )> {
        if !self.started {
            return Err(env_error(&shopfloor_core::EnvError::NotReset));
        }
        let n = self.slots.len();
        let raw = actions.as_slice().map_err(|e| {
            PyValueError::new_err(format!("actions must be a contiguous int64 array: {e}"))
        })?;
        if raw.len() != n {
            return Err(PyValueError::new_err(format!(
                "expected {n} actions (one per sub-environment), got {}",
                raw.len()
            )));
        }
        let na = self.n_actions;
        let acts: Vec<usize> = raw
            .iter()
            .map(|&a| checked_action(a, na))
            .collect::<PyResult<_>>()?;
        let (obs, outs) = self.run(py, "step", |i, slot, img, vec| {
            if slot.autoreset {
                slot.env.reset(None);
                slot.autoreset = false;
                return Out::record(&slot.env, img, vec);
            }
            let s = slot.env.step(acts[i]).map_err(|e| e.to_string())?;
            let (reward, terminated, truncated) = (s.reward, s.terminated, s.truncated);
            slot.autoreset = terminated || truncated;
            Ok(Out {
                reward,
                terminated,
                truncated,
                ..Out::record(&slot.env, img, vec)?
            })
        })?;
        let column = |f: fn(&Out) -> bool| {
            let v: Vec<bool> = outs.iter().map(f).collect();
            PyArray1::from_slice(py, &v)
        };
        let rewards: Vec<f64> = outs.iter().map(|o| o.reward).collect();
        let rewards = PyArray1::from_slice(py, &rewards);
        let terminated = column(|o| o.terminated);
        let truncated = column(|o| o.truncated);
        Ok((obs, rewards, terminated, truncated, info_dict(py, &outs)?))
    }

    /// Sub-environment `index`'s current frame, as `Env.render` draws it.
    #[pyo3(signature = (index, width=480, height=480, view="top"))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        index: usize,
        width: u32,
        height: u32,
        view: &str,
    ) -> PyResult<Bound<'py, numpy::PyArray3<u8>>> {
        let slot = self.slots.get(index).ok_or_else(|| {
            pyo3::exceptions::PyIndexError::new_err(format!(
                "sub-environment {index} does not exist (num_envs = {})",
                self.slots.len()
            ))
        })?;
        crate::render::render_numpy(py, &slot.env, width, height, view)
    }

    /// Number of sub-environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.slots.len()
    }

    /// Threads that may step the sub-environments (the calling thread and its helpers; a call
    /// with little work runs on the calling thread alone, see [`PARALLEL_MIN_NS`]).
    #[getter]
    fn num_threads(&self) -> usize {
        self.threads
    }

    /// Number of discrete actions of each sub-environment.
    #[getter]
    fn n_actions(&self) -> usize {
        self.n_actions
    }

    /// One sub-environment's observation space as plain data.
    #[getter]
    fn observation_space<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        space_to_py(py, self.slots[0].env.observation_space())
    }

    /// One sub-environment's action space as plain data.
    #[getter]
    fn action_space<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        space_to_py(py, self.slots[0].env.action_space())
    }

    /// The scenario's name.
    #[getter]
    fn scenario_name(&self) -> String {
        self.slots[0].env.scenario().name.clone()
    }

    /// Episode limit in control steps.
    #[getter]
    fn max_steps(&self) -> u32 {
        self.slots[0].env.episode_limit()
    }

    fn __repr__(&self) -> String {
        format!(
            "<shopfloor VecEnv scenario={:?} num_envs={} threads={}>",
            self.slots[0].env.scenario().name,
            self.slots.len(),
            self.threads
        )
    }
}
