//! `shopfloor._native.Policy`: shopfloor's policies for Python: the scripted gate follower and
//! the random baseline from the core, driving a `shopfloor._native.Env` step by step (`act`) or
//! for whole episodes in Rust (`run_episode`, GIL released).

use std::sync::Mutex;

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use shopfloor_core::Env;
use shopfloor_core::episode::{EpisodeResult, run_episode};
use shopfloor_core::policy::{Policy, PolicyContext, RandomPolicy, ScriptedPolicy};

use crate::convert::json_to_py;
use crate::env::PyEnv;
use crate::errors::no_panic;

/// A policy usable from Python.
#[pyclass(name = "Policy", module = "shopfloor._native")]
pub struct PyPolicy {
    inner: Mutex<Box<dyn Policy>>,
    name: String,
}

impl PyPolicy {
    /// Wraps a policy.
    pub fn new(policy: Box<dyn Policy>) -> Self {
        Self {
            name: policy.name(),
            inner: Mutex::new(policy),
        }
    }

    fn with<T>(&self, f: impl FnOnce(&mut dyn Policy) -> T) -> PyResult<T> {
        let mut guard = self
            .inner
            .lock()
            .map_err(|_| PyRuntimeError::new_err("the policy failed in another thread"))?;
        Ok(f(guard.as_mut()))
    }
}

fn context<'a>(env: &'a Env) -> PolicyContext<'a> {
    PolicyContext {
        truth: env.truth(),
        map: env.floor_map(),
        scenario: env.scenario(),
        streams: env.streams(),
    }
}

/// An episode's summary as a dict (`outcome` as its label, `success` added).
pub fn episode_dict<'py>(py: Python<'py>, r: &EpisodeResult) -> PyResult<Bound<'py, PyDict>> {
    let value = serde_json::to_value(r).expect("episode results serialise");
    let d = json_to_py(py, &value)?.cast_into::<PyDict>()?;
    d.set_item("outcome", r.outcome.label())?;
    d.set_item("success", r.success())?;
    Ok(d)
}

#[pymethods]
impl PyPolicy {
    /// The scripted gate follower (privileged: plans with the true pose and the map).
    #[staticmethod]
    fn scripted() -> Self {
        Self::new(Box::new(ScriptedPolicy::default()))
    }

    /// Uniformly random actions from the episode's `policy.random` stream.
    #[staticmethod]
    fn random() -> Self {
        Self::new(Box::new(RandomPolicy::default()))
    }

    /// Name for reports (`scripted`, `random`, `checkpoint:late`, ...).
    #[getter]
    fn name(&self) -> String {
        self.name.clone()
    }

    /// Tells the policy a new episode of `env` started (call after `env.reset`).
    fn reset(&self, env: PyRef<'_, PyEnv>) -> PyResult<()> {
        if env.env.is_done() && env.env.info().outcome.is_none() {
            return Err(PyRuntimeError::new_err(
                "the environment has not been reset: call env.reset(seed) first",
            ));
        }
        self.with(|p| p.reset(&context(&env.env)))
    }

    /// The action for `env`'s current observation.
    fn act(&self, py: Python<'_>, env: PyRef<'_, PyEnv>) -> PyResult<usize> {
        if env.env.is_done() {
            return Err(PyRuntimeError::new_err(
                "no episode is running: call env.reset(seed) first",
            ));
        }
        let e = &env.env;
        py.detach(|| no_panic("act", || self.with(|p| p.act(e.observation(), &context(e)))))?
    }

    /// Runs episode `episode` of `seed` in `env` to its end, in Rust, and returns its summary:
    /// `outcome`, `success`, `reward`, `steps`, `gates_passed`, `path_length`, `collision`,
    /// `metrics`, and the `trajectory` of robot positions when asked for.
    #[pyo3(signature = (env, seed=0, episode=0, trajectory=false))]
    fn run_episode<'py>(
        &self,
        py: Python<'py>,
        mut env: PyRefMut<'py, PyEnv>,
        seed: u64,
        episode: u64,
        trajectory: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let e = &mut env.env;
        let result = py.detach(|| {
            no_panic("run_episode", || {
                self.with(|p| run_episode(e, p, seed, episode, trajectory, &mut ()))
            })
        })??;
        episode_dict(py, &result)
    }

    fn __repr__(&self) -> String {
        format!("<shopfloor Policy {}>", self.name)
    }
}
