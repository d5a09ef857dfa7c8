//! `geta._native.SocpTrackerPolicy` (the ch. 4 tracker on a batch of `MocapTrack-v0` envs) and
//! `geta._native.track_clip` (one clip tracked end to end, with the evaluation's records).

use crate::batch::act_rows;
use crate::convert::kwargs_to_config;
use baselines::tracking::evaluate::{clip_fall_guard, track_clip as run_clip};
use baselines::tracking::policy::TrackerPolicy;
use baselines::tracking::{Method, Minimize, TrackerConfig};
use env_core::env::Configure as _;
use env_core::envs::MocapTrackConfig;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// The tracker configuration of the keyword arguments `SocpTrackerPolicy` and `track_clip` share,
/// validated.
#[allow(clippy::too_many_arguments)]
fn config(
    solver: &str,
    minimize: Option<&str>,
    moment_weight: f64,
    min_link_load: f64,
    contact_gate: f64,
    kp: f64,
    kd: f64,
    stop_horizon: f64,
) -> PyResult<TrackerConfig> {
    let method = match solver {
        "algorithm1" => Method::Algorithm1,
        "clarabel" => Method::Clarabel,
        other => {
            return Err(PyValueError::new_err(format!(
                "solver must be 'algorithm1' or 'clarabel', got {other:?}"
            )))
        }
    };
    let minimize = match minimize {
        None => Minimize::None,
        Some("sum") => Minimize::Sum,
        Some("max") => Minimize::Max,
        Some(other) => {
            return Err(PyValueError::new_err(format!(
                "minimize must be None, 'sum' or 'max', got {other:?}"
            )))
        }
    };
    let config = TrackerConfig {
        method,
        minimize,
        moment_weight,
        min_link_load,
        contact_gate,
        kp,
        kd,
        stop_horizon,
        ..TrackerConfig::default()
    };
    config.validate().map_err(value_error)?;
    Ok(config)
}

#[pyclass(name = "SocpTrackerPolicy", module = "geta._native")]
pub struct PySocpTrackerPolicy {
    inner: TrackerPolicy,
}

impl PySocpTrackerPolicy {
    fn check_env(&self, i: usize) -> PyResult<()> {
        if i >= self.inner.num_envs() {
            return Err(PyValueError::new_err(format!(
                "i must be < num_envs = {}, got {i}",
                self.inner.num_envs()
            )));
        }
        Ok(())
    }
}

#[pymethods]
impl PySocpTrackerPolicy {
    /// `fall_guard`, `moment_weight`, `min_link_load`, `contact_gate`, `kp`, `kd` and
    /// `stop_horizon` as in `track_clip`, which runs the same guard.
    #[new]
    #[pyo3(signature = (env_kwargs, num_envs=1, solver="algorithm1", minimize=None, fall_guard=false, moment_weight=1.0, min_link_load=0.05, contact_gate=0.005, kp=56.0, kd=18.0, stop_horizon=0.1))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        env_kwargs: &Bound<'_, PyDict>,
        num_envs: usize,
        solver: &str,
        minimize: Option<&str>,
        fall_guard: bool,
        moment_weight: f64,
        min_link_load: f64,
        contact_gate: f64,
        kp: f64,
        kd: f64,
        stop_horizon: f64,
    ) -> PyResult<Self> {
        let kwargs = kwargs_to_config(Some(env_kwargs))?;
        let config = config(
            solver,
            minimize,
            moment_weight,
            min_link_load,
            contact_gate,
            kp,
            kd,
            stop_horizon,
        )?;
        let mut inner = TrackerPolicy::for_env(&kwargs, num_envs, config).map_err(value_error)?;
        if fall_guard {
            let frame_skip = MocapTrackConfig::from_kwargs(&kwargs)
                .map_err(value_error)?
                .frame_skip;
            let guard = clip_fall_guard(&inner, frame_skip).map_err(value_error)?;
            inner.set_fall_guard(Some(guard)).map_err(value_error)?;
        }
        Ok(PySocpTrackerPolicy { inner })
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.inner.num_envs()
    }

    /// Optimized contact wrenches of env `i`'s last step, shape (2, 6): left and right foot,
    /// [force; moment about the ankle] in world axes.
    fn contact_wrenches<'py>(
        &self,
        py: Python<'py>,
        i: usize,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.check_env(i)?;
        let r = self.inner.tracker(i).last();
        let mut v = Vec::with_capacity(12);
        for f in 0..2 {
            v.extend_from_slice(r.link_wrench(f).as_slice());
        }
        Ok(Array2::from_shape_vec((2, 6), v)
            .expect("12 values")
            .into_pyarray(py))
    }

    /// The fall guard's blend weight of env `i`'s last step (0: the clip, 1: its first frame).
    fn guard_weight(&self, i: usize) -> PyResult<f64> {
        self.check_env(i)?;
        Ok(self.inner.tracker(i).last().guard_weight())
    }

    /// Actions (num_envs × 25, scaled to [-1, 1]) for a batch of observations.
    fn act<'py>(
        &mut self,
        py: Python<'py>,
        obs: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let inner = &mut self.inner;
        act_rows(py, &obs, inner.action_dim(), |obs, actions| {
            inner.act(obs, actions)
        })
    }
}

