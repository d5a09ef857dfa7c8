//! The state observer of the balance loops (spec §4): a steady-state Kalman filter designed as the
//! dual LQR, and its exact discretization in the form that stays correct under actuator saturation.
//!
//! Design: F = P_o Cᵀ R_o⁻¹ with P_o the stabilizing solution of CARE(Aᵀ, Cᵀ, Q_o, R_o), i.e. the
//! Kalman–Bucy gain for process noise of intensity Q_o and measurement noise of intensity R_o. It
//! places eig(A − FC) in the open left half plane whenever (C, A) is detectable.
//!
//! Discretization: the observer x̂̇ = (A − FC)x̂ + Bu + Fy is driven by the *applied* input u and the
//! measurement y, both held over the step (ZOH):
//! x̂ₖ₊₁ = Φ x̂ₖ + Γ_u uₖ + Γ_y yₖ, [[Φ, Γ_u, Γ_y], [0, I, 0], [0, 0, I]] = expm([[A − FC, B, F], 0] Δt).
//! With u = −Kx̂ unclipped this is exactly spec (2.6) discretized (A_s = A − BK − FC, B_s = F); when the
//! actuator saturates it keeps modelling what the plant really received, which the A_s form does not.

use super::care::{lqr_named, Names};
use super::expm::discretize_zoh;
use super::{validate, ControlError};
use nalgebra::{DMatrix, DVector};

const DUAL: Names = Names {
    a: "A",
    b: "C",
    q: "Q_o",
    r: "R_o",
    pair: "(C, A) is not detectable (dual PBH test on (A^T, C^T))",
};

/// Steady-state Kalman gain F (n × p) for ẋ = Ax + w, y = Cx + v, cov(w) = Q_o, cov(v) = R_o.
pub fn kalman_gain(
    a: &DMatrix<f64>,
    c: &DMatrix<f64>,
    q_o: &DMatrix<f64>,
    r_o: &DMatrix<f64>,
) -> Result<DMatrix<f64>, ControlError> {
    let n = validate::square("A", a)?;
    if c.ncols() != n || c.nrows() == 0 {
        return Err(ControlError::Shape {
            name: "C",
            expected: format!("(p, {n}) with p >= 1"),
            got: c.shape(),
        });
    }
    let dual = lqr_named(&a.transpose(), &c.transpose(), q_o, r_o, DUAL)?;
    Ok(dual.k.transpose())
}

/// The discrete observer x̂ₖ₊₁ = Φ x̂ₖ + Γ_u uₖ + Γ_y yₖ.
#[derive(Clone, Debug)]
pub struct DiscreteObserver {
    pub phi: DMatrix<f64>,
    pub gamma_u: DMatrix<f64>,
    pub gamma_y: DMatrix<f64>,
}

impl DiscreteObserver {
    /// ZOH discretization of x̂̇ = (A − FC)x̂ + Bu + Fy over `dt`.
    pub fn new(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        c: &DMatrix<f64>,
        f: &DMatrix<f64>,
        dt: f64,
    ) -> Result<Self, ControlError> {
        let n = validate::square("A", a)?;
        if b.nrows() != n || b.ncols() == 0 {
            return Err(ControlError::Shape {
                name: "B",
                expected: format!("({n}, m) with m >= 1"),
                got: b.shape(),
            });
        }
        if c.ncols() != n || c.nrows() == 0 {
            return Err(ControlError::Shape {
                name: "C",
                expected: format!("(p, {n}) with p >= 1"),
                got: c.shape(),
            });
        }
        validate::shape("F", f, n, c.nrows())?;
        let m = b.ncols();
        let p = c.nrows();
        let mut inputs = DMatrix::<f64>::zeros(n, m + p);
        inputs.view_mut((0, 0), (n, m)).copy_from(b);
        inputs.view_mut((0, m), (n, p)).copy_from(f);
        let (phi, gamma) = discretize_zoh(&(a - f * c), &inputs, dt)?;
        Ok(DiscreteObserver {
            phi,
            gamma_u: gamma.columns(0, m).into_owned(),
            gamma_y: gamma.columns(m, p).into_owned(),
        })
    }

    /// x̂ₖ₊₁ into `next` (no allocation).
    pub fn step_into(
        &self,
        x_hat: &DVector<f64>,
        u: &DVector<f64>,
        y: &DVector<f64>,
        next: &mut DVector<f64>,
    ) {
        next.gemv(1.0, &self.phi, x_hat, 0.0);
        next.gemv(1.0, &self.gamma_u, u, 1.0);
        next.gemv(1.0, &self.gamma_y, y, 1.0);
    }
}
