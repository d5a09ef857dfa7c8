//! `geta._native.LqrBalancePolicy`: the batched observer-based LQR balance loop.

use crate::batch::{act_rows, contiguous};
use crate::convert::kwargs_to_config;
use baselines::policies::{LqrBalancePolicy, Weights};
use nalgebra::DMatrix;
use numpy::{PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn matrix(a: Option<PyReadonlyArray2<'_, f64>>) -> Option<DMatrix<f64>> {
    a.map(|a| {
        let v = a.as_array();
        DMatrix::from_fn(v.nrows(), v.ncols(), |i, j| v[(i, j)])
    })
}

#[pyclass(name = "LqrBalancePolicy", module = "geta._native")]
pub struct PyLqrBalancePolicy {
    inner: LqrBalancePolicy,
    action_dim: usize,
}

#[pymethods]
impl PyLqrBalancePolicy {
    #[new]
    #[pyo3(signature = (env_id, env_kwargs, num_envs=1, q=None, r=None, q_o=None, r_o=None))]
    fn new(
        env_id: &str,
        env_kwargs: &Bound<'_, PyDict>,
        num_envs: usize,
        q: Option<PyReadonlyArray2<'_, f64>>,
        r: Option<PyReadonlyArray2<'_, f64>>,
        q_o: Option<PyReadonlyArray2<'_, f64>>,
        r_o: Option<PyReadonlyArray2<'_, f64>>,
    ) -> PyResult<Self> {
        let kwargs = kwargs_to_config(Some(env_kwargs))?;
        let weights = Weights {
            q: matrix(q),
            r: matrix(r),
            q_o: matrix(q_o),
            r_o: matrix(r_o),
        };
        let inner =
            LqrBalancePolicy::for_env(env_id, &kwargs, num_envs, &weights).map_err(value_error)?;
        let action_dim = inner.controller(0).input_dim();
        Ok(PyLqrBalancePolicy { inner, action_dim })
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.inner.num_envs()
    }

    /// The LQR gain K (u = −K x̂).
    #[getter]
    fn gain<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_numpy(py, self.inner.controller(0).gain())
    }

    /// The observer gain F (x̂̇ = A x̂ + B u + F (y − C x̂)).
    #[getter]
    fn observer_gain<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_numpy(py, self.inner.controller(0).observer_gain())
    }

    /// Actions (num_envs × action_dim, scaled to [-1, 1]) for a batch of observations.
    fn act<'py>(
        &mut self,
        py: Python<'py>,
        obs: PyReadonlyArray2<'py, f32>,
        episode_start: PyReadonlyArray1<'py, bool>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let start = contiguous(&episode_start, "episode_start")?;
        let inner = &mut self.inner;
        act_rows(py, &obs, self.action_dim, |obs, actions| {
            inner.act(obs, start, actions)
        })
    }
}

fn to_numpy<'py>(py: Python<'py>, m: &DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    let rows: Vec<Vec<f64>> = (0..m.nrows())
        .map(|i| m.row(i).iter().copied().collect())
        .collect();
    PyArray2::from_vec2(py, &rows).expect("rows have equal length")
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyLqrBalancePolicy>()
}
