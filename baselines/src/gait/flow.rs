//! The single-support closed loop x(t) = e^{(A−BK)t} x0 (3.7), with the rows the optimizer needs.

use super::{GaitConfig, GaitError};
use crate::control::{expm, lqr};
use env_core::sim::models::impact::FlatState;
use env_core::sim::models::{FlatFoot, PlanarModel};
use nalgebra::{DMatrix, SMatrix, SVector};

pub type Mat8 = SMatrix<f64, 8, 8>;

fn fixed<const R: usize, const C: usize>(m: &DMatrix<f64>) -> SMatrix<f64, R, C> {
    SMatrix::from_iterator(m.iter().copied())
}

/// The LQR loop of the nominal flat-foot model and its flow over one step.
#[derive(Clone, Debug)]
pub struct ClosedLoop {
    pub a: Mat8,
    pub b: SMatrix<f64, 8, 2>,
    pub gain: SMatrix<f64, 2, 8>,
    pub a_cl: Mat8,
    pub period: f64,
    /// Φ(T) = e^{(A−BK)T}.
    pub phi: Mat8,
    /// Grid times of (3.33) and a2(t)ᵀ, the θ1 row of Φ(t), at each.
    pub grid_times: Vec<f64>,
    pub theta1_rows: Vec<SVector<f64, 8>>,
    /// W = ∫₀ᵀ Φ(t)ᵀ k kᵀ Φ(t) dt with kᵀ the ankle-torque row of K: x0ᵀ W x0 = ∫ τ² dt.
    pub torque_gramian: Mat8,
}

impl ClosedLoop {
    pub fn new(config: &GaitConfig) -> Result<Self, GaitError> {
        config.validate()?;
        let (a, b) = FlatFoot::new(config.impact.model).state_space();
        let design = lqr(&a, &b, &config.lqr_q, &config.lqr_r)?;
        Self::from_gain(&a, &b, &design.k, config.period, config.grid)
    }

    pub fn from_gain(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        k: &DMatrix<f64>,
        period: f64,
        grid: usize,
    ) -> Result<Self, GaitError> {
        let a_cl = a - b * k;
        let phi: Mat8 = fixed(&expm(&(&a_cl * period))?);
        // Φ(t_k) by repeated multiplication with one exact step keeps the grid consistent with Φ(T).
        let step = fixed::<8, 8>(&expm(&(&a_cl * (period / (grid - 1) as f64)))?);
        let mut grid_times = Vec::with_capacity(grid);
        let mut theta1_rows = Vec::with_capacity(grid);
        let mut phi_t = Mat8::identity();
        for i in 0..grid {
            grid_times.push(period * i as f64 / (grid - 1) as f64);
            theta1_rows.push(phi_t.row(1).transpose());
            phi_t = step * phi_t;
        }
        // ∫₀ᵀ Φᵀ C Φ dt = W∞ − Φ(T)ᵀ W∞ Φ(T), with A_clᵀ W∞ + W∞ A_cl + C = 0 (A_cl is Hurwitz). A
        // Van Loan exponential would need e^{+|λ|T} of the fast poles and lose every digit.
        let k0: SVector<f64, 8> = SVector::from_iterator(k.row(0).iter().copied());
        let c = k0 * k0.transpose();
        let a8: Mat8 = fixed(&a_cl);
        let id = Mat8::identity();
        let kron = DMatrix::from_fn(64, 64, |r, q| {
            // vec(AᵀW + WA) = (I ⊗ Aᵀ + Aᵀ ⊗ I) vec(W), column-major vec.
            let (i, j) = (r % 8, r / 8);
            let (k, l) = (q % 8, q / 8);
            id[(j, l)] * a8[(k, i)] + a8[(l, j)] * id[(i, k)]
        });
        let rhs = DMatrix::from_iterator(64, 1, c.iter().map(|v| -v));
        let w_inf = kron.lu().solve(&rhs).ok_or(GaitError::Solver {
            status: "singular Lyapunov system (the closed loop is not Hurwitz)".into(),
        })?;
        let w_inf: Mat8 = SMatrix::from_iterator(w_inf.iter().copied());
        let gramian: Mat8 = w_inf - phi.transpose() * w_inf * phi;
        Ok(ClosedLoop {
            a: fixed(a),
            b: fixed(b),
            gain: fixed(k),
            a_cl: fixed(&a_cl),
            period,
            phi,
            grid_times,
            theta1_rows,
            torque_gramian: (gramian + gramian.transpose()) * 0.5,
        })
    }

    /// Φ(t) = e^{(A−BK)t}.
    pub fn transition(&self, t: f64) -> Result<Mat8, GaitError> {
        let m = DMatrix::from_iterator(8, 8, self.a_cl.iter().map(|v| v * t));
        Ok(fixed(&expm(&m)?))
    }

    /// x(T) from x0.
    pub fn final_state(&self, x0: &FlatState) -> FlatState {
        self.phi * x0
    }

    /// The energy estimate of one step: ∫₀ᵀ τ² dt (N² m² s) of the ankle torque τ = −kᵀx, the limit
    /// of the dissertation's "squared sum of ankle torques at every time step" times the step.
    pub fn energy(&self, x0: &FlatState) -> f64 {
        x0.dot(&(self.torque_gramian * x0))
    }

    /// The input u = −Kx.
    pub fn input(&self, x: &FlatState) -> SVector<f64, 2> {
        -(self.gain * x)
    }

    /// `n + 1` samples of the step from x0, at t = kT/n.
    pub fn trajectory(&self, x0: &FlatState, n: usize) -> Result<Vec<FlatState>, GaitError> {
        let step = self.transition(self.period / n.max(1) as f64)?;
        let mut x = *x0;
        let mut out = Vec::with_capacity(n + 1);
        out.push(x);
        for _ in 0..n {
            x = step * x;
            out.push(x);
        }
        Ok(out)
    }
}
