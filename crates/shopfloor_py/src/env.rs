//! `shopfloor._native.Env`: one Rust [`Env`] behind the Python `ShopfloorEnv`. `reset` and
//! `step` release the GIL while the world steps and return NumPy arrays copied once out of the
//! Env's observation buffers.

use numpy::PyArrayMethods;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use shopfloor_core::Env;

use crate::convert::{image_shape, info_dict, observation_dict, space_to_py};
use crate::errors::{env_error, invalid_action, no_panic};
use crate::world::{build_env, build_scenario, load_scenario_for};

/// One shopfloor environment (the native half of `shopfloor.ShopfloorEnv`).
#[pyclass(name = "Env", module = "shopfloor._native")]
pub struct PyEnv {
    pub(crate) env: Env,
    image_shape: Option<[usize; 3]>,
    origin: String,
}

impl PyEnv {
    /// Wraps a built environment; `origin` names its scenario in reprs.
    pub fn from_env(env: Env, origin: String) -> Self {
        let image_shape = image_shape(env.observation_space());
        Self {
            env,
            image_shape,
            origin,
        }
    }
}

/// Checks a Python action against `Discrete(n)` (negative numbers included).
pub fn checked_action(action: i64, n: usize) -> PyResult<usize> {
    usize::try_from(action)
        .ok()
        .filter(|&a| a < n)
        .ok_or_else(|| invalid_action(action, n))
}

#[pymethods]
impl PyEnv {
    /// Builds the environment of `scenario` (a file path or a bundled name) with the standard
    /// plugins, after applying `overrides` (JSON text of a mapping of field path to value) and,
    /// with `observation_from` (a checkpoint path), the observation section that checkpoint was
    /// trained with when the scenario sets none of its own.
    #[new]
    #[pyo3(signature = (scenario, overrides=None, observation_from=None))]
    fn new(
        py: Python<'_>,
        scenario: &str,
        overrides: Option<&str>,
        observation_from: Option<&str>,
    ) -> PyResult<Self> {
        let env = py.detach(|| {
            build_scenario(
                load_scenario_for(scenario, overrides, observation_from)?,
                scenario,
            )
        })?;
        Ok(Self::from_env(env, scenario.to_string()))
    }

