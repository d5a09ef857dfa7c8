//! Python face of step 1 of the motion tracker: `contact_forces` and its `ContactForces` result.
//! Inputs are validated here (shapes, finiteness, names) so no panic can reach Python, and the
//! solve runs with the GIL released.

use baselines::tracking::{self, ContactForces, ForceNorm, Method, Minimize};
use nalgebra::{DMatrix, Vector6};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArrayDyn};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// Forces, achieved wrench, residual and solver statistics of one step-1 solve.
#[pyclass(name = "ContactForces", module = "geta._native", frozen)]
pub struct PyContactForces {
    inner: ContactForces,
}

#[pymethods]
impl PyContactForces {
    /// Contact forces, shape (N, 3): (normal, tangent 1, tangent 2) per contact point.
    #[getter]
    fn forces<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let n = self.inner.forces.len() / 3;
        Array2::from_shape_vec((n, 3), self.inner.forces.clone())
            .expect("3N forces")
            .into_pyarray(py)
    }

    /// The achieved wrench G f, shape (6,).
    #[getter]
    fn wrench<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.wrench.as_slice())
    }

    /// ‖w − G f‖.
    #[getter]
    fn residual(&self) -> f64 {
        self.inner.residual
    }

    #[getter]
    fn iterations(&self) -> usize {
        self.inner.iterations
    }

    /// Seconds spent in the solver (measured in Rust, without the Python call overhead).
    #[getter]
    fn solve_time(&self) -> f64 {
        self.inner.solve_time
    }

    fn __repr__(&self) -> String {
        format!(
            "ContactForces(n_contacts={}, residual={:.3e}, iterations={}, solve_time={:.3e})",
            self.inner.forces.len() / 3,
            self.inner.residual,
            self.inner.iterations,
            self.inner.solve_time
        )
    }
}

fn value_error(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

fn as_f64_array<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<PyReadonlyArrayDyn<'py, f64>> {
    obj.extract::<PyReadonlyArrayDyn<'py, f64>>().map_err(|_| {
        pyo3::exceptions::PyTypeError::new_err(format!(
            "{name} must be a float64 numpy array (use numpy.asarray({name}, dtype=float))"
        ))
    })
}

/// Step 1 (4.14) of the tracker: contact forces in the friction cones that best produce the
/// wrench w.
#[pyfunction]
#[pyo3(signature = (G, w, mu, method="algorithm1", minimize=None, norm="normal"))]
#[allow(non_snake_case)]
fn contact_forces(
    py: Python<'_>,
    G: &Bound<'_, PyAny>,
    w: &Bound<'_, PyAny>,
    mu: &Bound<'_, PyAny>,
    method: &str,
    minimize: Option<&str>,
    norm: &str,
) -> PyResult<PyContactForces> {
    let method = match method {
        "algorithm1" => Method::Algorithm1,
        "clarabel" => Method::Clarabel,
        other => {
            return Err(value_error(format!(
                "method must be 'algorithm1' or 'clarabel', got {other:?}"
            )))
        }
    };
    let minimize = match minimize {
        None => Minimize::None,
        Some("sum") => Minimize::Sum,
        Some("max") => Minimize::Max,
        Some(other) => {
            return Err(value_error(format!(
                "minimize must be None, 'sum' or 'max', got {other:?}"
            )))
        }
    };
    let norm = match norm {
        "normal" => ForceNorm::Normal,
        "magnitude" => ForceNorm::Magnitude,
        other => {
            return Err(value_error(format!(
                "norm must be 'normal' (f1) or 'magnitude' (|f|), got {other:?}"
            )))
        }
    };
    let g_arr = as_f64_array(G, "G")?;
    let g_view = g_arr.as_array();
    let shape = g_view.shape();
    if shape.len() != 2 || shape[0] != 6 || shape[1] == 0 || shape[1] % 3 != 0 {
        return Err(value_error(format!(
            "G must have shape (6, 3N) with N >= 1 contact points, got {shape:?}"
        )));
    }
    let g = DMatrix::from_fn(6, shape[1], |r, c| g_view[[r, c]]);
    let w_arr = as_f64_array(w, "w")?;
    let w_view = w_arr.as_array();
    if w_view.shape() != [6] {
        return Err(value_error(format!(
            "w must have shape (6,), got {:?}",
            w_view.shape()
        )));
    }
    let w = Vector6::from_iterator(w_view.iter().copied());
    let mu: Vec<f64> = match mu.extract::<f64>() {
        Ok(v) => vec![v],
        Err(_) => {
            let arr = as_f64_array(mu, "mu")?;
            let view = arr.as_array();
            if view.ndim() != 1 {
                return Err(value_error(format!(
                    "mu must be a number or have shape ({},), got {:?}",
                    shape[1] / 3,
                    view.shape()
                )));
            }
            view.iter().copied().collect()
        }
    };
    let result = py.detach(move || tracking::contact_forces(&g, &w, &mu, norm, method, minimize));
    result
        .map(|inner| PyContactForces { inner })
        .map_err(|e| value_error(e.to_string()))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyContactForces>()?;
    m.add_function(wrap_pyfunction!(contact_forces, m)?)?;
    Ok(())
}
