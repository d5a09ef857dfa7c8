//! `geta._native`: the pyo3 face of env-core and baselines. Each `*_py.rs` file binds one area and
//! registers its classes and functions here.

use pyo3::prelude::*;

mod baselines_py;
mod batch;
mod control_py;
mod convert;
mod envs_py;
mod full_body_py;
mod gait_py;
mod mocap_py;
mod model_py;
mod tracker_policy_py;
mod tracking_py;
mod vector_py;
mod walk_py;

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    envs_py::register(m)?;
    model_py::register(m)?;
    control_py::register(m)?;
    tracking_py::register(m)?;
    mocap_py::register(m)?;
    vector_py::register(m)?;
    baselines_py::register(m)?;
    gait_py::register(m)?;
    tracker_policy_py::register(m)?;
    full_body_py::register(m)?;
    walk_py::register(m)?;
    Ok(())
}
