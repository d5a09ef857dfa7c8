//! Conversions shared by the bindings: kwargs into env configuration values, errors into exceptions.

use env_core::env::{ConfigValue, EnvError};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyString};

pub fn env_error(e: EnvError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Python kwargs → `(name, value)` pairs; bool is tested before int because bool subclasses int.
pub fn kwargs_to_config(
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<Vec<(String, ConfigValue)>> {
    let mut out = Vec::new();
    let Some(kwargs) = kwargs else { return Ok(out) };
    for (k, v) in kwargs.iter() {
        let key: String = k.extract()?;
        let value = if v.is_instance_of::<PyBool>() {
            ConfigValue::Bool(v.extract()?)
        } else if v.is_instance_of::<PyInt>() {
            ConfigValue::Int(v.extract()?)
        } else if v.is_instance_of::<PyFloat>() {
            ConfigValue::Float(v.extract()?)
        } else if v.is_instance_of::<PyString>() {
            ConfigValue::Str(v.extract()?)
        } else if let Ok(i) = v.extract::<i64>() {
            ConfigValue::Int(i)
        } else if let Ok(f) = v.extract::<f64>() {
            ConfigValue::Float(f)
        } else {
            let type_name = v.get_type().name()?;
            return Err(PyTypeError::new_err(format!(
                "keyword argument {key:?} must be a number, a bool or a string, got {type_name}"
            )));
        };
        out.push((key, value));
    }
    Ok(out)
}
