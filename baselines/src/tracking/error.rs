//! Errors of the tracking solvers: bad input names the parameter and what is allowed.

use std::fmt;

#[derive(Clone, Debug, PartialEq)]
pub enum ContactError {
    /// An input has the wrong size.
    Shape {
        param: &'static str,
        expected: String,
        got: String,
    },
    /// An input value is outside its allowed range.
    Value { param: &'static str, reason: String },
    /// A linear system that must be positive definite or full rank is not.
    Singular { what: &'static str },
    /// The reference solver did not reach a solution.
    Solver { status: String },
}

impl ContactError {
    pub fn shape(param: &'static str, expected: impl Into<String>, got: impl Into<String>) -> Self {
        ContactError::Shape {
            param,
            expected: expected.into(),
            got: got.into(),
        }
    }

    pub fn value(param: &'static str, reason: impl Into<String>) -> Self {
        ContactError::Value {
            param,
            reason: reason.into(),
        }
    }
}

impl fmt::Display for ContactError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ContactError::Shape {
                param,
                expected,
                got,
            } => write!(f, "{param} must have shape {expected}, got {got}"),
            ContactError::Value { param, reason } => write!(f, "invalid {param}: {reason}"),
            ContactError::Singular { what } => {
                write!(f, "{what} is singular or not positive definite")
            }
            ContactError::Solver { status } => write!(f, "clarabel did not solve: {status}"),
        }
    }
}

impl std::error::Error for ContactError {}
