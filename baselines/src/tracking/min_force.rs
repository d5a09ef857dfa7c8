//! Minimum contact forces (§4.5.3, spec §8.4): once Algorithm 1 has found the reachable wrench ŵ,
//! push z_k along ŵ to the farthest point z of W, so that σ_min = ‖ŵ‖/‖z‖. Strategy 1 re-runs
//! Algorithm 1 on W − z_k; Strategy 2 walks from facet to facet with one 6×6 solve per candidate;
//! the hybrid takes Strategy 2 steps and falls back to Strategy 1 where a facet walk cannot go on.

use std::time::Instant;

use nalgebra::Vector6;

use super::algorithm1::{check_target, combine, finish};
use super::nnls::{least_squares, MAX_COLS};
use super::{Algorithm1, ContactError, ContactForces, WrenchSet};

/// Which iteration pushes z_k to z.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MinForceStrategy {
    /// Algorithm 1 on W − z_k at every step (linear convergence, always applicable).
    Shift,
    /// Facet walk (Strategy 2) by default, Strategy 1 on boundary hits.
    Hybrid,
}

/// Cap on z_k updates; each one strictly increases ‖z_k‖.
const MAX_PUSHES: usize = 500;

impl Algorithm1 {
    /// Step 1 with minimal σ (in the norm and total of `set`): the forces that generate the same
    /// wrench as [`Algorithm1::solve`] with the least total force.
    pub fn solve_min_force(
        &mut self,
        set: &WrenchSet,
        w: &Vector6<f64>,
        strategy: MinForceStrategy,
        out: &mut ContactForces,
    ) -> Result<(), ContactError> {
        let start = Instant::now();
        check_target(w)?;
        self.prepare(set);
        self.facet_steps = 0;
        let walk = self.walk(set, w, &Vector6::zeros());
        let mut iterations = walk.iterations;
        let w_hat = w - walk.residual;
        let sigma0: f64 = self.c[..self.k].iter().sum();
        if self.k == 0 || sigma0 <= 0.0 || w_hat.norm() == 0.0 {
            combine(&self.gens, self.len, &self.c[..self.k], out);
            finish(set, w, iterations, start, out);
            return Ok(());
        }
        // z_0 = ŵ/σ_0 is a convex combination of V̂.
        self.z_n = self.k;
        for j in 0..self.k {
            self.z_pts[j] = self.v[j];
            self.lambda[j] = self.c[j] / sigma0;
        }
        let len = self.len;
        self.z_gens[..self.k * len].copy_from_slice(&self.gens[..self.k * len]);
        let mut z = w_hat / sigma0;
        let eps = self.tolerances.eps * set.scale();
        for _ in 0..MAX_PUSHES {
            if strategy == MinForceStrategy::Hybrid && self.z_n == 6 {
                iterations += 1;
                match self.facet_step(set, &w_hat, &z, eps) {
                    FacetStep::Converged => break,
                    FacetStep::Moved(z_next) => {
                        self.facet_steps += 1;
                        z = z_next;
                        continue;
                    }
                    FacetStep::Boundary => {}
                }
            }
            match self.shift_step(set, &w_hat, &z, &mut iterations) {
                Some(z_next) => z = z_next,
                None => break,
            }
        }
        // ŵ as a positive combination of Z (polish: exact to rounding where ŵ ∈ CO(Z)).
        let mut c = [0.0; MAX_COLS];
        for j in 0..self.z_n {
            c[j] = self.lambda[j] * w_hat.norm() / z.norm();
        }
        self.nnls
            .solve(&self.z_pts[..self.z_n], &w_hat, &mut c[..self.z_n]);
        combine(&self.z_gens, len, &c[..self.z_n], out);
        finish(set, w, iterations, start, out);
        Ok(())
    }

    /// Strategy 1: Algorithm 1 for ŵ on W − z; None once z is the farthest point (to tolerance).
    fn shift_step(
        &mut self,
        set: &WrenchSet,
        w_hat: &Vector6<f64>,
        z: &Vector6<f64>,
        iterations: &mut usize,
    ) -> Option<Vector6<f64>> {
        let walk = self.walk(set, w_hat, z);
        *iterations += walk.iterations;
        let sigma: f64 = self.c[..self.k].iter().sum();
        if !walk.inside || sigma <= 0.0 {
            return None;
        }
        // Z_{k+1} = V̂_{k+1} + z_k, and z_{k+1} = Σ (c_l/σ') Z_l (4.44).
        let len = self.len;
        let mut z_next = Vector6::zeros();
        for j in 0..self.k {
            self.z_pts[j] = self.v[j] + z;
            self.lambda[j] = self.c[j] / sigma;
            z_next += self.z_pts[j] * self.lambda[j];
        }
        self.z_n = self.k;
        self.z_gens[..self.k * len].copy_from_slice(&self.gens[..self.k * len]);
        if z_next.norm() <= z.norm() {
            return None;
        }
        Some(z_next)
    }

    /// Strategy 2: from the facet CH(Z) (six points, z in its interior) to a facet through
    /// s_W(n) that the ray along ŵ crosses farther out.
    fn facet_step(
        &mut self,
        set: &WrenchSet,
        w_hat: &Vector6<f64>,
        z: &Vector6<f64>,
        eps: f64,
    ) -> FacetStep {
        // The facet's hyperplane {x : nᵀx = 1} through the six points: Zᵀ n = 1.
        let rows: [Vector6<f64>; 6] =
            std::array::from_fn(|i| Vector6::from_fn(|l, _| self.z_pts[l][i]));
        let mut n_raw = [0.0; MAX_COLS];
        if !least_squares(&rows, &[true; 6], &Vector6::repeat(1.0), &mut n_raw) {
            return FacetStep::Boundary;
        }
        let n = Vector6::from_fn(|i, _| n_raw[i]).normalize();
        let slot = MAX_COLS * self.len;
        let len = self.len;
        let (h, s) = set.support(&n, &mut self.z_gens[slot..slot + len]);
        if h - n.dot(z) < eps {
            return FacetStep::Converged;
        }
        let mut mu = [0.0; MAX_COLS];
        for j in 0..6 {
            let mut y = self.z_pts;
            y[j] = s;
            if !least_squares(&y[..6], &[true; 6], w_hat, &mut mu) {
                continue;
            }
            if mu[..6].iter().all(|m| *m > 0.0) {
                let total: f64 = mu[..6].iter().sum();
                let z_next = w_hat / total;
                if z_next.norm() <= z.norm() {
                    return FacetStep::Boundary;
                }
                self.z_pts[j] = s;
                self.z_gens.copy_within(slot..slot + len, j * len);
                for l in 0..6 {
                    self.lambda[l] = mu[l] / total;
                }
                return FacetStep::Moved(z_next);
            }
        }
        FacetStep::Boundary
    }
}

enum FacetStep {
    Converged,
    Moved(Vector6<f64>),
    /// ŵ's ray meets no new facet in its interior (or the facet is degenerate).
    Boundary,
}
