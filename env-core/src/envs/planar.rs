//! The state of a simplified planar model inside an env: integration over one control step,
//! divergence detection and reset noise.

use crate::rng::Rng;
use crate::sim::models::{rk4_step, rk4_step_from, Dynamics, PlanarModel};
use nalgebra::SVector;

/// Beyond this speed (rad/s or m/s) a simplified model has left any physical meaning; together with
/// non-finite values it marks a diverged simulation.
const DIVERGENCE_SPEED: f64 = 1e3;

#[derive(Clone, Debug)]
pub struct PlanarSim<const N: usize, M: PlanarModel<N>> {
    pub model: M,
    pub q: SVector<f64, N>,
    pub qd: SVector<f64, N>,
    /// RK4 substeps per control step.
    pub substeps: usize,
    /// The dynamics at the state (q, q̇) it was computed for: the contact check at the end of a step
    /// leaves it for the first RK4 stage of the next (a fifth of a step's cost). Keyed by the state, so
    /// that a state set from outside is never paired with a stale factor.
    kept: Option<(SVector<f64, N>, SVector<f64, N>, Dynamics<N>)>,
}

impl<const N: usize, M: PlanarModel<N>> PlanarSim<N, M> {
    pub fn new(model: M, substeps: usize) -> Self {
        PlanarSim {
            model,
            q: SVector::zeros(),
            qd: SVector::zeros(),
            substeps,
            kept: None,
        }
    }

    /// Upright rest plus uniform noise of half-width `scale` on every coordinate and velocity.
    pub fn reset(&mut self, rng: &mut Rng, scale: f64) {
        for i in 0..N {
            self.q[i] = rng.uniform_in(-scale, scale);
        }
        for i in 0..N {
            self.qd[i] = rng.uniform_in(-scale, scale);
        }
    }

    /// Advances `dt` with the input and push held. Returns false, and keeps the previous state, if the
    /// simulation diverged.
    pub fn advance(&mut self, u: &[f64], push: &dyn Fn(f64) -> f64, t0: f64, dt: f64) -> bool {
        let (q0, qd0) = (self.q, self.qd);
        let h = dt / self.substeps as f64;
        for k in 0..self.substeps {
            let f = push(t0 + k as f64 * h);
            match self.kept.take() {
                Some((q, qd, d)) if k == 0 && q == self.q && qd == self.qd => {
                    let k1v = d.acceleration(&self.model.input_force(u), f);
                    rk4_step_from(&self.model, &mut self.q, &mut self.qd, k1v, u, f, h);
                }
                _ => rk4_step(&self.model, &mut self.q, &mut self.qd, u, f, h),
            }
        }
        let ok = self.q.iter().all(|v| v.is_finite())
            && self
                .qd
                .iter()
                .all(|v| v.is_finite() && v.abs() < DIVERGENCE_SPEED);
        if !ok {
            self.q = q0;
            self.qd = qd0;
        }
        ok
    }

    /// The support force (normal, tangential; see [`crate::sim::models::Support`]) at the current
    /// state under the given input and push; keeps the dynamics for the next step's first stage.
    pub fn support_force(&mut self, u: &[f64], push: f64) -> (f64, f64) {
        let d = self.model.dynamics(&self.q, &self.qd);
        self.kept = Some((self.q, self.qd, d));
        let qdd = d.acceleration(&self.model.input_force(u), push);
        d.support.at(&qdd, push)
    }

    /// Writes [q, q̇] (or q alone) with optional Gaussian noise of standard deviation `noise`.
    pub fn write_obs(&self, out: &mut [f32], with_velocity: bool, noise: &[f64]) {
        for i in 0..N {
            out[i] = (self.q[i] + noise[i]) as f32;
        }
        if with_velocity {
            for i in 0..N {
                out[N + i] = (self.qd[i] + noise[N + i]) as f32;
            }
        }
    }
}
