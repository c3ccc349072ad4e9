//! Rust errors as Python exceptions, with the Rust message: bad input (a broken scenario, an
//! override, an action outside the space, an unbuildable world) is a `ValueError`, misuse of the
//! episode protocol (step before reset, step after the end) a `RuntimeError`. A panic inside
//! Rust is caught at the boundary and raised as a `RuntimeError`, never unwound into Python.

use std::panic::{AssertUnwindSafe, catch_unwind};

use pyo3::PyErr;
use pyo3::create_exception;
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyRuntimeError, PyValueError};
use shopfloor_core::EnvError;
use shopfloor_core::scenario::ScenarioError as CoreScenarioError;
use shopfloor_eval::EvalError;
use shopfloor_learn::CheckpointError as LearnCheckpointError;

use shopfloor_core::scenario::overrides::OverrideError;

create_exception!(
    _native,
    ScenarioError,
    PyValueError,
    "A scenario (file, bundled name or overrides) could not be loaded; the message names the file, line, column or field."
);

create_exception!(
    _native,
    CheckpointError,
    PyValueError,
    "A checkpoint is corrupt, not a shopfloor checkpoint, or does not fit the environment (observation or actions)."
);

create_exception!(
    _native,
    ExperimentError,
    PyValueError,
    "An experiment file (or its results folder) is wrong; the message names the file, line and column or the field."
);

/// The Python exception for a checkpoint that cannot be used: `FileNotFoundError` when there is
/// none, `OSError` when it cannot be read, `CheckpointError` otherwise.
pub fn checkpoint_error(e: &LearnCheckpointError) -> PyErr {
    match e {
        LearnCheckpointError::Missing { .. } => PyFileNotFoundError::new_err(e.to_string()),
        LearnCheckpointError::Io { .. } => PyOSError::new_err(e.to_string()),
        _ => CheckpointError::new_err(e.to_string()),
    }
}

/// The Python exception for an evaluation that cannot run: `ExperimentError` for bad input (the
/// experiment, its arms, a results folder that does not fit), `OSError` for files that cannot be
/// written, `RuntimeError` for an episode or report that failed.
pub fn eval_error(e: &EvalError) -> PyErr {
    match e {
        _ if e.is_bad_input() => ExperimentError::new_err(e.to_string()),
        EvalError::Io { .. } => PyOSError::new_err(e.to_string()),
        _ => PyRuntimeError::new_err(e.to_string()),
    }
}

/// The Python exception for a scenario that cannot be loaded.
pub fn scenario_error(e: &CoreScenarioError) -> PyErr {
    ScenarioError::new_err(e.to_string())
}

/// The Python exception for overrides that cannot be applied.
pub fn override_error(e: &OverrideError) -> PyErr {
    ScenarioError::new_err(e.to_string())
}

/// The Python exception for an Env error.
pub fn env_error(e: &EnvError) -> PyErr {
    match e {
        EnvError::InvalidAction { .. } | EnvError::Build(_) | EnvError::Reset(_) => {
            PyValueError::new_err(e.to_string())
        }
        EnvError::NotReset | EnvError::EpisodeOver(_) => PyRuntimeError::new_err(e.to_string()),
    }
}

/// The message of an action outside `Discrete(n)`, for actions that are not even a `usize`.
pub fn invalid_action(action: i64, n: usize) -> PyErr {
    PyValueError::new_err(format!(
        "action {action} is outside the action space Discrete({n})"
    ))
}

/// Runs `f`, turning a panic into a message (safe to call without the GIL).
pub fn catch<T>(what: &str, f: impl FnOnce() -> T) -> Result<T, String> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|payload| {
        let msg = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        format!(
            "internal error in {what}: {msg} (the environment must be reset; please report this)"
        )
    })
}

/// Runs `f`, turning a panic into a `RuntimeError` that carries the panic message.
pub fn no_panic<T>(what: &str, f: impl FnOnce() -> T) -> Result<T, PyErr> {
    catch(what, f).map_err(PyRuntimeError::new_err)
}
