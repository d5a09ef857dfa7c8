//! The batched `act` shared by the policy bindings (LQR, cyclic gait, SOCP tracker; the full-body
//! policies through `F64Rows`): a C-contiguous
//! (n × obs_dim) float32 observation array in, a new (n × action_dim) float32 action array out, the
//! policy run on the two slices with the GIL released so other Python threads go on meanwhile.

use numpy::ndarray::Dimension;
use numpy::PyUntypedArrayMethods;
use numpy::{
    Element, PyArray2, PyArrayMethods, PyReadonlyArray, PyReadonlyArray1, PyReadonlyArray2,
};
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

/// The f64 buffers of the full-body policies (balance, static walk), kept between calls so a batched
/// `act` allocates only its output array.
#[derive(Default)]
pub struct F64Rows {
    obs: Vec<f64>,
    actions: Vec<f64>,
}

impl F64Rows {
    /// `act(observations, episode_start, actions)` in f64 on `obs`, which must be `[rows, obs_dim]`,
    /// into a new `[rows, action_dim]` float32 array; its error becomes a `ValueError`.
    pub fn act<'py, E, F>(
        &mut self,
        py: Python<'py>,
        obs: &PyReadonlyArray2<'py, f32>,
        episode_start: &PyReadonlyArray1<'py, bool>,
        [rows, obs_dim, action_dim]: [usize; 3],
        act: F,
    ) -> PyResult<Bound<'py, PyArray2<f32>>>
    where
        E: std::fmt::Display + Send,
        F: FnOnce(&[f64], &[bool], &mut [f64]) -> Result<(), E> + Send,
    {
        if obs.shape() != [rows, obs_dim] {
            return Err(PyValueError::new_err(format!(
                "obs must have shape ({rows}, {obs_dim}), got {:?}",
                obs.shape()
            )));
        }
        let start = contiguous(episode_start, "episode_start")?;
        self.obs.clear();
        self.obs
            .extend(contiguous(obs, "obs")?.iter().map(|&x| f64::from(x)));
        self.actions.resize(rows * action_dim, 0.0);
        let (o, a) = (&self.obs, &mut self.actions);
        py.detach(|| act(o, start, a))
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let out = PyArray2::<f32>::zeros(py, [rows, action_dim], false);
        {
            let mut rw = out.readwrite();
            let dst = rw.as_slice_mut().expect("a new array is contiguous");
            for (d, s) in dst.iter_mut().zip(&self.actions) {
                *d = *s as f32;
            }
        }
        Ok(out)
    }
}
