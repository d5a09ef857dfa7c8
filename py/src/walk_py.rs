//! `geta._native.StaticWalk`: the batched static walk of Ch. 3 (§3.3) on the full-body balance
//! controller, for `geta/CylinderWalk-v0` (baselines::walk::StaticWalk).

use crate::batch::F64Rows;
use baselines::balance::full_body::FullBodyConfig;
use baselines::walk::{StaticWalk, WalkSettings};
use env_core::model::humanoid::Feet;
use numpy::{PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

#[pyclass(name = "StaticWalk", module = "geta._native")]
pub struct PyStaticWalk {
    inner: StaticWalk,
    obs_dim: usize,
    rows: F64Rows,
}

#[pymethods]
impl PyStaticWalk {
    #[new]
    #[pyo3(signature = (feet="geta", cylinder_radius=0.254, cylinder_mass=157.0, roll_per_step=0.1, control="position", observe="sensors", num_envs=1, settings=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        feet: &str,
        cylinder_radius: f64,
        cylinder_mass: f64,
        roll_per_step: f64,
        control: &str,
        observe: &str,
        num_envs: usize,
        settings: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let mut walk_settings = WalkSettings::default();
        if let Some(d) = settings {
            for (k, v) in d.iter() {
                let key: String = k
                    .extract()
                    .map_err(|_| PyValueError::new_err("settings keys must be strings"))?;
                let value: f64 = v.extract().map_err(|_| {
                    PyValueError::new_err(format!("settings[{key:?}] must be a number"))
                })?;
                walk_settings.set(&key, value).map_err(value_error)?;
            }
        }
        let feet = Feet::parse(feet).map_err(value_error)?;
        if control != "position" {
            return Err(PyValueError::new_err(format!(
                "control must be \"position\" (the static walk runs on the position mapping (2.30)), got {control:?}"
            )));
        }
        let obs_dim = match observe {
            "sensors" => 72,
            "privileged" => 91,
            other => {
                return Err(PyValueError::new_err(format!(
                    "observe must be \"sensors\" or \"privileged\", got {other:?}"
                )))
            }
        };
        let inner = StaticWalk::new(
            feet,
            cylinder_radius,
            cylinder_mass,
            roll_per_step,
            num_envs,
            FullBodyConfig::default(),
            walk_settings,
        )
        .map_err(value_error)?;
        Ok(PyStaticWalk {
            inner,
            obs_dim,
            rows: F64Rows::default(),
        })
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.inner.num_envs()
    }

    /// Env `i`'s last step: measured COM and COP, the reference COM and COP, the desired COP (world
    /// of the controller's estimate), the phase (0-4 for states a-e), the reference's completed steps
    /// and its commanded roll (rad).
    fn trace<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyDict>> {
        if i >= self.inner.num_envs() {
            return Err(PyValueError::new_err(format!(
                "i must be < num_envs = {}, got {i}",
                self.inner.num_envs()
            )));
        }
        let t = self.inner.trace(i);
        let d = PyDict::new(py);
        d.set_item("com", t.com.as_slice().to_vec())?;
        d.set_item("cop", t.cop.as_slice().to_vec())?;
        d.set_item("reference_com", t.reference_com.as_slice().to_vec())?;
        d.set_item("reference_cop", t.reference_cop.as_slice().to_vec())?;
        d.set_item("desired_cop", t.desired_cop.as_slice().to_vec())?;
        d.set_item("phase", t.phase.map_or(-1, |p| p as i64))?;
        d.set_item("steps", t.steps)?;
        d.set_item("roll", t.roll)?;
        Ok(d)
    }

    /// Actions (num_envs × 25, in [-1, 1]) for a batch of observations (num_envs × obs_dim).
    fn act<'py>(
        &mut self,
        py: Python<'py>,
        obs: PyReadonlyArray2<'py, f32>,
        episode_start: PyReadonlyArray1<'py, bool>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let od = self.obs_dim;
        let dims = [self.inner.num_envs(), self.obs_dim, self.inner.action_dim()];
        let inner = &mut self.inner;
        self.rows
            .act(py, &obs, &episode_start, dims, |o, start, a| {
                inner.act(o, od, start, a)
            })
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyStaticWalk>()
}
