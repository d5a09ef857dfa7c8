//! Python face of `env_core::mocap`: the `Motion` class and the loaders behind `geta.mocap`.
//! Every failure is a `ValueError` whose message names the file, line and problem (or the
//! parameter); arrays are float64 numpy arrays, quaternions (w, x, y, z).

use std::path::Path;

use env_core::mocap::{
    self, asf::AmcOptions, bvh::BvhOptions, clips, BalanceOptions, ContactOptions,
    CorrectionOptions, JointMap, LoadOptions, MocapError, Motion, Pose, PoseRates, Reference,
    RetargetOptions,
};
use nalgebra::{UnitQuaternion, Vector3};
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// `(q, v, a)` of every frame and at one time, as numpy arrays.
type Frames<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
);
type State<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
);

/// A root vector (3,) and a per-joint array (J, n), as numpy arrays.
type RootAndJoints<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray2<f64>>);

fn err(e: MocapError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn vec3s(v: &[Vector3<f64>]) -> Array2<f64> {
    Array2::from_shape_fn((v.len(), 3), |(i, c)| v[i][c])
}

fn quats(q: &[UnitQuaternion<f64>]) -> Array2<f64> {
    Array2::from_shape_fn((q.len(), 4), |(i, c)| {
        let q = &q[i];
        [q.w, q.i, q.j, q.k][c]
    })
}

/// A motion clip: a skeleton of named joints and frames at a fixed frame time, in metres and geta's
/// axes (x forward, y left, z up). Rotations are local (in the parent joint's frame; the root's in
/// the world), as (w, x, y, z) quaternions.
#[pyclass(name = "Motion", module = "geta._native", frozen)]
pub struct PyMotion {
    inner: Motion,
}

impl PyMotion {
    fn contact_options(height_tol: f64, speed_tol: f64) -> ContactOptions {
        ContactOptions {
            height_tol,
            speed_tol,
        }
    }
}

#[pymethods]
impl PyMotion {
    #[getter]
    fn name(&self) -> &str {
        self.inner.name()
    }

    /// Seconds between frames.
    #[getter]
    fn frame_time(&self) -> f64 {
        self.inner.frame_time()
    }

    /// Seconds from the first to the last frame: (num_frames − 1) · frame_time.
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration()
    }

    #[getter]
    fn num_frames(&self) -> usize {
        self.inner.num_frames()
    }

    #[getter]
    fn num_joints(&self) -> usize {
        self.inner.num_joints()
    }

    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.inner.skeleton().names().map(str::to_string).collect()
    }

    /// Parent joint index of each joint; −1 for the root.
    #[getter]
    fn parents(&self) -> Vec<i64> {
        self.inner
            .skeleton()
            .joints
            .iter()
            .map(|j| j.parent.map_or(-1, |p| p as i64))
            .collect()
    }

    /// Rest offsets of each joint in its parent's frame, shape (J, 3), metres.
    #[getter]
    fn offsets<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let o: Vec<Vector3<f64>> = self
            .inner
            .skeleton()
            .joints
            .iter()
            .map(|j| j.offset)
            .collect();
        vec3s(&o).into_pyarray(py)
    }

    /// Names of the feet that contact detection uses, e.g. ["left", "right"].
    #[getter]
    fn feet(&self) -> Vec<String> {
        self.inner.feet().iter().map(|f| f.name.clone()).collect()
    }

    /// Root positions of every frame, shape (F, 3).
    fn root_positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        vec3s(self.inner.root_positions()).into_pyarray(py)
    }

    /// Local rotations of every frame, shape (F, J, 4).
    fn rotations<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f64>> {
        let (nf, nj) = (self.inner.num_frames(), self.inner.num_joints());
        let r = self.inner.rotations();
        Array3::from_shape_fn((nf, nj, 4), |(k, j, c)| {
            let q = &r[k * nj + j];
            [q.w, q.i, q.j, q.k][c]
        })
        .into_pyarray(py)
    }

    /// Global joint positions of every frame, shape (F, J, 3).
    fn frame_positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f64>> {
        let (nf, nj) = (self.inner.num_frames(), self.inner.num_joints());
        let p = self.inner.frame_positions();
        Array3::from_shape_fn((nf, nj, 3), |(k, j, c)| p[k * nj + j][c]).into_pyarray(py)
    }

    /// The pose at time t (s, clamped to [0, duration]): (root position (3,), local rotations (J, 4)).
    fn sample<'py>(&self, py: Python<'py>, t: f64) -> PyResult<RootAndJoints<'py>> {
        let mut pose = Pose::identity(self.inner.num_joints());
        self.inner.sample_into(t, &mut pose).map_err(err)?;
        Ok((
            PyArray1::from_slice(py, pose.root_position.as_slice()),
            quats(&pose.rotations).into_pyarray(py),
        ))
    }

    /// Global joint positions at time t, shape (J, 3).
    fn positions<'py>(&self, py: Python<'py>, t: f64) -> PyResult<Bound<'py, PyArray2<f64>>> {
        Ok(vec3s(&self.inner.positions(t).map_err(err)?).into_pyarray(py))
    }

    /// Finite-difference velocities at t: (root linear velocity (3,), world frame; angular
    /// velocities (J, 3), each in its joint's own frame).
    fn velocities<'py>(&self, py: Python<'py>, t: f64) -> PyResult<RootAndJoints<'py>> {
        let mut r = PoseRates::zeros(self.inner.num_joints());
        self.inner.rates_into(t, false, &mut r).map_err(err)?;
        Ok((
            PyArray1::from_slice(py, r.root_linear.as_slice()),
            vec3s(&r.angular).into_pyarray(py),
        ))
    }

    /// Finite-difference accelerations at t, in the frames of `velocities`.
    fn accelerations<'py>(&self, py: Python<'py>, t: f64) -> PyResult<RootAndJoints<'py>> {
        let mut r = PoseRates::zeros(self.inner.num_joints());
        self.inner.rates_into(t, true, &mut r).map_err(err)?;
        Ok((
            PyArray1::from_slice(py, r.root_linear.as_slice()),
            vec3s(&r.angular).into_pyarray(py),
        ))
    }

    /// The frames from start to end seconds (rounded to frames) as a new Motion starting at t = 0.
    fn subclip(&self, start: f64, end: f64) -> PyResult<PyMotion> {
        Ok(PyMotion {
            inner: self.inner.subclip(start, end).map_err(err)?,
        })
    }

    /// The floor height of the clip (m) under the feet's mean position. The floor is a plane fitted
    /// to the planted feet and lowered to the lowest foot marker (see `env_core::mocap::contact`).
    #[getter]
    fn floor_height(&self) -> PyResult<f64> {
        Ok(self
            .inner
            .contacts(&ContactOptions::default())
            .map_err(err)?
            .floor_height)
    }

    /// Per-frame contact state of each foot: {foot name: int8 array (F,)} with codes
    /// 0 none, 1 point, 2 edge, 3 face (`geta.mocap.CONTACT_STATES[code]`).
    #[pyo3(signature = (height_tol = 0.03, speed_tol = 0.3))]
    fn contacts<'py>(
        &self,
        py: Python<'py>,
        height_tol: f64,
        speed_tol: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let c = self
            .inner
            .contacts(&Self::contact_options(height_tol, speed_tol))
            .map_err(err)?;
        let d = PyDict::new(py);
        let (nf, nfeet) = (self.inner.num_frames(), c.num_feet());
        for (f, foot) in c.feet.iter().enumerate() {
            let codes = Array1::from_shape_fn(nf, |k| c.states[k * nfeet + f] as u8 as i8);
            d.set_item(&foot.name, codes.into_pyarray(py))?;
        }
        Ok(d)
    }

    /// The reference trajectory of this motion on a robot (`"geta"`, `"geta_feet"` or a URDF path
    /// with the humanoid's link names), as `geta/MocapTrack-v0` tracks it; see `Reference`.
    /// `balance` runs the balance filter (the pelvis moved so the demanded centre of pressure
    /// stays 2 cm inside the support; `MocapTrack-v0`'s `balance_reference`).
    #[pyo3(signature = (robot = "geta", balance = true))]
    fn retarget(&self, py: Python<'_>, robot: &str, balance: bool) -> PyResult<PyReference> {
        let r = env_core::envs::tracking_robot(robot)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let options = RetargetOptions {
            balance: balance.then(BalanceOptions::default),
            ..RetargetOptions::default()
        };
        let inner = py
            .detach(|| mocap::retarget(&self.inner, &r, &JointMap::geta(), &options))
            .map_err(err)?;
        Ok(PyReference {
            inner,
            nq: r.nq,
            nv: r.nv,
            robot: r,
        })
    }

    /// A copy whose planted feet neither slide nor sink (contacts detected with the given
    /// thresholds; the leg chains re-solved by two-bone IK, the rest unchanged).
    #[pyo3(signature = (height_tol = 0.03, speed_tol = 0.3, blend_time = 0.2))]
    fn correct_feet(&self, height_tol: f64, speed_tol: f64, blend_time: f64) -> PyResult<PyMotion> {
        let c = self
            .inner
            .contacts(&Self::contact_options(height_tol, speed_tol))
            .map_err(err)?;
        let inner = self
            .inner
            .correct_feet(&c, &CorrectionOptions { blend_time })
            .map_err(err)?;
        Ok(PyMotion { inner })
    }

    fn __repr__(&self) -> String {
        format!(
            "Motion({:?}, num_frames={}, frame_time={}, num_joints={})",
            self.inner.name(),
            self.inner.num_frames(),
            self.inner.frame_time(),
            self.inner.num_joints()
        )
    }
}

