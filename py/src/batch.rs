//! The batched `act` shared by the policy bindings (LQR, cyclic gait, SOCP tracker): a C-contiguous
//! (n × obs_dim) float32 observation array in, a new (n × action_dim) float32 action array out, the
//! policy run on the two slices with the GIL released so other Python threads go on meanwhile.

use numpy::ndarray::Dimension;
use numpy::PyUntypedArrayMethods;
use numpy::{Element, PyArray2, PyArrayMethods, PyReadonlyArray, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// The elements of `array` as one slice; `name` is the Python argument an error names.
pub fn contiguous<'a, T: Element, D: Dimension>(
    array: &'a PyReadonlyArray<'_, T, D>,
    name: &str,
) -> PyResult<&'a [T]> {
    array
        .as_slice()
        .map_err(|_| PyValueError::new_err(format!("{name} must be a C-contiguous array")))
}

/// `act(observations, actions)` on the rows of `obs` into a new `[rows, action_dim]` array; its
/// error becomes a `ValueError`.
pub fn act_rows<'py, E, F>(
    py: Python<'py>,
    obs: &PyReadonlyArray2<'py, f32>,
    action_dim: usize,
    act: F,
) -> PyResult<Bound<'py, PyArray2<f32>>>
where
    E: std::fmt::Display + Send,
    F: FnOnce(&[f32], &mut [f32]) -> Result<(), E> + Send,
{
    let rows = obs.shape()[0];
    let obs = contiguous(obs, "obs")?;
    let out = PyArray2::<f32>::zeros(py, [rows, action_dim], false);
    {
        let mut rw = out.readwrite();
        let actions = rw.as_slice_mut().expect("a new array is contiguous");
        py.detach(|| act(obs, actions))
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
    }
    Ok(out)
}
