//! Building worlds for Python: a scenario by path or bundled name, with overrides applied and
//! validated, into an [`Env`] of the standard plugins (what `shopfloor run` builds).

use pyo3::PyErr;
use pyo3::exceptions::PyValueError;
use shopfloor_core::Env;
use shopfloor_core::scenario::{SafetyMode, Scenario};

use crate::errors::{override_error, scenario_error};
use shopfloor_core::scenario::overrides::apply_json_overrides;

/// Loads `name_or_path` and applies `overrides` (JSON text of a mapping), if any; a detector
/// file that exists is pinned to its digest, so `scenario_hash` follows its bytes, not its path
/// (a missing one is reported when the environment is built).
pub fn load_scenario(name_or_path: &str, overrides: Option<&str>) -> Result<Scenario, PyErr> {
    let base = Scenario::resolve(name_or_path).map_err(|e| scenario_error(&e))?;
    let mut scenario = match overrides {
        None => base,
        Some(text) => {
            let value: serde_json::Value = serde_json::from_str(text)
                .map_err(|e| PyValueError::new_err(format!("overrides are not valid JSON: {e}")))?;
            apply_json_overrides(&base, &value, name_or_path).map_err(|e| override_error(&e))?
        }
    };
    if let SafetyMode::Detector(p) = &scenario.safety.mode {
        let file = std::path::PathBuf::from(p);
        if file.is_file() {
            scenario
                .safety
                .pin_detector(&file)
                .map_err(|e| PyValueError::new_err(format!("{name_or_path}: safety.mode: {e}")))?;
        }
    }
    Ok(scenario)
}

/// Gives `scenario` the observation section the checkpoint at `path` was trained with, when
/// the scenario sets none of its own (what `shopfloor run --policy checkpoint:PATH` does); a
/// checkpoint that cannot be read is a `ValueError` naming it.
pub fn adopt_observation(scenario: &mut Scenario, path: &str) -> Result<bool, PyErr> {
    let policy = shopfloor_learn::CheckpointPolicy::load(path)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(policy.meta().observation.adopt_into(scenario))
}

/// [`load_scenario`], then the observation section of the checkpoint at `observation_from`
/// when given ([`adopt_observation`]).
pub fn load_scenario_for(
    name_or_path: &str,
    overrides: Option<&str>,
    observation_from: Option<&str>,
) -> Result<Scenario, PyErr> {
    let mut scenario = load_scenario(name_or_path, overrides)?;
    if let Some(path) = observation_from {
        adopt_observation(&mut scenario, path)?;
    }
    Ok(scenario)
}

/// Builds the standard-plugin environment of a scenario; `origin` names it in errors.
pub fn build_scenario(scenario: Scenario, origin: &str) -> Result<Env, PyErr> {
    shopfloor::standard_plugins()
        .build(scenario)
        .map_err(|e| PyValueError::new_err(format!("{origin}: {e}")))
}

/// Loads, patches and builds in one go (no Python objects: callers run it with the GIL
/// released).
pub fn build_env(name_or_path: &str, overrides: Option<&str>) -> Result<Env, PyErr> {
    build_scenario(load_scenario(name_or_path, overrides)?, name_or_path)
}
