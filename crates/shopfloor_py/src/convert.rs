//! Rust values as Python objects: observations as NumPy arrays (one copy out of the Env's
//! buffers), `Info` as a dict, spaces as plain dicts the Python layer turns into
//! `gymnasium.spaces`, and JSON values (collisions, summaries) as Python objects.

use numpy::{PyArray1, PyArray3, PyArrayMethods};
use pyo3::exceptions::PyRuntimeError;
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use shopfloor_core::spaces::Space;
use shopfloor_core::{Info, Observation};

/// The observation as a dict of NumPy arrays: `vector` (float32, 1-D) and, when the space has
/// one, `image` (float32, `[frames, height, width]`).
pub fn observation_dict<'py>(
    py: Python<'py>,
    obs: &Observation,
    image_shape: Option<[usize; 3]>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    if let Some(shape) = image_shape {
        // SAFETY: the array is new and not yet shared; every element is written before it is.
        let image = unsafe { PyArray3::<f32>::new(py, shape, false) };
        let out = unsafe { image.as_slice_mut() }.expect("new arrays are contiguous");
        if out.len() != obs.image.len() {
            return Err(PyRuntimeError::new_err(format!(
                "the observation image has {} values, the space {}",
                obs.image.len(),
                out.len()
            )));
        }
        out.copy_from_slice(&obs.image);
        d.set_item(intern!(py, "image"), image)?;
    }
    d.set_item(intern!(py, "vector"), PyArray1::from_slice(py, &obs.vector))?;
    Ok(d)
}

/// `Info` as a dict: `step`, `time`, `outcome` (label such as `success`, `collision_wall`,
/// `timeout`; `None` while running), `is_success` (once ended), `gates_passed`, `gates_total`,
/// `path_length`, `episode_reward`, `collision` (a dict, only after one), `metrics`, and the
/// episode's
/// `episode_seed` and `episode_index` (not `episode`: Gymnasium's and SB3's episode statistics
/// use that key).
pub fn info_dict<'py>(
    py: Python<'py>,
    info: &Info,
    id: (u64, u64),
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item(intern!(py, "step"), info.step)?;
    d.set_item(intern!(py, "time"), info.time)?;
    d.set_item(intern!(py, "outcome"), info.outcome.map(|o| o.label()))?;
    if let Some(o) = info.outcome {
        d.set_item(
            intern!(py, "is_success"),
            o == shopfloor_core::mission::Outcome::Success,
        )?;
    }
    d.set_item(intern!(py, "gates_passed"), info.gates_passed)?;
    d.set_item(intern!(py, "gates_total"), info.gates_total)?;
    d.set_item(intern!(py, "path_length"), info.path_length)?;
    d.set_item(intern!(py, "episode_reward"), info.episode_reward)?;
    // Present only once there was one: a key that is `None` in one step and a dict in another
    // breaks the info batching of Gymnasium's vector envs.
    if let Some(c) = &info.collision {
        d.set_item(
            intern!(py, "collision"),
            json_to_py(py, &serde_json::to_value(c).expect("collisions serialise"))?,
        )?;
    }
    let metrics = PyDict::new(py);
    for (k, v) in &info.metrics {
        metrics.set_item(k, v)?;
    }
    d.set_item(intern!(py, "metrics"), metrics)?;
    d.set_item(intern!(py, "episode_seed"), id.0)?;
    d.set_item(intern!(py, "episode_index"), id.1)?;
    Ok(d)
}

/// A space as plain data: `{"type": "discrete", "n": n}`,
/// `{"type": "box", "low": array, "high": array, "shape": tuple}` or
/// `{"type": "dict", "spaces": [(name, space), ...]}`.
pub fn space_to_py<'py>(py: Python<'py>, space: &Space) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    match space {
        Space::Discrete { n } => {
            d.set_item("type", "discrete")?;
            d.set_item("n", n)?;
        }
        Space::Box { low, high, shape } => {
            d.set_item("type", "box")?;
            d.set_item("low", PyArray1::from_slice(py, low).reshape(shape.clone())?)?;
            d.set_item(
                "high",
                PyArray1::from_slice(py, high).reshape(shape.clone())?,
            )?;
            d.set_item("shape", pyo3::types::PyTuple::new(py, shape)?)?;
        }
        Space::Dict(items) => {
            d.set_item("type", "dict")?;
            let list = PyList::empty(py);
            for (k, s) in items {
                list.append((k, space_to_py(py, s)?))?;
            }
            d.set_item("spaces", list)?;
        }
    }
    Ok(d)
}

/// The image shape of an observation space, if it has an image.
pub fn image_shape(space: &Space) -> Option<[usize; 3]> {
    match space.get("image") {
        Some(Space::Box { shape, .. }) if shape.len() == 3 => Some([shape[0], shape[1], shape[2]]),
        _ => None,
    }
}

/// A JSON value as the matching Python object (dict, list, str, int, float, bool, None).
pub fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.into_pyobject(py)?.into_any()
            } else if let Some(u) = n.as_u64() {
                u.into_pyobject(py)?.into_any()
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any()
            }
        }
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(a) => {
            let list = PyList::empty(py);
            for x in a {
                list.append(json_to_py(py, x)?)?;
            }
            list.into_any()
        }
        Value::Object(m) => {
            let d = PyDict::new(py);
            for (k, x) in m {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}
