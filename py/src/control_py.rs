//! `geta._native` control functions and the `LqrBalance` loop: numpy in, numpy out; every bad
//! argument is a `ValueError` naming it. The Python face is `geta.control`.

use baselines::balance::{BalanceConfig, BalancePlane, GetaCopModel, LqrBalance};
use baselines::control::{self, ControlError};
use env_core::env::EnvError;
use env_core::sim::models::{
    FlatFoot, Frontal, FrontalParams, GetaFoot, GetaGeometry, SagittalParams,
};
use nalgebra::DMatrix;
use numpy::ndarray::{Array1, Array2};
use numpy::{Complex64, IntoPyArray, PyArray1, PyArray2, PyReadonlyArrayDyn};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

fn err(e: ControlError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn matrix(name: &str, a: &PyReadonlyArrayDyn<'_, f64>) -> PyResult<DMatrix<f64>> {
    let v = a.as_array();
    if v.ndim() != 2 {
        return Err(PyValueError::new_err(format!(
            "{name} must be a 2-D array, got shape {:?}",
            v.shape()
        )));
    }
    let (r, c) = (v.shape()[0], v.shape()[1]);
    Ok(DMatrix::from_fn(r, c, |i, j| v[[i, j]]))
}

fn vector(name: &str, a: &PyReadonlyArrayDyn<'_, f64>, len: usize) -> PyResult<Vec<f64>> {
    let v = a.as_array();
    if v.ndim() != 1 || v.len() != len {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape ({len},), got {:?}",
            v.shape()
        )));
    }
    Ok(v.iter().copied().collect())
}

fn numpy<'py>(py: Python<'py>, m: &DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn(m.shape(), |(i, j)| m[(i, j)]).into_pyarray(py)
}

fn numpy1<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    Array1::from_vec(v.to_vec()).into_pyarray(py)
}

/// (K, P, eig(A − BK)) of the continuous LQR.
#[pyfunction]
#[pyo3(name = "lqr")]
#[allow(clippy::type_complexity)]
fn lqr_py<'py>(
    py: Python<'py>,
    a: PyReadonlyArrayDyn<'py, f64>,
    b: PyReadonlyArrayDyn<'py, f64>,
    q: PyReadonlyArrayDyn<'py, f64>,
    r: PyReadonlyArrayDyn<'py, f64>,
) -> PyResult<(
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<Complex64>>,
)> {
    let (a, b, q, r) = (
        matrix("A", &a)?,
        matrix("B", &b)?,
        matrix("Q", &q)?,
        matrix("R", &r)?,
    );
    let d = py.detach(|| control::lqr(&a, &b, &q, &r)).map_err(err)?;
    let eigs: Vec<Complex64> = d
        .closed_loop_eigenvalues
        .iter()
        .map(|c| Complex64::new(c.re, c.im))
        .collect();
    Ok((numpy(py, &d.k), numpy(py, &d.p), eigs.into_pyarray(py)))
}

/// Stabilizing solution of AᵀP + PA − PBR⁻¹BᵀP + Q = 0.
#[pyfunction]
fn solve_care<'py>(
    py: Python<'py>,
    a: PyReadonlyArrayDyn<'py, f64>,
    b: PyReadonlyArrayDyn<'py, f64>,
    q: PyReadonlyArrayDyn<'py, f64>,
    r: PyReadonlyArrayDyn<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (a, b, q, r) = (
        matrix("A", &a)?,
        matrix("B", &b)?,
        matrix("Q", &q)?,
        matrix("R", &r)?,
    );
    let p = py
        .detach(|| control::solve_care(&a, &b, &q, &r))
        .map_err(err)?;
    Ok(numpy(py, &p))
}

/// e^A by Padé approximation with scaling and squaring.
#[pyfunction]
fn expm<'py>(
    py: Python<'py>,
    a: PyReadonlyArrayDyn<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let a = matrix("A", &a)?;
    Ok(numpy(py, &control::expm(&a).map_err(err)?))
}

