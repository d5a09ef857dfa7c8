//! Algorithm 1 (Zheng & Chew 2009; spec §8.3 with its corrections): the distance from a wrench to
//! the cone V = CO(W), by a sequence of simplicial cones CO(V_k) ⊂ V whose distance to w strictly
//! decreases. Each step solves an NNLS on at most seven support points and adds s_W(n_k) along
//! n_k = (w − v_k)/‖w − v_k‖. The forces are the positive combination of the generators of the
//! final support points (4.40)/(4.42), so they lie in the friction cones by construction.

use std::time::Instant;

use nalgebra::Vector6;

use super::nnls::{Nnls, MAX_COLS};
use super::{ContactError, ContactForces, WrenchSet};

/// Stopping rules of Algorithm 1 and of the minimum-force iterations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    /// ε: stop when h_W(n) ≤ ε·scale(G), i.e. n separates w from V (projection found).
    pub eps: f64,
    /// Membership: w ∈ V when ‖w − v_k‖ ≤ tol·‖w‖.
    pub tol: f64,
    /// Cap on outer iterations of one cone walk.
    pub max_iter: usize,
}

impl Default for Tolerances {
    fn default() -> Self {
        // The spec's values (§8.3-§8.4): a tighter membership tolerance stops Strategy 1 early.
        Tolerances {
            eps: 1e-10,
            tol: 1e-9,
            max_iter: 200,
        }
    }
}

/// How one cone walk ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Walk {
    /// target − V̂ĉ.
    pub residual: Vector6<f64>,
    pub iterations: usize,
    /// The target is in the cone (to the membership tolerance).
    pub inside: bool,
}

/// Algorithm 1 with its preallocated workspace; reuse one instance across solves.
#[derive(Clone, Debug)]
pub struct Algorithm1 {
    pub tolerances: Tolerances,
    /// 3N of the last problem: the length of one generator.
    pub(super) len: usize,
    /// V̂ (and the candidate column): support points, shifted by the walk's origin.
    pub(super) v: [Vector6<f64>; MAX_COLS],
    /// Generator of column j at `j*len..(j+1)*len`.
    pub(super) gens: Vec<f64>,
    pub(super) c: [f64; MAX_COLS],
    pub(super) k: usize,
    pub(super) nnls: Nnls,
    /// Minimum-force state: points Z_l of W, their generators and convex weights.
    pub(super) z_pts: [Vector6<f64>; MAX_COLS],
    pub(super) z_gens: Vec<f64>,
    pub(super) z_n: usize,
    pub(super) lambda: [f64; MAX_COLS],
    /// Strategy-2 (facet) steps taken by the last minimum-force solve.
    pub(super) facet_steps: usize,
}

impl Default for Algorithm1 {
    fn default() -> Self {
        Self::new()
    }
}

impl Algorithm1 {
    pub fn new() -> Self {
        Algorithm1 {
            tolerances: Tolerances::default(),
            len: 0,
            v: [Vector6::zeros(); MAX_COLS],
            gens: Vec::new(),
            c: [0.0; MAX_COLS],
            k: 0,
            nnls: Nnls::new(),
            z_pts: [Vector6::zeros(); MAX_COLS],
            z_gens: Vec::new(),
            z_n: 0,
            lambda: [0.0; MAX_COLS],
            facet_steps: 0,
        }
    }

    pub fn with_tolerances(tolerances: Tolerances) -> Self {
        Algorithm1 {
            tolerances,
            ..Self::new()
        }
    }

    /// Strategy-2 (facet) steps of the last [`Algorithm1::solve_min_force`] call.
    pub fn last_facet_steps(&self) -> usize {
        self.facet_steps
    }

    /// Grows the generator storage to 3N (no allocation once sized for the largest problem).
    pub(super) fn prepare(&mut self, set: &WrenchSet) {
        self.len = 3 * set.n_contacts();
        let need = (MAX_COLS + 1) * self.len;
        if self.gens.len() < need {
            self.gens.resize(need, 0.0);
            self.z_gens.resize(need, 0.0);
        }
    }

    /// Step 1 (4.14): forces f in the cones minimizing ‖w − G f‖.
    pub fn solve(
        &mut self,
        set: &WrenchSet,
        w: &Vector6<f64>,
        out: &mut ContactForces,
    ) -> Result<(), ContactError> {
        let start = Instant::now();
        check_target(w)?;
        self.prepare(set);
        let walk = self.walk(set, w, &Vector6::zeros());
        self.combine_walk(out);
        finish(set, w, walk.iterations, start, out);
        Ok(())
    }

