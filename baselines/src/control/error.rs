//! Typed errors of the control-design routines. Every message names the offending argument and
//! says what is allowed, so the Python layer can raise it as a `ValueError` unchanged.

use std::fmt;

#[derive(Clone, Debug, PartialEq)]
pub enum ControlError {
    /// A matrix argument has the wrong shape.
    Shape {
        name: &'static str,
        expected: String,
        got: (usize, usize),
    },
    /// A matrix argument contains NaN or infinity.
    NonFinite { name: &'static str },
    /// A weight that must be symmetric is not.
    NotSymmetric { name: &'static str, asymmetry: f64 },
    /// A weight is not positive (semi)definite as required.
    NotDefinite {
        name: &'static str,
        required: &'static str,
        min_eigenvalue: f64,
    },
    /// The pair (A, B) has an uncontrollable mode with Re λ ≥ 0.
    NotStabilizable {
        /// What failed, e.g. "(A, B) is not stabilizable" or its observer dual.
        pair: &'static str,
        eigenvalue_re: f64,
        eigenvalue_im: f64,
        pbh_sigma: f64,
    },
    /// The Hamiltonian has eigenvalues on (or numerically at) the imaginary axis, so no stabilizing
    /// solution exists (typically (Q, A) has an undetectable mode on the imaginary axis).
    NoStabilizingSolution { reason: String },
    /// A scalar argument is out of its allowed range.
    InvalidValue { name: &'static str, reason: String },
}

impl fmt::Display for ControlError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ControlError::Shape {
                name,
                expected,
                got,
            } => write!(
                f,
                "{name} must have shape {expected}, got ({}, {})",
                got.0, got.1
            ),
            ControlError::NonFinite { name } => {
                write!(f, "{name} must contain only finite numbers (no NaN or inf)")
            }
            ControlError::NotSymmetric { name, asymmetry } => write!(
                f,
                "{name} must be symmetric; max |{name} - {name}^T| relative to its norm is {asymmetry:.3e}"
            ),
            ControlError::NotDefinite {
                name,
                required,
                min_eigenvalue,
            } => write!(
                f,
                "{name} must be {required}; its smallest eigenvalue is {min_eigenvalue:.6e}"
            ),
            ControlError::NotStabilizable {
                pair,
                eigenvalue_re,
                eigenvalue_im,
                pbh_sigma,
            } => write!(
                f,
                "{pair}: the mode λ = {eigenvalue_re:.6}{eigenvalue_im:+.6}j of A \
                 (Re λ ≥ 0) is uncontrollable (PBH: min singular value of [A - λI, B] is {pbh_sigma:.3e})"
            ),
            ControlError::NoStabilizingSolution { reason } => {
                write!(f, "the Riccati equation has no stabilizing solution: {reason}")
            }
            ControlError::InvalidValue { name, reason } => write!(f, "invalid {name}: {reason}"),
        }
    }
}

impl std::error::Error for ControlError {}
