//! `shopfloor._native.Policy`: shopfloor's policies for Python: the scripted gate follower and
//! the random baseline from the core, and trained checkpoints from `shopfloor_learn`, driving a
//! `shopfloor._native.Env` step by step (`act`) or for whole episodes in Rust (`run_episode`,
//! GIL released). A checkpoint is checked against the environment's observation and actions
//! before it acts, so a mismatch is a clear error rather than a silent forward drive.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use shopfloor_core::Env;
use shopfloor_core::episode::{EpisodeResult, run_episode};
use shopfloor_core::observation::Observation;
use shopfloor_core::policy::{
    GoalSeekingPolicy, Policy, PolicyContext, RandomPolicy, ScriptedPolicy,
};
use shopfloor_crowd::{DwaPolicy, OrcaPolicy, SocialForcePolicy};
use shopfloor_eval::PolicySpec;
use shopfloor_learn::CheckpointPolicy;
use shopfloor_learn::checkpoint::{CheckpointError, ObservationMeta};

use crate::convert::json_to_py;
use crate::env::PyEnv;
use crate::errors::{checkpoint_error, no_panic};

/// A policy usable from Python.
#[pyclass(name = "Policy", module = "shopfloor._native")]
pub struct PyPolicy {
    inner: Mutex<Box<dyn Policy>>,
    name: String,
    checkpoint: Option<Trained>,
}

/// What a checkpoint policy was trained on, to check environments against, and its network.
struct Trained {
    policy: Arc<CheckpointPolicy>,
    path: PathBuf,
    observation: ObservationMeta,
    meta: serde_json::Value,
}

impl PyPolicy {
    /// Wraps a policy.
    pub fn new(policy: Box<dyn Policy>) -> Self {
        Self {
            name: policy.name(),
            inner: Mutex::new(policy),
            checkpoint: None,
        }
    }

    /// Wraps a loaded checkpoint.
    pub fn from_checkpoint(policy: CheckpointPolicy) -> Self {
        let policy = Arc::new(policy);
        let checkpoint = Trained {
            path: policy.path().to_path_buf(),
            observation: policy.meta().observation.clone(),
            meta: serde_json::to_value(policy.meta()).expect("checkpoint metadata serialises"),
            policy: Arc::clone(&policy),
        };
        Self {
            checkpoint: Some(checkpoint),
            ..Self::new(Box::new(SharedCheckpoint(policy)))
        }
    }