    /// Projection of `target` onto CO(W − shift) (the shift is Strategy 1's origin z; zero for
    /// step 1). Leaves V̂ in `v[..k]`, its generators (of the unshifted points) and ĉ in `c[..k]`.
    pub(super) fn walk(
        &mut self,
        set: &WrenchSet,
        target: &Vector6<f64>,
        shift: &Vector6<f64>,
    ) -> Walk {
        self.k = 0;
        let target_norm = target.norm();
        if target_norm == 0.0 {
            return Walk {
                residual: Vector6::zeros(),
                iterations: 0,
                inside: true,
            };
        }
        let eps = self.tolerances.eps * set.scale();
        let tol = self.tolerances.tol * target_norm;
        self.add_support(set, &(target / target_norm), shift);
        let mut last = f64::INFINITY;
        let mut iterations = 0;
        let mut residual = *target;
        while iterations < self.tolerances.max_iter {
            iterations += 1;
            residual = self
                .nnls
                .solve(&self.v[..self.k], target, &mut self.c[..self.k]);
            self.keep_positive();
            let r_norm = residual.norm();
            if r_norm <= tol {
                return Walk {
                    residual,
                    iterations,
                    inside: true,
                };
            }
            // The distance strictly decreases in exact arithmetic; when rounding stops it, v_k is
            // the projection to working precision.
            if r_norm >= last || self.k == 6 {
                break;
            }
            last = r_norm;
            let n = residual / r_norm;
            let h = self.add_support(set, &n, shift);
            if h <= eps {
                self.k -= 1;
                break;
            }
        }
        Walk {
            residual,
            iterations,
            inside: false,
        }
    }

    /// Appends s_W(u) − shift with its generator; returns h_W(u) − uᵀshift.
    fn add_support(&mut self, set: &WrenchSet, u: &Vector6<f64>, shift: &Vector6<f64>) -> f64 {
        let j = self.k;
        let (h, s) = set.support(u, &mut self.gens[j * self.len..(j + 1) * self.len]);
        self.v[j] = s - shift;
        self.c[j] = 0.0;
        self.k += 1;
        h - u.dot(shift)
    }

    /// Drops the columns NNLS left at zero, keeping V̂ minimal (|V̂| ≤ 6).
    fn keep_positive(&mut self) {
        let mut kept = 0;
        for j in 0..self.k {
            if self.c[j] > 0.0 {
                if kept != j {
                    self.v[kept] = self.v[j];
                    self.c[kept] = self.c[j];
                    let len = self.len;
                    self.gens.copy_within(j * len..(j + 1) * len, kept * len);
                }
                kept += 1;
            }
        }
        self.k = kept;
    }

    /// f = Σ ĉ_j GEN_j (4.40)/(4.42).
    fn combine_walk(&self, out: &mut ContactForces) {
        combine(&self.gens, self.len, &self.c[..self.k], out);
    }
}

/// `out.forces` = Σ_j c_j · generator j.
pub(super) fn combine(gens: &[f64], len: usize, c: &[f64], out: &mut ContactForces) {
    out.forces.clear();
    out.forces.resize(len, 0.0);
    for (j, &cj) in c.iter().enumerate() {
        for (f, g) in out.forces.iter_mut().zip(&gens[j * len..(j + 1) * len]) {
            *f += cj * g;
        }
    }
}

/// Fills the wrench, residual and timing of a solve whose forces are set.
pub(super) fn finish(
    set: &WrenchSet,
    w: &Vector6<f64>,
    iterations: usize,
    start: Instant,
    out: &mut ContactForces,
) {
    out.wrench = set.wrench(&out.forces);
    out.residual = (w - out.wrench).norm();
    out.iterations = iterations;
    out.solve_time = start.elapsed().as_secs_f64();
}

pub(super) fn check_target(w: &Vector6<f64>) -> Result<(), ContactError> {
    match w.iter().position(|v| !v.is_finite()) {
        Some(k) => Err(ContactError::value(
            "w",
            format!("w[{k}] = {} is not finite", w[k]),
        )),
        None => Ok(()),
    }
}