/// Loads a shipped clip by name.
#[pyfunction]
fn mocap_load_clip(name: &str) -> PyResult<PyMotion> {
    Ok(PyMotion {
        inner: clips::load(name).map_err(err)?,
    })
}

/// Loads a motion file (.bvh, .amc with its .asf, DeepMimic .txt/.json).
#[pyfunction]
#[pyo3(signature = (path, length_unit = None, drop_first_frame = None, frame_time = None))]
fn mocap_load_file(
    path: &str,
    length_unit: Option<f64>,
    drop_first_frame: Option<bool>,
    frame_time: Option<f64>,
) -> PyResult<PyMotion> {
    let options = LoadOptions {
        bvh: BvhOptions {
            length_unit,
            drop_first_frame,
        },
        amc: AmcOptions { frame_time },
    };
    Ok(PyMotion {
        inner: mocap::load_with(Path::new(path), &options).map_err(err)?,
    })
}

/// A retarget: `q_ref(t)` in the robot's `q` layout (see `geta.model`), `v_ref`, `a_ref` by
/// finite differences, and each foot's contact state (`Motion.retarget`; the conventions are
/// those of Rust's `env_core::mocap::retarget`).
#[pyclass(name = "Reference", module = "geta._native", frozen)]
pub struct PyReference {
    inner: Reference,
    nq: usize,
    nv: usize,
    /// The robot it was retargeted onto, for its dynamics.
    robot: env_core::model::Robot,
}

