//! `shopfloor._native.evaluate`: an experiment file run by `shopfloor_eval` with the standard
//! plugins and the built-in policies (what `shopfloor eval` does), the GIL released, returning
//! the summary as a dict equal to the `summary.json` it writes.

use std::path::PathBuf;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use shopfloor_eval::{BuiltinPolicies, RunOptions};

use crate::convert::json_to_py;
use crate::errors::{eval_error, no_panic};

/// Runs every arm x seed episode of `experiment` on `jobs` threads into the results folder
/// `out` (`episodes.csv`, `summary.json`, `summary.md`, `failures.csv`, and the PNGs with
/// `plots`); with `resume`, continues the results already there. Returns the summary.
#[pyfunction]
#[pyo3(signature = (experiment, out, jobs, resume=false, plots=false))]
pub fn evaluate<'py>(
    py: Python<'py>,
    experiment: PathBuf,
    out: PathBuf,
    jobs: usize,
    resume: bool,
    plots: bool,
) -> PyResult<Bound<'py, PyAny>> {
    if jobs == 0 {
        return Err(PyValueError::new_err("jobs must be at least 1"));
    }
    let summary = py.detach(|| {
        no_panic("evaluate", || {
            let plugins = shopfloor::standard_plugins();
            let prepared =
                shopfloor_eval::load_experiment(&experiment, &plugins, &BuiltinPolicies)?;
            let options = RunOptions {
                jobs,
                out,
                resume,
                shard: None,
                plots,
                progress: false,
            };
            shopfloor_eval::run(&prepared, &plugins, &options)
                .map(|report| serde_json::to_value(&report.summary).expect("summaries serialise"))
        })
    })?;
    json_to_py(py, &summary.map_err(|e| eval_error(&e))?)
}