/// (Φ, Γ) of the zero-order-hold discretization over dt.
#[pyfunction]
#[allow(clippy::type_complexity)]
fn discretize_zoh<'py>(
    py: Python<'py>,
    a: PyReadonlyArrayDyn<'py, f64>,
    b: PyReadonlyArrayDyn<'py, f64>,
    dt: f64,
) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>)> {
    let (a, b) = (matrix("A", &a)?, matrix("B", &b)?);
    let (phi, gamma) = control::discretize_zoh(&a, &b, dt).map_err(err)?;
    Ok((numpy(py, &phi), numpy(py, &gamma)))
}

/// Steady-state Kalman (dual-LQR) observer gain F = P_o Cᵀ R_o⁻¹.
#[pyfunction]
fn kalman_gain<'py>(
    py: Python<'py>,
    a: PyReadonlyArrayDyn<'py, f64>,
    c: PyReadonlyArrayDyn<'py, f64>,
    q_o: PyReadonlyArrayDyn<'py, f64>,
    r_o: PyReadonlyArrayDyn<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (a, c) = (matrix("A", &a)?, matrix("C", &c)?);
    let (q_o, r_o) = (matrix("Q_o", &q_o)?, matrix("R_o", &r_o)?);
    let f = control::kalman_gain(&a, &c, &q_o, &r_o).map_err(err)?;
    Ok(numpy(py, &f))
}

fn plane(name: &str) -> PyResult<BalancePlane> {
    match name {
        "sagittal_flat" => Ok(BalancePlane::SagittalFlat),
        "sagittal_geta" => Ok(BalancePlane::SagittalGeta),
        "frontal" => Ok(BalancePlane::Frontal),
        other => Err(PyValueError::new_err(format!(
            "plane must be 'sagittal_flat', 'sagittal_geta' or 'frontal', got {other:?}"
        ))),
    }
}

/// Overrides of the plane's default `BalanceConfig` from the keyword arguments.
#[allow(clippy::too_many_arguments)]
fn balance_config(
    plane: BalancePlane,
    q: Option<PyReadonlyArrayDyn<'_, f64>>,
    r: Option<PyReadonlyArrayDyn<'_, f64>>,
    q_o: Option<PyReadonlyArrayDyn<'_, f64>>,
    r_o: Option<PyReadonlyArrayDyn<'_, f64>>,
    dt: Option<f64>,
    u_limit: Option<PyReadonlyArrayDyn<'_, f64>>,
) -> PyResult<BalanceConfig> {
    let mut cfg = BalanceConfig::default_for(plane);
    if let Some(q) = q {
        cfg.q = matrix("Q", &q)?;
    }
    if let Some(r) = r {
        cfg.r = matrix("R", &r)?;
    }
    if let Some(q_o) = q_o {
        cfg.q_o = matrix("Q_o", &q_o)?;
    }
    if let Some(r_o) = r_o {
        cfg.r_o = matrix("R_o", &r_o)?;
    }
    if let Some(dt) = dt {
        cfg.dt = dt;
    }
    if let Some(lim) = u_limit {
        cfg.u_limit = lim.as_array().iter().copied().collect();
    }
    Ok(cfg)
}

