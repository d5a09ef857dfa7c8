//! `geta._native.Robot`: the URDF model and its rigid-body dynamics (env-core `model`, `dynamics`).

use std::borrow::Cow;

use env_core::dynamics::{self, Data};
use env_core::model::humanoid::{self, Feet};
use env_core::model::{ModelError, Robot as CoreRobot};
use nalgebra::{DMatrix, Vector3};
use numpy::{AllowTypeChange, PyArray1, PyArray2, PyArrayLikeDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

fn model_err(e: ModelError) -> PyErr {
    match e {
        ModelError::Io { .. } => PyOSError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// Checks that `x` is a finite 1-D array of length `n` and returns its values.
fn vector<'a>(
    name: &str,
    x: &'a PyArrayLikeDyn<'_, f64, AllowTypeChange>,
    n: usize,
) -> PyResult<Cow<'a, [f64]>> {
    let shape = x.shape();
    if shape != [n] {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape ({n},), got {shape:?}"
        )));
    }
    let values: Cow<[f64]> = match x.as_slice() {
        Ok(s) => Cow::Borrowed(s),
        Err(_) => Cow::Owned(x.as_array().iter().copied().collect()),
    };
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{name}[{i}] = {} is not finite",
            values[i]
        )));
    }
    Ok(values)
}

fn matrix<'py>(py: Python<'py>, m: &DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    let rows: Vec<Vec<f64>> = (0..m.nrows())
        .map(|r| m.row(r).iter().copied().collect())
        .collect();
    PyArray2::from_vec2(py, &rows).expect("rows of equal length")
}

/// A floating-base robot model with its dynamics workspace.
///
/// Layout: ``q = [base position (3), base quaternion (x, y, z, w), joint positions]`` (``nq``),
/// ``v = [base linear velocity, base angular velocity, joint rates]`` (``nv``), the base velocity
/// expressed in the base frame (Pinocchio's free-flyer convention). Joints are ordered
/// depth-first in URDF document order (``joint_names``); ``q_to_pinocchio`` converts. Gravity is
/// -9.81 m/s² along world z. Jacobians and momenta put linear rows first, in world axes.
#[pyclass(name = "Robot", module = "geta._native")]
pub struct PyRobot {
    robot: CoreRobot,
    data: Data,
}

impl PyRobot {
    fn new(robot: CoreRobot) -> Self {
        let data = Data::new(&robot);
        PyRobot { robot, data }
    }

    fn q<'a>(&self, q: &'a PyArrayLikeDyn<'_, f64, AllowTypeChange>) -> PyResult<Cow<'a, [f64]>> {
        let q = vector("q", q, self.robot.nq)?;
        let n = q[3..7].iter().map(|x| x * x).sum::<f64>().sqrt();
        if (n - 1.0).abs() > 1e-6 {
            return Err(PyValueError::new_err(format!(
                "q[3:7] is the base quaternion (x, y, z, w) and must have unit norm, got norm {n}"
            )));
        }
        Ok(q)
    }

    fn v<'a>(
        &self,
        name: &str,
        v: &'a PyArrayLikeDyn<'_, f64, AllowTypeChange>,
    ) -> PyResult<Cow<'a, [f64]>> {
        vector(name, v, self.robot.nv)
    }

    fn link(&self, link: &str) -> PyResult<usize> {
        self.robot.link_index(link).map_err(|_| {
            let names: Vec<&str> = self.robot.links.iter().map(|l| l.name.as_str()).collect();
            PyValueError::new_err(format!(
                "unknown link {link:?}; links: {}",
                names.join(", ")
            ))
        })
    }

    fn point(point: Option<PyArrayLikeDyn<'_, f64, AllowTypeChange>>) -> PyResult<Vector3<f64>> {
        match point {
            None => Ok(Vector3::zeros()),
            Some(p) => Ok(Vector3::from_column_slice(&vector("point", &p, 3)?)),
        }
    }
}

#[pymethods]
impl PyRobot {
    /// Loads a URDF file; the root link becomes a floating base.
    #[staticmethod]
    fn from_urdf(path: std::path::PathBuf) -> PyResult<Self> {
        let path = path.to_string_lossy().into_owned();
        Ok(PyRobot::new(
            CoreRobot::from_urdf_file(&path).map_err(model_err)?,
        ))
    }

    /// Builds a robot from URDF text.
    #[staticmethod]
    fn from_urdf_string(text: &str) -> PyResult<Self> {
        Ok(PyRobot::new(
            CoreRobot::from_urdf_str(text).map_err(model_err)?,
        ))
    }

