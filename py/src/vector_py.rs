//! `geta._native.VectorEnv`: a batch of Rust envs stepped on a worker pool, the GIL released, writing
//! into numpy arrays allocated once. A step's Python-side cost is a few hundred ns: the caller's
//! actions are copied in, and the output arrays are written without numpy's borrow bookkeeping.

use crate::convert::{env_error, kwargs_to_config};
use env_core::vector::{AutoresetMode, Seeds, StepBuffers, VectorEnv};
use numpy::{
    PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyReadonlyArray1, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

#[pyclass(name = "VectorEnv", module = "geta._native")]
pub struct PyVectorEnv {
    inner: VectorEnv,
    obs: Py<PyArray2<f32>>,
    rewards: Py<PyArray1<f64>>,
    terminated: Py<PyArray1<bool>>,
    truncated: Py<PyArray1<bool>>,
    info: Py<PyArray2<f64>>,
    final_obs: Py<PyArray2<f32>>,
    final_info: Py<PyArray2<f64>>,
    has_final: Py<PyArray1<bool>>,
    /// The batch's actions, copied in from the caller's array at each step.
    actions: Vec<f64>,
}

#[pymethods]
impl PyVectorEnv {
    #[new]
    #[pyo3(signature = (env_id, num_envs, num_threads, autoreset_mode, max_episode_steps=None, **kwargs))]
    fn new(
        py: Python<'_>,
        env_id: &str,
        num_envs: i64,
        num_threads: i64,
        autoreset_mode: &str,
        max_episode_steps: Option<i64>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let count = |name: &str, v: i64| {
            usize::try_from(v).map_err(|_| {
                PyValueError::new_err(format!("{name} must be a positive integer, got {v}"))
            })
        };
        let (n, threads) = (
            count("num_envs", num_envs)?,
            count("num_threads", num_threads)?,
        );
        let limit = max_episode_steps
            .map(|v| count("max_episode_steps", v))
            .transpose()?;
        let mode = AutoresetMode::parse(autoreset_mode).map_err(env_error)?;
        let config = kwargs_to_config(kwargs)?;
        let inner = VectorEnv::new(env_id, &config, n, threads, mode, limit).map_err(env_error)?;
        let (od, id) = (inner.spec().obs_dim(), inner.spec().info_keys.len());
        Ok(PyVectorEnv {
            obs: PyArray2::zeros(py, [n, od], false).unbind(),
            rewards: PyArray1::zeros(py, n, false).unbind(),
            terminated: PyArray1::from_vec(py, vec![false; n]).unbind(),
            truncated: PyArray1::from_vec(py, vec![false; n]).unbind(),
            info: PyArray2::zeros(py, [n, id], false).unbind(),
            final_obs: PyArray2::zeros(py, [n, od], false).unbind(),
            final_info: PyArray2::zeros(py, [n, id], false).unbind(),
            has_final: PyArray1::from_vec(py, vec![false; n]).unbind(),
            actions: vec![0.0; n * inner.spec().action_dim],
            inner,
        })
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.inner.num_envs()
    }

    #[getter]
    fn num_threads(&self) -> usize {
        self.inner.num_threads()
    }

    #[getter]
    fn info_keys(&self) -> Vec<&'static str> {
        self.inner.spec().info_keys.clone()
    }

    /// The output arrays that every step overwrites: (obs, rewards, terminated, truncated, info,
    /// final_obs, final_info, has_final).
    #[allow(clippy::type_complexity)]
    fn buffers<'py>(
        &self,
        py: Python<'py>,
    ) -> (
        Bound<'py, PyArray2<f32>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray2<f32>>,
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray1<bool>>,
    ) {
        (
            self.obs.bind(py).clone(),
            self.rewards.bind(py).clone(),
            self.terminated.bind(py).clone(),
            self.truncated.bind(py).clone(),
            self.info.bind(py).clone(),
            self.final_obs.bind(py).clone(),
            self.final_info.bind(py).clone(),
            self.has_final.bind(py).clone(),
        )
    }

    #[getter]
    fn max_episode_steps(&self) -> Option<usize> {
        self.inner.max_episode_steps()
    }

    #[setter]
    fn set_max_episode_steps(&mut self, limit: Option<i64>) -> PyResult<()> {
        let limit = limit
            .map(|v| {
                usize::try_from(v).map_err(|_| {
                    PyValueError::new_err(format!(
                        "max_episode_steps must be a positive integer or None, got {v}"
                    ))
                })
            })
            .transpose()?;
        self.inner.set_max_episode_steps(limit).map_err(env_error)
    }

    /// Steps taken in each env's current episode.
    fn elapsed_steps<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u64>> {
        PyArray1::from_iter(py, self.inner.elapsed_steps().map(|k| k as u64))
    }

    /// Resets the batch (the envs where `mask` is true): env `i` gets `seed + i`, or `seeds[i]`
    /// (`None` entries continue their stream); with neither, every env continues its stream.
    #[pyo3(signature = (seed=None, mask=None, seeds=None))]
    fn reset(
        &mut self,
        py: Python<'_>,
        seed: Option<u64>,
        mask: Option<PyReadonlyArray1<'_, bool>>,
        seeds: Option<Vec<Option<u64>>>,
    ) -> PyResult<()> {
        let seeds = match (seed, seeds.as_deref()) {
            (Some(_), Some(_)) => {
                return Err(PyValueError::new_err(
                    "pass either seed (env i gets seed + i) or seeds (one per env), not both",
                ))
            }
            (Some(s), None) => Seeds::Offset(s),
            (None, Some(each)) => Seeds::Each(each),
            (None, None) => Seeds::Continue,
        };
        let mask = mask
            .as_ref()
            .map(|m| m.as_slice())
            .transpose()
            .map_err(|_| not_contiguous("reset_mask"))?;
        let mut obs = self.obs.bind(py).readwrite();
        let mut info = self.info.bind(py).readwrite();
        let (obs, info) = (
            obs.as_slice_mut().map_err(|_| not_contiguous("obs"))?,
            info.as_slice_mut().map_err(|_| not_contiguous("info"))?,
        );
        let inner = &mut self.inner;
        py.detach(|| inner.reset(seeds, mask, obs, info))
            .map_err(env_error)
    }

    /// Steps the batch with `actions`, a float64 or float32 numpy array of shape (num_envs,
    /// action_dim) (a `TypeError` for anything else), writing the output arrays in place.
    fn step(&mut self, py: Python<'_>, actions: &Bound<'_, PyAny>) -> PyResult<()> {
        let n = self.inner.num_envs();
        let ad = self.inner.spec().action_dim;
        // Copied in while the GIL is held (no Python thread can change them meanwhile), so the step
        // runs on a private copy; float32 policies' actions are widened here, not by a numpy call.
        let shape = if let Ok(a) = actions.cast::<PyArrayDyn<f64>>() {
            let shape = a.shape().to_vec();
            if shape == [n, ad] {
                // SAFETY: read with the GIL held; no Rust borrow of the caller's array exists.
                let view = unsafe { a.as_array() };
                copy_into(&mut self.actions, view.iter().copied());
            }
            shape
        } else if let Ok(a) = actions.cast::<PyArrayDyn<f32>>() {
            let shape = a.shape().to_vec();
            if shape == [n, ad] {
                // SAFETY: as above.
                let view = unsafe { a.as_array() };
                copy_into(&mut self.actions, view.iter().map(|&v| f64::from(v)));
            }
            shape
        } else {
            return Err(PyTypeError::new_err(
                "actions must be a float64 or float32 numpy array",
            ));
        };
        if shape != [n, ad] {
            return Err(PyValueError::new_err(format!(
                "actions must have shape ({n}, {ad}), got {shape:?}"
            )));
        }
        // SAFETY: the output arrays are ours, allocated C-contiguous in `new` and never resized (the
        // Python side holds them, which forbids a resize); no Rust borrow of them outlives a call.
        // A Python thread reading them while the GIL is released sees a step in progress, as with any
        // buffer a C extension fills without the GIL.
        let buffers = unsafe {
            StepBuffers {
                obs: self
                    .obs
                    .bind(py)
                    .as_slice_mut()
                    .map_err(|_| not_contiguous("obs"))?,
                rewards: self
                    .rewards
                    .bind(py)
                    .as_slice_mut()
                    .map_err(|_| not_contiguous("rewards"))?,
                terminated: self
                    .terminated
                    .bind(py)
                    .as_slice_mut()
                    .map_err(|_| not_contiguous("terminated"))?,
                truncated: self
                    .truncated
                    .bind(py)
                    .as_slice_mut()
                    .map_err(|_| not_contiguous("truncated"))?,
                info: self
                    .info
                    .bind(py)
                    .as_slice_mut()
                    .map_err(|_| not_contiguous("info"))?,
                final_obs: self
                    .final_obs
                    .bind(py)
                    .as_slice_mut()
                    .map_err(|_| not_contiguous("final_obs"))?,
                final_info: self
                    .final_info
                    .bind(py)
                    .as_slice_mut()
                    .map_err(|_| not_contiguous("final_info"))?,
                has_final: self
                    .has_final
                    .bind(py)
                    .as_slice_mut()
                    .map_err(|_| not_contiguous("has_final"))?,
            }
        };
        let (inner, actions) = (&mut self.inner, &self.actions);
        py.detach(|| inner.step(actions, buffers))
            .map_err(env_error)
    }
}

/// Overwrites `dst` (already of the batch's size) with `values` in row-major order.
fn copy_into(dst: &mut [f64], values: impl Iterator<Item = f64>) {
    for (d, v) in dst.iter_mut().zip(values) {
        *d = v;
    }
}

fn not_contiguous(name: &str) -> PyErr {
    PyValueError::new_err(format!("{name} must be a C-contiguous array"))
}

/// Pure-compute work units per second on `num_threads` rayon threads for about `seconds`, the GIL
/// released: the machine's own multi-thread limit, measured next to the batch (`evals/bench_vector.py`).
#[pyfunction]
fn compute_anchor(py: Python<'_>, num_threads: usize, seconds: f64) -> PyResult<f64> {
    py.detach(|| env_core::vector::compute_anchor(num_threads, seconds))
        .map_err(env_error)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyVectorEnv>()?;
    m.add_function(wrap_pyfunction!(compute_anchor, m)?)?;
    m.add("MAX_THREADS", env_core::vector::max_threads())?;
    Ok(())
}