    /// Starts an episode and returns `(observation, info)`. With `seed`, episode `episode`
    /// (default 0) of that seed; without, `episode` of the current seed, or else the next
    /// episode of the current seed (the scenario's seed before any was given). An episode that
    /// cannot be set up (people that do not fit on the floor) raises `ValueError`.
    #[pyo3(signature = (seed=None, episode=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
        episode: Option<u64>,
    ) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
        let env = &mut self.env;
        py.detach(|| {
            no_panic("reset", || match (seed, episode) {
                (s, Some(e)) => {
                    let s = s.unwrap_or_else(|| env.episode_id().0);
                    env.try_reset_episode(s, e).map(|_| ())
                }
                (s, None) => env.try_reset(s).map(|_| ()),
            })
        })?
        .map_err(|e| env_error(&e))?;
        self.current(py)
    }

    /// Advances one control step; returns `(observation, reward, terminated, truncated, info)`.
    /// An action outside the space raises `ValueError`; stepping before `reset` or after the
    /// episode ended raises `RuntimeError`.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: i64,
    ) -> PyResult<(Bound<'py, PyDict>, f64, bool, bool, Bound<'py, PyDict>)> {
        let n = self.env.scenario().num_actions();
        let action = checked_action(action, n)?;
        let env = &mut self.env;
        let (reward, terminated, truncated) = py
            .detach(|| {
                no_panic("step", || {
                    env.step(action)
                        .map(|s| (s.reward, s.terminated, s.truncated))
                })
            })?
            .map_err(|e| env_error(&e))?;
        let (obs, info) = self.current(py)?;
        Ok((obs, reward, terminated, truncated, info))
    }

    /// The current `(observation, info)`.
    fn current<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
        Ok((
            observation_dict(py, self.env.observation(), self.image_shape)?,
            info_dict(py, self.env.info(), self.env.episode_id())?,
        ))
    }

    /// The observation space as plain data (see `shopfloor._spaces`).
    #[getter]
    fn observation_space<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        space_to_py(py, self.env.observation_space())
    }

    /// The action space as plain data.
    #[getter]
    fn action_space<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        space_to_py(py, self.env.action_space())
    }

    /// Number of discrete actions.
    #[getter]
    fn n_actions(&self) -> usize {
        self.env.scenario().num_actions()
    }

    /// The action table as `(name, v, w)` tuples.
    #[getter]
    fn actions(&self) -> Vec<(String, f64, f64)> {
        self.env
            .scenario()
            .actions
            .iter()
            .map(|a| (a.name.clone(), a.v, a.w))
            .collect()
    }

    /// Name of each element of the observation vector (`heading.sin`, `gate_range.distance`, ...).
    #[getter]
    fn vector_names(&self) -> Vec<String> {
        self.env
            .world()
            .resource::<shopfloor_core::ObservationLayout>()
            .vector_names
            .clone()
    }

    /// The scenario's name.
    #[getter]
    fn scenario_name(&self) -> String {
        self.env.scenario().name.clone()
    }

    /// The scenario (after overrides) as RON, every default written out.
    #[getter]
    fn scenario_ron(&self) -> String {
        self.env.scenario().to_ron()
    }

    /// The scenario's content hash.
    #[getter]
    fn scenario_hash(&self) -> String {
        self.env.scenario().content_hash()
    }

    /// Episode limit in control steps.
    #[getter]
    fn max_steps(&self) -> u32 {
        self.env.episode_limit()
    }

    /// Seconds per control step.
    #[getter]
    fn control_period(&self) -> f64 {
        self.env.scenario().timing.control_period
    }

    /// The plugins the world was built from.
    #[getter]
    fn plugins(&self) -> Vec<String> {
        self.env.plugins().to_vec()
    }

    /// `(seed, episode)` of the current episode.
    #[getter]
    fn episode_id(&self) -> (u64, u64) {
        self.env.episode_id()
    }

    /// Whether the current episode has ended (or none has started).
    #[getter]
    fn done(&self) -> bool {
        self.env.is_done()
    }

    /// The current frame as a `(height, width, 3)` `uint8` array: `view="top"` draws the floor
    /// from above, `view="camera"` the robot camera's colour frame scaled by the largest whole
    /// factor that fits. Reads the world only.
    #[pyo3(signature = (width=480, height=480, view="top"))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        width: u32,
        height: u32,
        view: &str,
    ) -> PyResult<Bound<'py, numpy::PyArray3<u8>>> {
        crate::render::render_numpy(py, &self.env, width, height, view)
    }

    /// Ground truth about the robot: `x`, `y`, `theta`, `v`, `w`, `next_gate`.
    fn truth<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let t = self.env.truth();
        let d = PyDict::new(py);
        d.set_item("x", t.pose.x)?;
        d.set_item("y", t.pose.y)?;
        d.set_item("theta", t.pose.theta)?;
        d.set_item("v", t.velocity.0)?;
        d.set_item("w", t.velocity.1)?;
        d.set_item("next_gate", t.next_gate)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "<shopfloor Env scenario={:?} ({}) actions={}>",
            self.origin,
            self.env.scenario().name,
            self.env.scenario().num_actions()
        )
    }
}

