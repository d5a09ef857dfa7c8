//! `geta._native.CyclicGait` (the gait optimizer (3.35)) and `CyclicGaitPolicy` (the optimized gait
//! plus maintenance on `CyclicGait-v0`). Registering this module also lets `make` build the env.

use crate::batch::act_rows;
use crate::convert::kwargs_to_config;
use baselines::gait::{optimize, CyclicGaitPolicy, GaitConfig, Method, OptimizeOptions};
use env_core::env::Configure;
use env_core::envs::CyclicGaitConfig;
use env_core::sim::models::impact::HipMass;
use numpy::{PyArray1, PyArray2, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// The result of `CyclicGait.optimize`: one row per random start that converged somewhere.
#[pyclass(name = "CyclicGaitResult", module = "geta._native", frozen)]
pub struct PyCyclicGaitResult {
    states: Vec<[f64; 8]>,
    starts: Vec<[f64; 8]>,
    cost: Vec<f64>,
    energy: Vec<f64>,
    swing: Vec<[f64; 3]>,
    success: Vec<bool>,
    seconds: Vec<f64>,
    iterations: Vec<usize>,
    gain: Vec<[f64; 8]>,
    failed_starts: usize,
}

#[pymethods]
impl PyCyclicGaitResult {
    /// Initial states x_s0 = [θ0, θ1, θ2, l, θ̇0, θ̇1, θ̇2, l̇] (n × 8).
    #[getter]
    fn states<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        rows(py, &self.states)
    }
    /// The random starts they came from (n × 8).
    #[getter]
    fn starts<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        rows(py, &self.starts)
    }
    /// E = e_COM + e_state (3.32) of each state.
    #[getter]
    fn cost<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.cost)
    }
    /// ∫₀ᵀ τ² dt of the ankle torque over one step (N² m² s).
    #[getter]
    fn energy<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.energy)
    }
    /// Swing-leg pre-impact velocity [α̇_c⁻, θ̇_c2⁻, l̇_c⁻] of each cyclic impact (n × 3).
    #[getter]
    fn swing<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        rows(py, &self.swing)
    }
    /// E below the success threshold and the linear constraints satisfied.
    #[getter]
    fn success<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        PyArray1::from_slice(py, &self.success)
    }
    /// Wall time per start (s).
    #[getter]
    fn seconds<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.seconds)
    }
    #[getter]
    fn iterations(&self) -> Vec<usize> {
        self.iterations.clone()
    }
    /// The LQR gain K of the single-support loop (2 × 8).
    #[getter]
    fn gain<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        rows(py, &self.gain)
    }
    /// Starts whose cost was undefined.
    #[getter]
    fn failed_starts(&self) -> usize {
        self.failed_starts
    }
    fn __len__(&self) -> usize {
        self.cost.len()
    }
}

fn rows<'py, const N: usize>(py: Python<'py>, r: &[[f64; N]]) -> Bound<'py, PyArray2<f64>> {
    let v: Vec<Vec<f64>> = r.iter().map(|x| x.to_vec()).collect();
    if v.is_empty() {
        return PyArray2::zeros(py, [0, N], false);
    }
    PyArray2::from_vec2(py, &v).expect("rows have equal length")
}

