//! `geta._native.Env`: one Rust env behind the gymnasium classes of `geta.envs`.

use crate::convert::{env_error, kwargs_to_config};
use env_core::env::Env;
use env_core::render::{
    Camera, Primitive, RenderError, Renderer, Scene, View, WorldFrame, EXPORT_ROW,
};
use nalgebra::{Point3, Vector3};
use numpy::{
    PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, ToPyArray,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Exported primitive rows `(n, 15)` and the camera target `(3,)`.
type SceneRows<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>);

#[pyclass(name = "Env", module = "geta._native")]
pub struct PyEnv {
    inner: Box<dyn Env>,
    info: Vec<f64>,
    /// Created by the first `render` call, and again when the frame size changes.
    canvas: Option<(Renderer, Scene)>,
}

impl PyEnv {
    fn observation<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        let out = PyArray1::<f32>::zeros(py, self.inner.spec().obs_dim(), false);
        // SAFETY: the array was just created here and no other reference to it exists yet.
        self.inner
            .observe(unsafe { out.as_slice_mut() }.expect("a new array is contiguous"));
        out
    }
}

#[pymethods]
impl PyEnv {
    #[new]
    #[pyo3(signature = (env_id, **kwargs))]
    fn new(env_id: &str, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let config = kwargs_to_config(kwargs)?;
        let inner = env_core::envs::make(env_id, &config).map_err(env_error)?;
        let info = vec![0.0; inner.spec().info_keys.len()];
        Ok(PyEnv {
            inner,
            info,
            canvas: None,
        })
    }

    #[getter]
    fn env_id(&self) -> &'static str {
        self.inner.spec().id
    }

    #[getter]
    fn obs_low<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        self.inner.spec().obs_low.to_pyarray(py)
    }

    #[getter]
    fn obs_high<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        self.inner.spec().obs_high.to_pyarray(py)
    }

    #[getter]
    fn action_dim(&self) -> usize {
        self.inner.spec().action_dim
    }

    #[getter]
    fn dt(&self) -> f64 {
        self.inner.spec().dt
    }

    /// Distance of the env's tracking camera from its target (m).
    #[getter]
    fn camera_distance(&self) -> f64 {
        self.inner.spec().camera_distance
    }

    #[getter]
    fn info_keys(&self) -> Vec<&'static str> {
        self.inner.spec().info_keys.clone()
    }

    /// Starts an episode and returns the first observation.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        self.inner.reset(seed).map_err(env_error)?;
        Ok(self.observation(py))
    }

    /// One control step: returns (observation, reward, terminated, truncated).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<(Bound<'py, PyArray1<f32>>, f64, bool, bool)> {
        let action = action
            .as_slice()
            .map_err(|_| PyValueError::new_err("action must be a contiguous array"))?;
        let inner = &mut self.inner;
        let outcome = py.detach(|| inner.step(action)).map_err(env_error)?;
        Ok((
            self.observation(py),
            outcome.reward,
            outcome.terminated,
            outcome.truncated,
        ))
    }

    /// The current state as an `height × width × 3` uint8 RGB frame, from the camera preset `camera`
    /// ("side", "front", "three_quarter"; the env's default if None), tracking the robot.
    #[pyo3(signature = (width=480, height=480, camera=None))]
    fn render<'py>(
        &mut self,
        py: Python<'py>,
        width: usize,
        height: usize,
        camera: Option<&str>,
    ) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let render_error = |e: RenderError| PyValueError::new_err(e.to_string());
        let view = camera.map(View::parse).transpose().map_err(render_error)?;
        let stale = self
            .canvas
            .as_ref()
            .is_none_or(|(r, _)| (r.width(), r.height()) != (width, height));
        if stale {
            self.canvas = Some((
                Renderer::new(width, height).map_err(render_error)?,
                Scene::new(Vector3::z()),
            ));
        }
        let (renderer, scene) = self.canvas.as_mut().expect("created above");
        let inner = &self.inner;
        let frame = py
            .detach(|| env_core::envs::render(inner.as_ref(), renderer, scene, view))
            .map_err(render_error)?;
        PyArray1::from_slice(py, frame).reshape([height, width, 3])
    }

    /// The current state as plain data, what `render` would draw: an `(n, 15)` float64 array of
    /// primitives (rows of `env_core::render::Primitive::export_row`) and the point the camera
    /// tracks, shape `(3,)`.
    fn scene<'py>(&self, py: Python<'py>) -> PyResult<SceneRows<'py>> {
        let mut scene = Scene::new(Vector3::z());
        let target = self.inner.draw(&mut scene);
        let mut rows = Vec::new();
        scene.export(&mut rows);
        let n = scene.primitives.len();
        Ok((
            PyArray1::from_vec(py, rows).reshape([n, EXPORT_ROW])?,
            PyArray1::from_slice(py, target.coords.as_slice()),
        ))
    }

    /// The info terms of the last step, as a dict of floats (`diverged` as a bool).
    fn info<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.inner.info(&mut self.info);
        let d = PyDict::new(py);
        for (k, v) in self.inner.spec().info_keys.iter().zip(&self.info) {
            if *k == "diverged" {
                d.set_item(k, *v != 0.0)?;
            } else {
                d.set_item(k, *v)?;
            }
        }
        Ok(d)
    }
}

/// Renders exported primitive rows (an `(n, 15)` array, e.g. one step of a recorded episode) from
/// the camera preset `camera` at `distance` from `target`, in a z-up world.
#[pyfunction]
#[pyo3(signature = (rows, target, width=480, height=480, camera="side", distance=4.5))]
fn render_rows<'py>(
    py: Python<'py>,
    rows: PyReadonlyArray2<'py, f64>,
    target: [f64; 3],
    width: usize,
    height: usize,
    camera: &str,
    distance: f64,
) -> PyResult<Bound<'py, PyArray3<u8>>> {
    let render_error = |e: RenderError| PyValueError::new_err(e.to_string());
    let rows = rows.as_array();
    let shape = rows.shape();
    if shape[1] != EXPORT_ROW {
        return Err(PyValueError::new_err(format!(
            "rows must have shape (n, {EXPORT_ROW}), got {shape:?}"
        )));
    }
    let mut scene = Scene::new(Vector3::z());
    for (i, row) in rows.outer_iter().enumerate() {
        let row: Vec<f64> = row.iter().copied().collect();
        if row[0] < 0.0 {
            continue; // padding of a recording whose steps have fewer primitives
        }
        let p = Primitive::from_row(&row)
            .map_err(|e| PyValueError::new_err(format!("rows[{i}]: {e}")))?;
        scene.push(p.shape, p.material);
    }
    let view = View::parse(camera).map_err(render_error)?;
    let cam = Camera::preset(view, Point3::from(target), distance, &WorldFrame::z_up())
        .map_err(render_error)?;
    let mut renderer = Renderer::new(width, height).map_err(render_error)?;
    let frame = py
        .detach(|| renderer.render(&scene, &cam).map(|f| f.to_vec()))
        .map_err(render_error)?;
    PyArray1::from_vec(py, frame).reshape([height, width, 3])
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyEnv>()?;
    m.add_function(wrap_pyfunction!(render_rows, m)?)?;
    m.add("EXPORT_ROW", EXPORT_ROW)?;
    m.add("ENV_IDS", env_core::envs::ENV_IDS.to_vec())?;
    Ok(())
}