/// Runs `actions` from `reset(seed)` entirely in Rust (no Python between steps), stopping at
/// the episode's end, and returns the trajectory: `vectors` (`[T+1, d]`), `images`
/// (`[T+1, ...]` when observed), `rewards`, `terminated`, `truncated` and `outcome`. The
/// reference the Python Env's trajectory is compared against.
#[pyfunction]
#[pyo3(signature = (scenario, seed, actions, overrides=None))]
pub fn rollout<'py>(
    py: Python<'py>,
    scenario: &str,
    seed: u64,
    actions: Vec<i64>,
    overrides: Option<&str>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut env = py.detach(|| build_env(scenario, overrides))?;
    let n = env.scenario().num_actions();
    let actions: Vec<usize> = actions
        .iter()
        .map(|&a| checked_action(a, n))
        .collect::<PyResult<_>>()?;
    let shape = image_shape(env.observation_space());
    struct Trace {
        images: Vec<f32>,
        vectors: Vec<f32>,
        rewards: Vec<f64>,
        terminated: Vec<bool>,
        truncated: Vec<bool>,
    }
    let trace = py
        .detach(|| {
            no_panic("rollout", || -> Result<Trace, shopfloor_core::EnvError> {
                let (obs, _) = env.reset(Some(seed));
                let mut t = Trace {
                    images: obs.image.clone(),
                    vectors: obs.vector.clone(),
                    rewards: Vec::new(),
                    terminated: Vec::new(),
                    truncated: Vec::new(),
                };
                for &a in &actions {
                    let s = env.step(a)?;
                    t.images.extend_from_slice(&s.observation.image);
                    t.vectors.extend_from_slice(&s.observation.vector);
                    t.rewards.push(s.reward);
                    t.terminated.push(s.terminated);
                    t.truncated.push(s.truncated);
                    if s.terminated || s.truncated {
                        break;
                    }
                }
                Ok(t)
            })
        })?
        .map_err(|e| env_error(&e))?;
    let frames = trace.rewards.len() + 1;
    let d = PyDict::new(py);
    let vlen = trace.vectors.len() / frames;
    d.set_item(
        "vectors",
        numpy::PyArray1::from_vec(py, trace.vectors).reshape([frames, vlen])?,
    )?;
    if let Some([c, h, w]) = shape {
        d.set_item(
            "images",
            numpy::PyArray1::from_vec(py, trace.images).reshape([frames, c, h, w])?,
        )?;
    }
    d.set_item("rewards", numpy::PyArray1::from_vec(py, trace.rewards))?;
    d.set_item(
        "terminated",
        numpy::PyArray1::from_vec(py, trace.terminated),
    )?;
    d.set_item("truncated", numpy::PyArray1::from_vec(py, trace.truncated))?;
    d.set_item("outcome", env.info().outcome.map(|o| o.label()))?;
    Ok(d)
}

/// Times `steps` Rust `Env::step` calls with seeded uniform actions, resetting at episode ends,
/// all inside Rust; returns seconds per step. The baseline for the Python overhead figure.
#[pyfunction]
#[pyo3(signature = (scenario, steps, seed=0, overrides=None))]
pub fn time_rust_steps(
    py: Python<'_>,
    scenario: &str,
    steps: usize,
    seed: u64,
    overrides: Option<&str>,
) -> PyResult<f64> {
    if steps == 0 {
        return Err(PyValueError::new_err("steps must be at least 1"));
    }
    let mut env = py.detach(|| build_env(scenario, overrides))?;
    py.detach(|| {
        no_panic("time_rust_steps", || {
            let n = env.scenario().num_actions();
            let mut rng = shopfloor_core::rng::derive_rng(seed, 0, "python.bench.actions");
            env.reset(Some(seed));
            let start = std::time::Instant::now();
            for _ in 0..steps {
                let a = rand_action(&mut rng, n);
                let s = env
                    .step(a)
                    .expect("actions are in range and episodes reset");
                if s.terminated || s.truncated {
                    env.reset(None);
                }
            }
            start.elapsed().as_secs_f64() / steps as f64
        })
    })
}

/// A uniform action index from `rng` (the bench's action stream).
pub fn rand_action(rng: &mut shopfloor_core::rng::SimRng, n: usize) -> usize {
    use rand::RngExt;
    rng.random_range(0..n)
}