/// Solves (3.35) from `n_starts` random starts. `params` overrides the nominal model by name
/// (m0, I0, m1, I1, m2, I2, radius, l0, g, and mu, heel_length, toe_length).
#[pyfunction]
#[pyo3(signature = (period=0.5, speed=0.2, n_starts=20, seed=0, params=None, method="sqp", hip_mass="split"))]
fn optimize_cyclic_gait(
    py: Python<'_>,
    period: f64,
    speed: f64,
    n_starts: usize,
    seed: u64,
    params: Option<&Bound<'_, PyDict>>,
    method: &str,
    hip_mass: &str,
) -> PyResult<PyCyclicGaitResult> {
    let mut config = GaitConfig {
        period,
        speed,
        ..GaitConfig::default()
    };
    config.impact.hip_mass = HipMass::parse(hip_mass).map_err(value_error)?;
    for (key, value) in kwargs_to_config(params)? {
        let v = value.as_f64(&key).map_err(value_error)?;
        match key.as_str() {
            "mu" => config.impact.mu = v,
            "heel_length" => config.heel_length = v,
            "toe_length" => config.toe_length = v,
            k => match config.impact.model.field_mut(k) {
                Some(field) => *field = v,
                None => {
                    return Err(PyValueError::new_err(format!(
                        "unknown parameter {k:?}; known: m0, I0, m1, I1, m2, I2, radius, l0, g, mu, heel_length, toe_length"
                    )))
                }
            },
        }
    }
    if n_starts == 0 {
        return Err(PyValueError::new_err("n_starts must be >= 1, got 0"));
    }
    let options = OptimizeOptions {
        n_starts,
        seed,
        method: Method::parse(method).map_err(PyValueError::new_err)?,
        ..OptimizeOptions::default()
    };
    let out = py
        .detach(|| optimize(&config, &options))
        .map_err(value_error)?;
    let k = out.closed_loop.gain;
    Ok(PyCyclicGaitResult {
        states: out.states.iter().map(|s| s.x.into()).collect(),
        starts: out.states.iter().map(|s| s.start.into()).collect(),
        cost: out.states.iter().map(|s| s.cost).collect(),
        energy: out.states.iter().map(|s| s.energy).collect(),
        swing: out.states.iter().map(|s| s.swing.into()).collect(),
        success: out.states.iter().map(|s| s.success).collect(),
        seconds: out.states.iter().map(|s| s.seconds).collect(),
        iterations: out.states.iter().map(|s| s.iterations).collect(),
        gain: (0..2).map(|i| std::array::from_fn(|j| k[(i, j)])).collect(),
        failed_starts: out.failed_starts,
    })
}

#[pyclass(name = "CyclicGaitPolicy", module = "geta._native")]
pub struct PyCyclicGaitPolicy {
    inner: CyclicGaitPolicy,
}

#[pymethods]
impl PyCyclicGaitPolicy {
    #[new]
    #[pyo3(signature = (env_kwargs, num_envs=1, k_p=0.2, k_s=0.2, roll_feedback=true))]
    fn new(
        py: Python<'_>,
        env_kwargs: &Bound<'_, PyDict>,
        num_envs: usize,
        k_p: f64,
        k_s: f64,
        roll_feedback: bool,
    ) -> PyResult<Self> {
        let kwargs = kwargs_to_config(Some(env_kwargs))?;
        let config = CyclicGaitConfig::from_kwargs(&kwargs).map_err(value_error)?;
        let inner = py
            .detach(|| CyclicGaitPolicy::new(&config, num_envs, k_p, k_s, roll_feedback))
            .map_err(value_error)?;
        Ok(PyCyclicGaitPolicy { inner })
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.inner.num_envs()
    }

    /// The planned cyclic initial state x* (8,).
    #[getter]
    fn planned_state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.plan().initial_state.as_slice())
    }

    /// Landings where maintenance found no plan and kept the nominal swing.
    #[getter]
    fn fallbacks(&self) -> usize {
        self.inner.fallbacks
    }

    /// Actions (num_envs × 5) for a batch of observations (num_envs × 17).
    fn act<'py>(
        &mut self,
        py: Python<'py>,
        obs: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let inner = &mut self.inner;
        act_rows(py, &obs, 5, |obs, actions| inner.act(obs, actions))
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    baselines::gait::register_env_designer();
    m.add_class::<PyCyclicGaitResult>()?;
    m.add_class::<PyCyclicGaitPolicy>()?;
    m.add_function(wrap_pyfunction!(optimize_cyclic_gait, m)?)
}