/// Tracks one clip from its first frame with the tracker on `MocapTrack-v0(**env_kwargs)`; a dict
/// of per-step arrays (time, joint_error, root_error, root_angle, optimized and simulated foot
/// wrenches (steps × 2 × 6), planted (steps × 2), guard_weight) and fell, clip_duration, weight;
/// `fall_guard` blends toward the clip's first frame when the robot would tip (§4.6.4), and
/// `moment_weight` weighs the base moment in step 1's norm (`TrackerConfig::moment_weight`), and
/// `min_link_load` is each contact link's least share of the weight (`TrackerConfig::min_link_load`),
/// and `contact_gate` the height (m) under which a sole corner may carry the reference's contact
/// (`TrackerConfig::contact_gate`; inf trusts the reference); `kp`, `kd` are the PD gains (4.8)
/// on every coordinate (`TrackerConfig::kp`, `kd`), and `stop_horizon` the horizon (s) at which
/// the clipped joint accelerations reach the joint stops (`TrackerConfig::stop_horizon`; 0 for the
/// print's unclipped (4.8)).
#[pyfunction]
#[pyo3(signature = (env_kwargs, solver="algorithm1", minimize=None, fall_guard=false, moment_weight=1.0, min_link_load=0.05, contact_gate=0.005, kp=56.0, kd=18.0, stop_horizon=0.1))]
#[allow(clippy::too_many_arguments)]
fn track_clip<'py>(
    py: Python<'py>,
    env_kwargs: &Bound<'py, PyDict>,
    solver: &str,
    minimize: Option<&str>,
    fall_guard: bool,
    moment_weight: f64,
    min_link_load: f64,
    contact_gate: f64,
    kp: f64,
    kd: f64,
    stop_horizon: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let kwargs = kwargs_to_config(Some(env_kwargs))?;
    let config = config(
        solver,
        minimize,
        moment_weight,
        min_link_load,
        contact_gate,
        kp,
        kd,
        stop_horizon,
    )?;
    let run = py
        .detach(move || run_clip(&kwargs, config, fall_guard))
        .map_err(value_error)?;
    let d = PyDict::new(py);
    let n = run.time.len();
    d.set_item("time", PyArray1::from_slice(py, &run.time))?;
    d.set_item("joint_error", PyArray1::from_slice(py, &run.joint_error))?;
    d.set_item("root_error", PyArray1::from_slice(py, &run.root_error))?;
    d.set_item("root_angle", PyArray1::from_slice(py, &run.root_angle))?;
    d.set_item("guard_weight", PyArray1::from_slice(py, &run.guard_weight))?;
    let wrenches = |w: &[[f64; 12]]| {
        numpy::ndarray::Array3::from_shape_vec((n, 2, 6), w.iter().flatten().copied().collect())
            .expect("12 values a step")
    };
    d.set_item("optimized", wrenches(&run.optimized).into_pyarray(py))?;
    d.set_item("simulated", wrenches(&run.simulated).into_pyarray(py))?;
    let planted: Vec<bool> = run.planted.iter().flatten().copied().collect();
    d.set_item(
        "planted",
        Array2::from_shape_vec((n, 2), planted)
            .expect("2 a step")
            .into_pyarray(py),
    )?;
    d.set_item("fell", run.fell)?;
    d.set_item("clip_duration", run.clip_duration)?;
    d.set_item("weight", run.weight)?;
    Ok(d)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySocpTrackerPolicy>()?;
    m.add_function(wrap_pyfunction!(track_clip, m)?)
}
