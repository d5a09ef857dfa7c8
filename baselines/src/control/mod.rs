//! Linear control design on nalgebra: the continuous algebraic Riccati equation and LQR, the matrix
//! exponential and ZOH discretization, and the dual-LQR (steady-state Kalman) observer.

mod care;
mod error;
mod expm;
mod observer;
mod validate;

pub use care::{lqr, solve_care, sorted_eigenvalues, Lqr};
pub use error::ControlError;
pub use expm::{discretize_zoh, expm};
pub use observer::{kalman_gain, DiscreteObserver};