    /// A `CheckpointError` (a `ValueError`) if `env` is not the kind of environment the
    /// checkpoint was trained on; always fine for the scripted and random policies.
    fn check(&self, env: &Env) -> PyResult<()> {
        let Some(t) = &self.checkpoint else {
            return Ok(());
        };
        match t.observation.incompatibility(&ObservationMeta::of_env(env)) {
            None => Ok(()),
            Some(reason) => Err(checkpoint_error(&CheckpointError::Mismatch {
                path: t.path.clone(),
                reason,
            })),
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

/// A checkpoint policy shared between the acting `Policy` and `q_values`.
struct SharedCheckpoint(Arc<CheckpointPolicy>);

impl Policy for SharedCheckpoint {
    fn name(&self) -> String {
        self.0.name()
    }

    fn act(&mut self, observation: &Observation, _ctx: &PolicyContext) -> usize {
        match self.0.act_batch(&[observation]) {
            Ok(a) => a[0],
            Err(e) => {
                tracing::error!("checkpoint policy {}: {e}", self.0.path().display());
                0
            }
        }
    }
}

/// The values of an array holding one input of `rank` dimensions, or a batch of them (one
/// more, leading): `(values, batch size, batched)`.
fn batch_rows(
    a: &PyReadonlyArrayDyn<'_, f32>,
    what: &str,
    rank: usize,
) -> PyResult<(Vec<f32>, usize, bool)> {
    let shape = a.shape().to_vec();
    let data = a
        .as_slice()
        .map_err(|_| PyValueError::new_err(format!("{what} must be a contiguous array")))?
        .to_vec();
    if shape.len() == rank {
        Ok((data, 1, false))
    } else if shape.len() == rank + 1 {
        Ok((data, shape[0], true))
    } else {
        Err(PyValueError::new_err(format!(
            "{what} must have {rank} dimensions (one observation) or {} (a batch), got shape {shape:?}",
            rank + 1
        )))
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

    /// The greedy policy of a trained checkpoint: a `.safetensors` file or a run folder (its
    /// kept parameters: `best.safetensors` when the run kept a best validation, else
    /// `checkpoint.safetensors`). With `env`, also checks that the network fits that
    /// environment's observation and actions. A missing path raises `FileNotFoundError`, a
    /// corrupt file or a mismatch `shopfloor.CheckpointError` (a `ValueError`).
    #[staticmethod]
    #[pyo3(signature = (path, env=None))]
    fn checkpoint(py: Python<'_>, path: PathBuf, env: Option<PyRef<'_, PyEnv>>) -> PyResult<Self> {
        let loaded = py
            .detach(|| no_panic("loading a checkpoint", || CheckpointPolicy::load(&path)))?
            .map_err(|e| checkpoint_error(&e))?;
        let policy = Self::from_checkpoint(loaded);
        if let Some(env) = env {
            policy.check(&env.env)?;
        }
        Ok(policy)
    }

    /// The policy a spec names, read as experiment arms and `shopfloor run --policy` read it:
    /// `scripted`, `goal` (straight at the due gate), `orca` (the scripted route with ORCA
    /// avoidance of people, ground truth),
    /// `orca:perceived` (the same avoiding the people the lidar tracks; with `env`, checks that
    /// it has a lidar), `dwa` and `dwa:perceived` (the route with a dynamic-window planner),
    /// `social_force` and `social_force:perceived` (the route driven by social forces),
    /// `random` or `checkpoint:PATH` (then as [`Self::checkpoint`]). An
    /// unknown spec raises `ValueError`.
    #[staticmethod]
    #[pyo3(signature = (spec, env=None))]
    fn from_spec(py: Python<'_>, spec: &str, env: Option<PyRef<'_, PyEnv>>) -> PyResult<Self> {
        match spec.parse::<PolicySpec>() {
            Ok(PolicySpec::Scripted) => Ok(Self::scripted()),
            Ok(PolicySpec::Goal) => Ok(Self::new(Box::new(GoalSeekingPolicy::default()))),
            Ok(PolicySpec::Orca) => Ok(Self::new(Box::new(OrcaPolicy::default()))),
            Ok(PolicySpec::OrcaPerceived) => {
                if let Some(env) = env {
                    shopfloor_eval::policies::check_tracker(&env.env)
                        .map_err(|e| PyValueError::new_err(e.to_string()))?;
                }
                Ok(Self::new(Box::new(OrcaPolicy::default().perceived())))
            }
            Ok(PolicySpec::Dwa) => Ok(Self::new(Box::new(DwaPolicy::default()))),
            Ok(PolicySpec::DwaPerceived) => {
                if let Some(env) = env {
                    shopfloor_eval::policies::check_tracker(&env.env)
                        .map_err(|e| PyValueError::new_err(e.to_string()))?;
                }
                Ok(Self::new(Box::new(DwaPolicy::default().perceived())))
            }
            Ok(PolicySpec::SocialForce) => Ok(Self::new(Box::new(SocialForcePolicy::default()))),
            Ok(PolicySpec::SocialForcePerceived) => {
                if let Some(env) = env {
                    shopfloor_eval::policies::check_tracker(&env.env)
                        .map_err(|e| PyValueError::new_err(e.to_string()))?;
                }
                Ok(Self::new(Box::new(
                    SocialForcePolicy::default().perceived(),
                )))
            }
            Ok(PolicySpec::Random) => Ok(Self::random()),
            Ok(PolicySpec::Checkpoint(path)) => Self::checkpoint(py, path.into(), env),
            Err(e) => Err(PyValueError::new_err(e.to_string())),
        }
    }

    /// The checkpoint file behind a checkpoint policy (`None` for the others).
    #[getter]
    fn path(&self) -> Option<PathBuf> {
        self.checkpoint.as_ref().map(|t| t.path.clone())
    }

    /// A checkpoint policy's metadata (network, observation, scenario, progress) as a dict;
    /// `None` for the others.
    #[getter]
    fn checkpoint_meta<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.checkpoint
            .as_ref()
            .map(|t| json_to_py(py, &t.meta))
            .transpose()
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
        self.check(&env.env)?;
        self.with(|p| p.reset(&PolicyContext::from_env(&env.env)))
    }

    /// The action for `env`'s current observation.
    fn act(&self, py: Python<'_>, env: PyRef<'_, PyEnv>) -> PyResult<usize> {
        if env.env.is_done() {
            return Err(PyRuntimeError::new_err(
                "no episode is running: call env.reset(seed) first",
            ));
        }
        self.check(&env.env)?;
        let e = &env.env;
        py.detach(|| {
            no_panic("act", || {
                self.with(|p| p.act(e.observation(), &PolicyContext::from_env(e)))
            })
        })?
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
        self.check(&env.env)?;
        let e = &mut env.env;
        let result = py
            .detach(|| {
                no_panic("run_episode", || {
                    self.with(|p| run_episode(e, p, seed, episode, trajectory, &mut ()))
                })
            })??
            .map_err(|err| PyRuntimeError::new_err(err.to_string()))?;
        episode_dict(py, &result)
    }

    /// A checkpoint policy's Q-values for an observation: `vector` float32 `(V,)` and `image`
    /// float32 `(C, H, W)` in `[0, 1]` (`None` when the network has no image), or batches of
    /// them with a leading batch axis, giving `(A,)` or `(B, A)` float32. The image is quantised
    /// to 8 bits as in acting and training; the greedy action is the first largest value.
    /// `ValueError` for the scripted and random policies and for inputs of the wrong size.
    #[pyo3(signature = (vector, image=None))]
    fn q_values<'py>(
        &self,
        py: Python<'py>,
        vector: PyReadonlyArrayDyn<'py, f32>,
        image: Option<PyReadonlyArrayDyn<'py, f32>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let Some(t) = &self.checkpoint else {
            return Err(PyValueError::new_err(format!(
                "the {} policy has no Q-values (only checkpoint policies do)",
                self.name
            )));
        };
        let (vectors, b, batched) = batch_rows(&vector, "vector", 1)?;
        let images = image
            .as_ref()
            .map(|i| batch_rows(i, "image", 3))
            .transpose()?;
        let vlen = vectors.len() / b.max(1);
        let vector_rows: Vec<&[f32]> = vectors.chunks(vlen.max(1)).take(b).collect();
        let image_rows: Vec<&[f32]> = match &images {
            Some((data, ib, _)) if *ib == b => data.chunks(data.len() / b.max(1)).collect(),
            Some((_, ib, _)) => {
                return Err(PyValueError::new_err(format!(
                    "{ib} images for {b} vectors"
                )));
            }
            None => Vec::new(),
        };
        let q = py
            .detach(|| {
                no_panic("q_values", || {
                    t.policy.q_values_batch(&image_rows, &vector_rows)
                })
            })?
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let actions = q.first().map_or(0, |r| r.len());
        let flat: Vec<f32> = q.into_iter().flatten().collect();
        let array = PyArray1::from_vec(py, flat);
        if batched {
            Ok(array.reshape([b, actions])?.into_any())
        } else {
            Ok(array.into_any())
        }
    }

    fn __repr__(&self) -> String {
        format!("<shopfloor Policy {}>", self.name)
    }
}
