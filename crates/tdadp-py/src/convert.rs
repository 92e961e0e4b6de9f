//! Conversions between Python values and the library's TOML and JSON values, and errors.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use tdadp::error::ConfigError;
use toml::Value;

pyo3::create_exception!(
    tdadp,
    ScenarioError,
    PyValueError,
    "A scenario, an override or an argument that cannot be used; `.key` is the dotted key it is about (None when the message names none)."
);

/// A library configuration error as a Python `ScenarioError` with `.key`.
pub fn scenario_error(e: ConfigError) -> PyErr {
    if e == ConfigError::Interrupted {
        return pyo3::exceptions::PyKeyboardInterrupt::new_err(e.to_string());
    }
    let key = e.key().map(str::to_string);
    let err = ScenarioError::new_err(e.to_string());
    Python::attach(|py| {
        // Setting an attribute on a fresh exception cannot fail but for memory.
        let _ = err.value(py).setattr("key", key);
    });
    err
}

/// A `ScenarioError` about `key`.
pub fn error_for(key: &str, message: impl Into<String>) -> PyErr {
    scenario_error(ConfigError::invalid(key, message.into(), "see the message"))
}

/// A `seed=` argument: None, or an int in 0 ..= 2^63 − 1 (the seeds a scenario may have);
/// anything else is a `ScenarioError` about `seed` (not an `OverflowError` or `TypeError`).
pub fn seed_arg(v: Option<&Bound<'_, PyAny>>) -> PyResult<Option<u64>> {
    let Some(v) = v.filter(|v| !v.is_none()) else {
        return Ok(None);
    };
    match v.extract::<i64>() {
        Ok(s) if s >= 0 && !v.is_instance_of::<PyBool>() => Ok(Some(s as u64)),
        _ => Err(error_for("seed", "an int in 0 ..= 2^63 − 1, or None")),
    }
}

/// A Python value (dict, list, tuple, bool, int, float, str) as TOML. Nesting deeper than
/// [`tdadp::budget::MAX_NESTING`] — a self-referencing dict or list is infinitely deep — is
/// refused before the converter's own recursion could exhaust the stack.
pub fn to_toml(v: &Bound<'_, PyAny>, path: &str) -> PyResult<Value> {
    to_toml_at(v, path, 0)
}

fn to_toml_at(v: &Bound<'_, PyAny>, path: &str, depth: usize) -> PyResult<Value> {
    if depth > tdadp::budget::MAX_NESTING {
        return Err(error_for(
            if path.is_empty() { "scenario" } else { path },
            format!(
                "nested more than {} levels deep (or a dict or list that contains itself)",
                tdadp::budget::MAX_NESTING
            ),
        ));
    }
    let depth = depth + 1;
    if v.is_instance_of::<PyBool>() {
        return Ok(Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        return v
            .extract::<i64>()
            .map(Value::Integer)
            .map_err(|_| error_for(path, "an integer in −2^63 ..= 2^63 − 1"));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(Value::Float(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(Value::String(v.extract()?));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, item) in d.iter() {
            let k: String = k
                .extract()
                .map_err(|_| error_for(path, "a dict with string keys"))?;
            let sub = if path.is_empty() {
                k.clone()
            } else {
                format!("{path}.{k}")
            };
            t.insert(k, to_toml_at(&item, &sub, depth)?);
        }
        return Ok(Value::Table(t));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let items: Vec<Bound<'_, PyAny>> = v.extract()?;
        let items = items
            .iter()
            .enumerate()
            .map(|(i, x)| to_toml_at(x, &format!("{path}[{i}]"), depth))
            .collect::<PyResult<Vec<_>>>()?;
        return Ok(Value::Array(items));
    }
    // A numpy array or scalar: its Python equivalent.
    if v.hasattr("tolist")? {
        return to_toml_at(&v.call_method0("tolist")?, path, depth);
    }
    if let Ok(f) = v.extract::<f64>() {
        return Ok(Value::Float(f));
    }
    Err(error_for(
        path,
        format!(
            "a value of type {} (allowed: bool, int, float, str, list, dict)",
            v.get_type().name()?
        ),
    ))
}

/// TOML as a Python value.
pub fn toml_to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        Value::Float(f) => f.into_pyobject(py)?.into_any(),
        Value::Boolean(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Datetime(d) => d.to_string().into_pyobject(py)?.into_any(),
        Value::Array(a) => {
            let items = a
                .iter()
                .map(|x| toml_to_py(py, x))
                .collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any()
        }
        Value::Table(t) => {
            let d = PyDict::new(py);
            for (k, x) in t {
                d.set_item(k, toml_to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// JSON as a Python value.
pub fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value as J;
    Ok(match v {
        J::Null => py.None().into_bound(py),
        J::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        J::Number(n) => match (n.as_i64(), n.as_f64()) {
            (Some(i), _) => i.into_pyobject(py)?.into_any(),
            (None, Some(f)) => f.into_pyobject(py)?.into_any(),
            _ => n.to_string().into_pyobject(py)?.into_any(),
        },
        J::String(s) => s.into_pyobject(py)?.into_any(),
        J::Array(a) => {
            let items = a
                .iter()
                .map(|x| json_to_py(py, x))
                .collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any()
        }
        J::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// `{key: value}` overrides from Python as the library takes them.
pub fn overrides(d: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<(String, Value)>> {
    let Some(d) = d else {
        return Ok(Vec::new());
    };
    d.iter()
        .map(|(k, v)| {
            let k: String = k
                .extract()
                .map_err(|_| error_for("overrides", "a dict with dotted string keys"))?;
            let value = to_toml(&v, &k)?;
            Ok((k, value))
        })
        .collect()
}
