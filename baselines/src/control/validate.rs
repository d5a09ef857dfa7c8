//! Argument checks shared by the design routines: shapes, finiteness, symmetry, definiteness.

use super::ControlError;
use nalgebra::{DMatrix, SymmetricEigen};

/// Relative asymmetry that is accepted (and removed by symmetrizing) for weight matrices.
const SYMMETRY_TOL: f64 = 1e-10;

pub(crate) fn finite(name: &'static str, m: &DMatrix<f64>) -> Result<(), ControlError> {
    if m.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(ControlError::NonFinite { name })
    }
}

pub(crate) fn shape(
    name: &'static str,
    m: &DMatrix<f64>,
    rows: usize,
    cols: usize,
) -> Result<(), ControlError> {
    if m.shape() == (rows, cols) {
        finite(name, m)
    } else {
        Err(ControlError::Shape {
            name,
            expected: format!("({rows}, {cols})"),
            got: m.shape(),
        })
    }
}

pub(crate) fn square(name: &'static str, m: &DMatrix<f64>) -> Result<usize, ControlError> {
    let (r, c) = m.shape();
    if r == c && r > 0 {
        finite(name, m)?;
        Ok(r)
    } else {
        Err(ControlError::Shape {
            name,
            expected: "(n, n) with n >= 1".into(),
            got: (r, c),
        })
    }
}

fn max_abs(m: &DMatrix<f64>) -> f64 {
    m.iter().fold(0.0, |acc, v| acc.max(v.abs()))
}

/// Checks symmetry and definiteness of a weight and returns its exactly symmetric part.
/// `strict` asks for positive definite, otherwise positive semidefinite.
pub(crate) fn weight(
    name: &'static str,
    m: &DMatrix<f64>,
    strict: bool,
) -> Result<DMatrix<f64>, ControlError> {
    let scale = max_abs(m);
    let asymmetry = max_abs(&(m - m.transpose()));
    if asymmetry > SYMMETRY_TOL * scale {
        return Err(ControlError::NotSymmetric {
            name,
            asymmetry: asymmetry / scale,
        });
    }
    let sym = (m + m.transpose()) * 0.5;
    let min_eig = SymmetricEigen::new(sym.clone())
        .eigenvalues
        .iter()
        .fold(f64::INFINITY, |acc, &v| acc.min(v));
    let n = m.nrows() as f64;
    let tol = n * f64::EPSILON * scale * 16.0;
    let ok = if strict {
        min_eig > tol
    } else {
        min_eig >= -tol
    };
    if ok {
        Ok(sym)
    } else {
        Err(ControlError::NotDefinite {
            name,
            required: if strict {
                "symmetric positive definite"
            } else {
                "symmetric positive semidefinite"
            },
            min_eigenvalue: min_eig,
        })
    }
}

pub(crate) fn positive_dt(dt: f64) -> Result<(), ControlError> {
    if dt.is_finite() && dt > 0.0 {
        Ok(())
    } else {
        Err(ControlError::InvalidValue {
            name: "dt",
            reason: format!("must be a finite number > 0, got {dt}"),
        })
    }
}
