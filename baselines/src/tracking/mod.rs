//! Motion tracking (dissertation ch. 4, spec §8): the PD law that sets desired accelerations, step 1
//! (contact forces under friction cones, (4.14)) and step 2 (closed-form joint torques, (4.15)-(4.20)).
//!
//! Step 1 has two interchangeable solvers with the same output: [`Algorithm1`], the support-function
//! cone-distance algorithm of Zheng & Chew (2009) with the minimum-force strategies of §4.5.3, and
//! [`socp`], the same problem written as a second-order cone program for clarabel.
//!
//! [`Tracker`] chains them into the whole control step on env-core's dynamics, with fall
//! prevention by reference interpolation ([`FallGuard`], §4.6.4).

mod algorithm1;
pub mod contact_links;
mod controller;
mod error;
pub mod evaluate;
pub mod fall;
mod min_force;
mod nnls;
pub mod pd;
pub mod policy;
pub mod problems;
pub mod socp;
mod spd;
pub mod spread;
mod support;
pub mod torques;

#[cfg(test)]
mod tests;

pub use algorithm1::{Algorithm1, Tolerances};
pub use controller::{Reference, StepReport, StepTimes, Tracker, TrackerConfig};
pub use error::ContactError;
pub use fall::{FallGuard, SupportPolygon};
pub use min_force::MinForceStrategy;
pub use nnls::Nnls;
pub use support::{ForceNorm, Total, WrenchSet};

use nalgebra::{DMatrix, Vector6};

/// A solution of step 1: forces per contact point in its (normal, tangent 1, tangent 2) frame.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactForces {
    /// 3N values, contact point i at `3i..3i+3`.
    pub forces: Vec<f64>,
    /// The achieved wrench G f.
    pub wrench: Vector6<f64>,
    /// ‖w − G f‖: the distance of the target from the feasible wrench cone.
    pub residual: f64,
    /// Solver iterations (Algorithm 1: outer iterations summed over the calls it made).
    pub iterations: usize,
    /// Wall time of the solve in seconds.
    pub solve_time: f64,
}

impl ContactForces {
    /// An empty result for `n` contact points, to be filled by a solver.
    pub fn zeros(n: usize) -> Self {
        ContactForces {
            forces: vec![0.0; 3 * n],
            wrench: Vector6::zeros(),
            residual: 0.0,
            iterations: 0,
            solve_time: 0.0,
        }
    }

    /// Force of contact point `i` as (normal, tangent 1, tangent 2).
    pub fn force(&self, i: usize) -> [f64; 3] {
        [
            self.forces[3 * i],
            self.forces[3 * i + 1],
            self.forces[3 * i + 2],
        ]
    }
}

/// What step 1 minimizes once the wrench is fixed: nothing (any feasible forces), or the total
/// force σ of (4.25) in the norm of (4.24).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Minimize {
    None,
    /// σ = Σ‖f_i‖ (4.25a).
    Sum,
    /// σ = max‖f_i‖ (4.25b).
    Max,
}

impl Minimize {
    /// The set W whose cone Algorithm 1 walks: any set works for the projection, but the minimum
    /// force needs the W of its σ (4.29).
    pub fn total(self) -> Total {
        match self {
            Minimize::Max => Total::Max,
            Minimize::None | Minimize::Sum => Total::Sum,
        }
    }
}

/// The step-1 solver behind [`contact_forces`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Algorithm 1, with the hybrid minimum-force strategy when σ is minimized.
    Algorithm1,
    /// clarabel's SOCP; when σ is minimized, a second program at the wrench of the first.
    Clarabel,
}

/// One-shot step 1 (4.14): G (6 × 3N), target w, μ (one value or one per contact point).
pub fn contact_forces(
    g: &DMatrix<f64>,
    w: &Vector6<f64>,
    mu: &[f64],
    norm: ForceNorm,
    method: Method,
    minimize: Minimize,
) -> Result<ContactForces, ContactError> {
    let set = WrenchSet::new(g, mu, norm, minimize.total())?;
    match method {
        Method::Algorithm1 => {
            let mut alg = Algorithm1::new();
            let mut out = ContactForces::zeros(set.n_contacts());
            match minimize {
                Minimize::None => alg.solve(&set, w, &mut out)?,
                _ => alg.solve_min_force(&set, w, MinForceStrategy::Hybrid, &mut out)?,
            }
            Ok(out)
        }
        Method::Clarabel => {
            let first = socp::project(&set, w)?;
            if minimize == Minimize::None {
                return Ok(first);
            }
            let mut out = socp::min_force(&set, &first.wrench)?;
            out.residual = (w - out.wrench).norm();
            out.iterations += first.iterations;
            out.solve_time += first.solve_time;
            Ok(out)
        }
    }
}