fn env_err(e: EnvError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Physical parameters from a dict of floats, by the env kwarg names.
fn model_params(
    plane: BalancePlane,
    params: Option<&Bound<'_, PyDict>>,
) -> PyResult<(SagittalParams, GetaGeometry, FrontalParams)> {
    let mut sag = SagittalParams::default();
    let mut geo = GetaGeometry::default();
    let mut fr = FrontalParams::default();
    if let Some(d) = params {
        for (k, v) in d.iter() {
            let key: String = k.extract()?;
            let value: f64 = v.extract().map_err(|_| {
                PyValueError::new_err(format!("model parameter {key:?} must be a number"))
            })?;
            let slot = match plane {
                BalancePlane::Frontal => fr.field_mut(&key),
                _ => match key.as_str() {
                    "tooth_half_spacing" if plane == BalancePlane::SagittalGeta => {
                        Some(&mut geo.a_t)
                    }
                    "ankle_height" if plane == BalancePlane::SagittalGeta => Some(&mut geo.h_t),
                    _ => sag.field_mut(&key),
                },
            };
            match slot {
                Some(x) => *x = value,
                None => {
                    let known: Vec<&str> = match plane {
                        BalancePlane::Frontal => FrontalParams::FIELDS.to_vec(),
                        BalancePlane::SagittalFlat => SagittalParams::FIELDS.to_vec(),
                        BalancePlane::SagittalGeta => {
                            let mut k = SagittalParams::FIELDS.to_vec();
                            k.extend(["tooth_half_spacing", "ankle_height"]);
                            k
                        }
                    };
                    return Err(PyValueError::new_err(format!(
                        "unknown model parameter {key:?}; known: {}",
                        known.join(", ")
                    )));
                }
            }
        }
    }
    match plane {
        BalancePlane::Frontal => fr.validate().map_err(env_err)?,
        BalancePlane::SagittalFlat => sag.validate().map_err(env_err)?,
        BalancePlane::SagittalGeta => {
            sag.validate().map_err(env_err)?;
            geo.validate(sag.r0).map_err(env_err)?;
        }
    }
    Ok((sag, geo, fr))
}

/// The observer-based LQR balance loop of one plane (see `geta.control.LqrBalance`).
#[pyclass(name = "LqrBalance", module = "geta._native")]
struct PyLqrBalance {
    inner: LqrBalance,
    out: Vec<f64>,
    /// Set when built from a geta-foot model: the geometry of its desired COP.
    geta_cop: Option<GetaCopModel>,
}

impl PyLqrBalance {
    fn wrap(inner: LqrBalance, geta_cop: Option<GetaCopModel>) -> Self {
        let out = vec![0.0; inner.input_dim()];
        PyLqrBalance {
            inner,
            out,
            geta_cop,
        }
    }
}

#[pymethods]
impl PyLqrBalance {
    #[new]
    #[pyo3(signature = (plane_name, a, b, *, q=None, r=None, q_o=None, r_o=None, dt=None, u_limit=None, l0=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        plane_name: &str,
        a: PyReadonlyArrayDyn<'_, f64>,
        b: PyReadonlyArrayDyn<'_, f64>,
        q: Option<PyReadonlyArrayDyn<'_, f64>>,
        r: Option<PyReadonlyArrayDyn<'_, f64>>,
        q_o: Option<PyReadonlyArrayDyn<'_, f64>>,
        r_o: Option<PyReadonlyArrayDyn<'_, f64>>,
        dt: Option<f64>,
        u_limit: Option<PyReadonlyArrayDyn<'_, f64>>,
        l0: Option<f64>,
    ) -> PyResult<Self> {
        let plane = plane(plane_name)?;
        let cfg = balance_config(plane, q, r, q_o, r_o, dt, u_limit)?;
        let (a, b) = (matrix("A", &a)?, matrix("B", &b)?);
        if plane == BalancePlane::Frontal && l0.is_none() {
            return Err(PyValueError::new_err(
                "l0 (the pendulum length of the COP/COM measurement map) is required for the frontal loop",
            ));
        }
        let inner = LqrBalance::new(plane, &a, &b, &cfg, l0.unwrap_or(1.0)).map_err(err)?;
        Ok(Self::wrap(inner, None))
    }

    /// The loop for env-core's model of `plane_name` with the given physical parameters (env kwarg
    /// names; defaults: the Ch. 3 values).
    #[staticmethod]
    #[pyo3(signature = (plane_name, params=None, *, q=None, r=None, q_o=None, r_o=None, dt=None, u_limit=None))]
    #[allow(clippy::too_many_arguments)]
    fn from_model(
        plane_name: &str,
        params: Option<&Bound<'_, PyDict>>,
        q: Option<PyReadonlyArrayDyn<'_, f64>>,
        r: Option<PyReadonlyArrayDyn<'_, f64>>,
        q_o: Option<PyReadonlyArrayDyn<'_, f64>>,
        r_o: Option<PyReadonlyArrayDyn<'_, f64>>,
        dt: Option<f64>,
        u_limit: Option<PyReadonlyArrayDyn<'_, f64>>,
    ) -> PyResult<Self> {
        let plane = plane(plane_name)?;
        let cfg = balance_config(plane, q, r, q_o, r_o, dt, u_limit)?;
        let (sag, geo, fr) = model_params(plane, params)?;
        Ok(match plane {
            BalancePlane::SagittalFlat => Self::wrap(
                LqrBalance::flat(&FlatFoot::new(sag), &cfg).map_err(err)?,
                None,
            ),
            BalancePlane::SagittalGeta => {
                let model = GetaFoot::new(sag, geo);
                let inner = LqrBalance::geta(&model, &cfg).map_err(err)?;
                Self::wrap(inner, Some(GetaCopModel::of(&model)))
            }
            BalancePlane::Frontal => Self::wrap(
                LqrBalance::frontal(&Frontal::new(fr), &cfg).map_err(err)?,
                None,
            ),
        })
    }

    /// Desired COP (x, z) of the last step (2.12)–(2.15) for a loop built by `from_model("sagittal_geta")`;
    /// `p0` is the ankle projected onto the COP plane.
    fn geta_desired_cop<'py>(
        &self,
        py: Python<'py>,
        p0: PyReadonlyArrayDyn<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let cop = self.geta_cop.ok_or_else(|| {
            PyValueError::new_err(
                "geta_desired_cop needs a loop built by LqrBalance.from_model('sagittal_geta')",
            )
        })?;
        let p0 = vector("p0", &p0, 2)?;
        let c = cop
            .desired_cop_of(&self.inner, [p0[0], p0[1]])
            .map_err(err)?;
        Ok(numpy1(py, &c))
    }

    /// Frontal desired COP y_COP^d = x̂₁ of the last step.
    fn frontal_desired_cop(&self) -> PyResult<f64> {
        self.inner.frontal_desired_cop().ok_or_else(|| {
            PyValueError::new_err("frontal_desired_cop is only defined for the frontal loop")
        })
    }

    #[pyo3(signature = (x0=None))]
    fn reset(&mut self, x0: Option<PyReadonlyArrayDyn<'_, f64>>) -> PyResult<()> {
        match x0 {
            Some(x) => {
                let x = vector("x0", &x, self.inner.state_dim())?;
                self.inner.reset(Some(&x)).map_err(err)
            }
            None => self.inner.reset(None).map_err(err),
        }
    }

    /// One control step from the measurement y; returns the clipped input u.
    fn act<'py>(
        &mut self,
        py: Python<'py>,
        y: PyReadonlyArrayDyn<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let y = vector("y", &y, self.inner.measurement_dim())?;
        self.inner.act(&y, &mut self.out).map_err(err)?;
        Ok(numpy1(py, &self.out))
    }

    fn set_cop_reference(&mut self, y_ref: f64) -> PyResult<()> {
        self.inner.set_cop_reference(y_ref).map_err(err)
    }

    #[getter]
    fn estimate<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        numpy1(py, self.inner.estimate())
    }

    #[getter]
    fn applied_estimate<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        numpy1(py, self.inner.applied_estimate())
    }

    #[getter]
    fn estimate_rate<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        numpy1(py, self.inner.estimate_rate())
    }

    #[getter(K)]
    fn gain<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        numpy(py, self.inner.gain())
    }

    #[getter(F)]
    fn observer_gain<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        numpy(py, self.inner.observer_gain())
    }

    #[getter]
    fn u_limit<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        numpy1(py, self.inner.u_limit())
    }

    #[getter]
    fn dt(&self) -> f64 {
        self.inner.dt()
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(lqr_py, m)?)?;
    m.add_function(wrap_pyfunction!(solve_care, m)?)?;
    m.add_function(wrap_pyfunction!(expm, m)?)?;
    m.add_function(wrap_pyfunction!(discretize_zoh, m)?)?;
    m.add_function(wrap_pyfunction!(kalman_gain, m)?)?;
    m.add_class::<PyLqrBalance>()?;
    Ok(())
}