#[pymethods]
impl PyReference {
    #[getter]
    fn name(&self) -> &str {
        self.inner.name()
    }

    /// Seconds between frames.
    #[getter]
    fn frame_time(&self) -> f64 {
        self.inner.frame_time()
    }

    /// `(num_frames − 1) · frame_time` (s).
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration()
    }

    #[getter]
    fn num_frames(&self) -> usize {
        self.inner.num_frames()
    }

    /// Robot length over mocap length (leg lengths).
    #[getter]
    fn scale(&self) -> f64 {
        self.inner.scale()
    }

    /// Frame configurations, velocities and accelerations: (F, nq), (F, nv), (F, nv).
    fn frames<'py>(&self, py: Python<'py>) -> Frames<'py> {
        let nf = self.inner.num_frames();
        let q = Array2::from_shape_fn((nf, self.nq), |(k, i)| self.inner.frame(k).0[i]);
        let v = Array2::from_shape_fn((nf, self.nv), |(k, i)| self.inner.frame(k).1[i]);
        let a = Array2::from_shape_fn((nf, self.nv), |(k, i)| self.inner.frame(k).2[i]);
        (q.into_pyarray(py), v.into_pyarray(py), a.into_pyarray(py))
    }

    /// `(q, v, a)` at time `t` (clamped to the clip), interpolated between frames.
    fn sample<'py>(&self, py: Python<'py>, t: f64) -> PyResult<State<'py>> {
        if !t.is_finite() {
            return Err(PyValueError::new_err(format!("t must be finite, got {t}")));
        }
        let (q, v, a) = self.inner.sample(t);
        Ok((q.into_pyarray(py), v.into_pyarray(py), a.into_pyarray(py)))
    }

    /// Contact codes of the left and right foot at time `t` (nearest frame; 0 none, 1 point,
    /// 2 edge, 3 face, `geta.mocap.CONTACT_STATES[code]`).
    fn contacts(&self, t: f64) -> Vec<u8> {
        self.inner.contacts(t).iter().map(|&c| c as u8).collect()
    }

    /// What each frame asks of the ground, from the reference's centroidal momentum rate: a dict
    /// of `com` (F, 3), the demanded centre of pressure `cop` (F, 2; NaN where the motion needs
    /// no upward force), `normal_force` (F,; over the robot's weight) and `distance` (F,; the
    /// COP's signed distance in m to the support of the sole corners lower than `support_height`,
    /// positive outside, inf without support).
    #[pyo3(signature = (support_height = 0.005))]
    fn demands<'py>(&self, py: Python<'py>, support_height: f64) -> PyResult<Bound<'py, PyDict>> {
        if !(support_height.is_finite() && support_height > 0.0) {
            return Err(PyValueError::new_err(format!(
                "support_height must be a finite height > 0 m, got {support_height}"
            )));
        }
        let d = py
            .detach(|| self.inner.demands(&self.robot, support_height))
            .map_err(err)?;
        let nf = d.len();
        let out = PyDict::new(py);
        out.set_item(
            "com",
            Array2::from_shape_fn((nf, 3), |(k, i)| d[k].com[i]).into_pyarray(py),
        )?;
        out.set_item(
            "cop",
            Array2::from_shape_fn((nf, 2), |(k, i)| d[k].cop.map_or(f64::NAN, |p| p[i]))
                .into_pyarray(py),
        )?;
        out.set_item(
            "normal_force",
            Array1::from_shape_fn(nf, |k| d[k].normal_force).into_pyarray(py),
        )?;
        out.set_item(
            "distance",
            Array1::from_shape_fn(nf, |k| d[k].distance).into_pyarray(py),
        )?;
        Ok(out)
    }
}

/// (name, description) of every shipped clip.
#[pyfunction]
fn mocap_clips() -> Vec<(&'static str, &'static str)> {
    clips::CLIPS
        .iter()
        .map(|c| (c.name, c.description))
        .collect()
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyMotion>()?;
    m.add_class::<PyReference>()?;
    m.add_function(wrap_pyfunction!(mocap_load_clip, m)?)?;
    m.add_function(wrap_pyfunction!(mocap_load_file, m)?)?;
    m.add_function(wrap_pyfunction!(mocap_clips, m)?)?;
    Ok(())
}
