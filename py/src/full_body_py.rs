//! `geta._native.FullBodyBalance`: the batched full-body balance controller of Ch. 2 for
//! `geta/CylinderBalance-v0` (baselines::balance::full_body).

use crate::batch::F64Rows;
use baselines::balance::full_body::{Control, FullBodyBalance, FullBodyConfig, ObserveMode};
use env_core::model::humanoid::Feet;
use numpy::{PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

#[pyclass(name = "FullBodyBalance", module = "geta._native")]
pub struct PyFullBodyBalance {
    inner: FullBodyBalance,
    rows: F64Rows,
}

#[pymethods]
impl PyFullBodyBalance {
    #[new]
    #[pyo3(signature = (feet="flat", cylinder_radius=0.254, cylinder_mass=157.0, control="torque", observe="sensors", num_envs=1, config=None))]
    fn new(
        feet: &str,
        cylinder_radius: f64,
        cylinder_mass: f64,
        control: &str,
        observe: &str,
        num_envs: usize,
        config: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let feet = Feet::parse(feet).map_err(value_error)?;
        let control = Control::parse(control).map_err(value_error)?;
        let observe = ObserveMode::parse(observe).map_err(value_error)?;
        let mut cfg = FullBodyConfig::default();
        if let Some(d) = config {
            for (k, v) in d.iter() {
                let key: String = k
                    .extract()
                    .map_err(|_| PyValueError::new_err("config keys must be strings"))?;
                let value: f64 = v.extract().map_err(|_| {
                    PyValueError::new_err(format!("config[{key:?}] must be a number"))
                })?;
                cfg.set(&key, value).map_err(value_error)?;
            }
        }
        let inner = FullBodyBalance::for_env(
            feet,
            cylinder_radius,
            cylinder_mass,
            control,
            observe,
            num_envs,
            cfg,
        )
        .map_err(value_error)?;
        Ok(PyFullBodyBalance {
            inner,
            rows: F64Rows::default(),
        })
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.inner.num_envs()
    }

    #[getter]
    fn obs_dim(&self) -> usize {
        self.inner.obs_dim()
    }

    #[getter]
    fn action_dim(&self) -> usize {
        self.inner.action_dim()
    }

    /// The simplified models' lumped parameters (sagittal m0..l0, frontal m_b, m_p, I_p, l0_frontal,
    /// and for geta feet the tooth half-spacing a_t and the ankle height h_t above the tooth plane).
    #[getter]
    fn models<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let m = self.inner.models();
        let s = m.sagittal;
        let d = PyDict::new(py);
        for (k, v) in [
            ("m0", s.m0),
            ("I0", s.i0),
            ("m1", s.m1),
            ("I1", s.i1),
            ("m2", s.m2),
            ("I2", s.i2),
            ("r0", s.r0),
            ("l0", s.l0),
            ("m_b", m.frontal.m_b),
            ("m_p", m.frontal.m_p),
            ("I_p", m.frontal.i_p),
            ("l0_frontal", m.frontal.l0),
        ] {
            d.set_item(k, v)?;
        }
        if let Some(g) = m.geta {
            d.set_item("a_t", g.a_t)?;
            d.set_item("h_t", g.h_t)?;
        }
        Ok(d)
    }

    /// Env `i`'s desired COP of its last step (world x, y, z).
    fn desired_cop<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyArray1<f64>>> {
        if i >= self.inner.num_envs() {
            return Err(PyValueError::new_err(format!(
                "i must be < num_envs = {}, got {i}",
                self.inner.num_envs()
            )));
        }
        Ok(PyArray1::from_slice(
            py,
            self.inner.desired_cop(i).as_slice(),
        ))
    }

    /// Actions (num_envs × 25, in [-1, 1]) for a batch of observations (num_envs × obs_dim).
    fn act<'py>(
        &mut self,
        py: Python<'py>,
        obs: PyReadonlyArray2<'py, f32>,
        episode_start: PyReadonlyArray1<'py, bool>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let dims = [
            self.inner.num_envs(),
            self.inner.obs_dim(),
            self.inner.action_dim(),
        ];
        let inner = &mut self.inner;
        self.rows
            .act(py, &obs, &episode_start, dims, |o, start, a| {
                inner.act(o, start, a)
            })
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyFullBodyBalance>()
}
