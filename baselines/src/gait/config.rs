//! The gait problem's parameters and errors.

use crate::control::ControlError;
use env_core::env::{require_positive, EnvError};
use env_core::sim::models::impact::{ImpactError, ImpactParams};
use nalgebra::{DMatrix, DVector, Matrix2};
use std::f64::consts::FRAC_PI_2;
use std::f64::consts::FRAC_PI_4;
use std::fmt;

/// Everything that defines (3.35) besides the random starts.
#[derive(Clone, Debug, PartialEq)]
pub struct GaitConfig {
    /// The nominal model, friction and hip-mass choice of the collision model.
    pub impact: ImpactParams,
    /// Step period T (s) and desired mean rolling speed θ̇0^d (rad/s).
    pub period: f64,
    pub speed: f64,
    /// Ankle-to-heel and ankle-to-toe lengths of the sole (m): the contact bound of (3.33).
    pub heel_length: f64,
    pub toe_length: f64,
    /// W_P of (3.26).
    pub w_p: Matrix2<f64>,
    /// Points of the uniform time grid on [0, T] where (3.33) is enforced.
    pub grid: usize,
    /// Bounds on x_s0 = [θ0, θ1, θ2, l, θ̇0, θ̇1, θ̇2, l̇].
    pub lower: [f64; 8],
    pub upper: [f64; 8],
    /// LQR weights of the single-support loop.
    pub lqr_q: DMatrix<f64>,
    pub lqr_r: DMatrix<f64>,
}

impl Default for GaitConfig {
    fn default() -> Self {
        let h = FRAC_PI_2;
        GaitConfig {
            impact: ImpactParams::default(),
            period: 0.5,
            speed: 0.2,
            heel_length: 0.055,
            toe_length: 0.197,
            w_p: Matrix2::identity(),
            grid: 51,
            lower: [-FRAC_PI_4, -0.15, -h, -0.1, -h, -h, -h, -0.5],
            upper: [0.0, 0.15, h, 0.1, h, h, h, 0.5],
            lqr_q: DMatrix::from_diagonal(&DVector::from_column_slice(&[
                1.0, 1.0, 1.0, 1e4, 1.0, 1.0, 1.0, 1.0,
            ])),
            lqr_r: DMatrix::identity(2, 2) * 1e-2,
        }
    }
}

impl GaitConfig {
    pub fn validate(&self) -> Result<(), GaitError> {
        self.impact.validate()?;
        require_positive("period", self.period)?;
        if !self.speed.is_finite() {
            return Err(
                EnvError::config("speed", format!("must be finite, got {}", self.speed)).into(),
            );
        }
        require_positive("heel_length", self.heel_length)?;
        require_positive("toe_length", self.toe_length)?;
        if self.grid < 2 || self.grid > 10_000 {
            return Err(EnvError::config(
                "grid",
                format!("must be in 2..=10000, got {}", self.grid),
            )
            .into());
        }
        let w = self.w_p;
        if w.iter().any(|v| !v.is_finite())
            || (w - w.transpose()).amax() > 1e-12
            || w.cholesky().is_none()
        {
            return Err(EnvError::config("w_p", "must be symmetric positive definite").into());
        }
        for i in 0..8 {
            let (lo, hi) = (self.lower[i], self.upper[i]);
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(EnvError::config(
                    "bounds",
                    format!("entry {i} must satisfy finite lower <= upper, got [{lo}, {hi}]"),
                )
                .into());
            }
        }
        Ok(())
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum GaitError {
    Config(EnvError),
    Control(ControlError),
    Impact(ImpactError),
    /// The linear constraints (3.33), (3.34) and the bounds have no common point: no gait of this
    /// period reaches this speed.
    Infeasible {
        reason: String,
    },
    /// The impulse QP has no impulses inside the friction cones.
    FrictionInfeasible,
    /// clarabel stopped without a solution.
    Solver {
        status: String,
    },
    /// No random start reached the success cost.
    NoGait {
        starts: usize,
        best_cost: f64,
    },
}

impl fmt::Display for GaitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GaitError::Config(e) => e.fmt(f),
            GaitError::Control(e) => e.fmt(f),
            GaitError::Impact(e) => e.fmt(f),
            GaitError::Infeasible { reason } => write!(f, "infeasible gait request: {reason}"),
            GaitError::FrictionInfeasible => write!(
                f,
                "no impact impulses satisfy the friction cones (3.20) at this landing"
            ),
            GaitError::Solver { status } => write!(f, "clarabel stopped with status {status}"),
            GaitError::NoGait { starts, best_cost } => write!(
                f,
                "none of {starts} random starts found a cyclic gait (best cost E = {best_cost:.3e})"
            ),
        }
    }
}

impl std::error::Error for GaitError {}

impl From<EnvError> for GaitError {
    fn from(e: EnvError) -> Self {
        GaitError::Config(e)
    }
}

impl From<ControlError> for GaitError {
    fn from(e: ControlError) -> Self {
        GaitError::Control(e)
    }
}

impl From<ImpactError> for GaitError {
    fn from(e: ImpactError) -> Self {
        GaitError::Impact(e)
    }
}