    /// The shipped geta humanoid, with ``feet="flat"`` or ``"geta"``. With ``urdf_path`` (the
    /// copy the Python package ships) the model is loaded from that file, which ``urdf_path``
    /// then names; without it, from the URDF compiled into the library.
    #[staticmethod]
    #[pyo3(signature = (feet = "flat", urdf_path = None))]
    fn humanoid(feet: &str, urdf_path: Option<std::path::PathBuf>) -> PyResult<Self> {
        let feet = Feet::parse(feet).map_err(model_err)?;
        let robot = match urdf_path {
            Some(path) => CoreRobot::from_urdf_file(&path.to_string_lossy()).map_err(model_err)?,
            None => humanoid::humanoid(feet),
        };
        Ok(PyRobot::new(robot))
    }

    #[getter]
    fn nq(&self) -> usize {
        self.robot.nq
    }

    #[getter]
    fn nv(&self) -> usize {
        self.robot.nv
    }

    #[getter]
    fn name(&self) -> &str {
        &self.robot.name
    }

    #[getter]
    fn urdf_path(&self) -> Option<&str> {
        self.robot.urdf_path.as_deref()
    }

    /// Actuated joints in ``q[7:]`` / ``v[6:]`` order.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.robot.joint_names().map(str::to_string).collect()
    }

    #[getter]
    fn link_names(&self) -> Vec<String> {
        self.robot.links.iter().map(|l| l.name.clone()).collect()
    }

    #[getter]
    fn total_mass(&self) -> f64 {
        self.robot.total_mass()
    }

    /// Position limits ``(lower, upper)`` of the actuated joints (infinite when absent).
    #[getter]
    fn joint_limits<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let lo: Vec<f64> = self.robot.joints.iter().map(|j| j.limits.lower).collect();
        let hi: Vec<f64> = self.robot.joints.iter().map(|j| j.limits.upper).collect();
        (PyArray1::from_vec(py, lo), PyArray1::from_vec(py, hi))
    }

    /// Effort limits of the actuated joints (N m or N; infinite when absent).
    #[getter]
    fn effort_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(
            py,
            self.robot.joints.iter().map(|j| j.limits.effort).collect(),
        )
    }

    /// The neutral configuration: base at the origin, identity orientation, joints at zero.
    fn neutral<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.robot.neutral())
    }

    /// The joint-space mass matrix M(q), shape (nv, nv).
    fn mass_matrix<'py>(
        &mut self,
        py: Python<'py>,
        q: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = self.q(&q)?;
        Ok(matrix(py, dynamics::crba(&self.robot, &mut self.data, &q)))
    }

    /// The bias forces c(q, v) (Coriolis, centrifugal, gravity), shape (nv,).
    fn nonlinear_effects<'py>(
        &mut self,
        py: Python<'py>,
        q: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
        v: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.q(&q)?;
        let v = self.v("v", &v)?;
        let c = dynamics::nonlinear_effects(&self.robot, &mut self.data, &q, &v);
        Ok(PyArray1::from_slice(py, c.as_slice()))
    }

    /// RNEA: tau = M(q) a + c(q, v), shape (nv,); tau[:6] is the base wrench in the base frame.
    fn inverse_dynamics<'py>(
        &mut self,
        py: Python<'py>,
        q: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
        v: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
        a: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.q(&q)?;
        let v = self.v("v", &v)?;
        let a = self.v("a", &a)?;
        let t = dynamics::rnea(&self.robot, &mut self.data, &q, &v, &a);
        Ok(PyArray1::from_slice(py, t.as_slice()))
    }

    /// ABA: the acceleration under generalized forces tau, shape (nv,).
    fn forward_dynamics<'py>(
        &mut self,
        py: Python<'py>,
        q: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
        v: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
        tau: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.q(&q)?;
        let v = self.v("v", &v)?;
        let tau = self.v("tau", &tau)?;
        let a = dynamics::aba(&self.robot, &mut self.data, &q, &v, &tau);
        Ok(PyArray1::from_slice(py, a.as_slice()))
    }

    /// The (6, nv) Jacobian of ``point`` (link frame, default the origin) on ``link``: rows 0-2
    /// give the point's velocity, rows 3-5 the link's angular velocity, in world axes.
    #[pyo3(signature = (q, link, point = None))]
    fn jacobian<'py>(
        &mut self,
        py: Python<'py>,
        q: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
        link: &str,
        point: Option<PyArrayLikeDyn<'py, f64, AllowTypeChange>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = self.q(&q)?;
        let l = self.link(link)?;
        let p = Self::point(point)?;
        Ok(matrix(
            py,
            dynamics::jacobian(&self.robot, &mut self.data, &q, l, &p),
        ))
    }

    /// ``Jdot(q, v) v`` of :meth:`jacobian`: the point's acceleration and the link's angular
    /// acceleration (world axes) when the generalized acceleration is zero, shape (6,).
    #[pyo3(signature = (q, v, link, point = None))]
    fn jacobian_dot_v<'py>(
        &mut self,
        py: Python<'py>,
        q: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
        v: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
        link: &str,
        point: Option<PyArrayLikeDyn<'py, f64, AllowTypeChange>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.q(&q)?;
        let v = self.v("v", &v)?;
        let l = self.link(link)?;
        let p = Self::point(point)?;
        let a = dynamics::jdot_qdot(&self.robot, &mut self.data, &q, &v, l, &p);
        Ok(PyArray1::from_slice(py, a.as_slice()))
    }

    /// The whole-body centre of mass in the world frame, shape (3,).
    fn com<'py>(
        &mut self,
        py: Python<'py>,
        q: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.q(&q)?;
        let c = dynamics::center_of_mass(&self.robot, &mut self.data, &q);
        Ok(PyArray1::from_slice(py, c.as_slice()))
    }

    /// The (3, nv) Jacobian of the centre of mass.
    fn com_jacobian<'py>(
        &mut self,
        py: Python<'py>,
        q: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = self.q(&q)?;
        Ok(matrix(
            py,
            dynamics::com_jacobian(&self.robot, &mut self.data, &q),
        ))
    }

    /// The (6, nv) centroidal momentum matrix: ``A_G(q) v`` is the linear momentum and the
    /// angular momentum about the centre of mass, in world axes.
    fn centroidal_momentum_matrix<'py>(
        &mut self,
        py: Python<'py>,
        q: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = self.q(&q)?;
        Ok(matrix(
            py,
            dynamics::centroidal_momentum_matrix(&self.robot, &mut self.data, &q),
        ))
    }

    /// The world pose of ``link`` as a 4 x 4 homogeneous matrix.
    fn link_pose<'py>(
        &mut self,
        py: Python<'py>,
        q: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
        link: &str,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = self.q(&q)?;
        let l = self.link(link)?;
        dynamics::forward_kinematics(&self.robot, &mut self.data, &q);
        let m = dynamics::link_pose(&self.robot, &self.data, l);
        let mut h = DMatrix::<f64>::identity(4, 4);
        h.view_mut((0, 0), (3, 3)).copy_from(&m.rotation);
        h.view_mut((0, 3), (3, 1)).copy_from(&m.translation);
        Ok(matrix(py, &h))
    }

    /// ``q`` in the layout of ``pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer())``:
    /// Pinocchio's joint order, and (cos, sin) for continuous joints.
    fn q_to_pinocchio<'py>(
        &self,
        py: Python<'py>,
        q: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.q(&q)?;
        let mut out = vec![0.0; self.robot.pinocchio_nq()];
        self.robot.q_to_pinocchio(&q, &mut out);
        Ok(PyArray1::from_vec(py, out))
    }

    /// ``v`` (or an acceleration or generalized force) in Pinocchio's layout; ``q`` is checked
    /// for shape only, since both use the base-frame twist.
    fn v_to_pinocchio<'py>(
        &self,
        py: Python<'py>,
        q: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
        v: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.q(&q)?;
        let v = self.v("v", &v)?;
        let mut out = vec![0.0; self.robot.nv];
        self.robot.v_to_pinocchio(&v, &mut out);
        Ok(PyArray1::from_vec(py, out))
    }

    /// ``q (+) v dt``: integrates a constant generalized velocity (the base on SE(3)).
    fn integrate<'py>(
        &self,
        py: Python<'py>,
        q: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
        v: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
        dt: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.q(&q)?;
        let v = self.v("v", &v)?;
        if !dt.is_finite() {
            return Err(PyValueError::new_err(format!("dt = {dt} is not finite")));
        }
        let mut out = vec![0.0; self.robot.nq];
        self.robot.integrate(&q, &v, dt, &mut out);
        Ok(PyArray1::from_vec(py, out))
    }

    /// The sole under a foot link, from the bottom faces of its box collisions: a dict with
    /// ``corners`` (4 x 3, link frame: heel-right, heel-left, toe-left, toe-right),
    /// ``ankle_to_heel``, ``ankle_to_toe`` and ``ankle_height`` (m); ``None`` if the link has no box.
    fn sole<'py>(&self, py: Python<'py>, link: &str) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(sole) = self.robot.sole(self.link(link)?) else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        let corners: Vec<Vec<f64>> = sole.corners.iter().map(|c| c.as_slice().to_vec()).collect();
        d.set_item(
            "corners",
            PyArray2::from_vec2(py, &corners).expect("rows of 3"),
        )?;
        d.set_item("ankle_to_heel", sole.ankle_to_heel)?;
        d.set_item("ankle_to_toe", sole.ankle_to_toe)?;
        d.set_item("ankle_height", sole.ankle_height)?;
        Ok(Some(d))
    }

    fn __repr__(&self) -> String {
        format!(
            "Robot({:?}, nq={}, nv={}, joints={}, mass={:.3} kg)",
            self.robot.name,
            self.robot.nq,
            self.robot.nv,
            self.robot.joints.len(),
            self.robot.total_mass()
        )
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyRobot>()
}
