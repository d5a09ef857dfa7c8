//! Step 1 as second-order cone programs for clarabel: the reference solver, and the second method
//! behind `contact_forces(method="clarabel")`. The problem is scaled to unit ‖w‖ and unit largest
//! column of G so that clarabel's absolute tolerances are relative ones.

use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
    SupportedConeT::{NonnegativeConeT, SecondOrderConeT, ZeroConeT},
};
use nalgebra::Vector6;

use super::algorithm1::check_target;
use super::{ContactError, ContactForces, ForceNorm, Total, WrenchSet};

/// Accuracy asked of clarabel (its defaults are 1e-8).
const TOL: f64 = 1e-10;

/// Triplet assembly of the constraint matrix A of Ax + s = b.
struct Rows {
    i: Vec<usize>,
    j: Vec<usize>,
    v: Vec<f64>,
    b: Vec<f64>,
    cones: Vec<SupportedConeT<f64>>,
}

impl Rows {
    fn new() -> Self {
        Rows {
            i: Vec::new(),
            j: Vec::new(),
            v: Vec::new(),
            b: Vec::new(),
            cones: Vec::new(),
        }
    }

    fn entry(&mut self, row: usize, col: usize, val: f64) {
        if val != 0.0 {
            self.i.push(row);
            self.j.push(col);
            self.v.push(val);
        }
    }

    /// s = b_rows − (G/scale) f on the next six rows.
    fn wrench_rows(&mut self, set: &WrenchSet, scale: f64, b: &Vector6<f64>) {
        let r0 = self.b.len();
        for col in 0..3 * set.n_contacts() {
            for r in 0..6 {
                self.entry(r0 + r, col, set.column(col)[r] / scale);
            }
        }
        self.b.extend(b.iter());
    }

    /// (μ f1, f2, f3) ∈ SOC(3) for every contact: the friction cones (4.6).
    fn friction_cones(&mut self, set: &WrenchSet) {
        for i in 0..set.n_contacts() {
            let r0 = self.b.len();
            self.entry(r0, 3 * i, -set.mu(i));
            self.entry(r0 + 1, 3 * i + 1, -1.0);
            self.entry(r0 + 2, 3 * i + 2, -1.0);
            self.b.extend([0.0; 3]);
            self.cones.push(SecondOrderConeT(3));
        }
    }

    fn solve(self, n: usize, q: Vec<f64>) -> Result<(Vec<f64>, u32), ContactError> {
        let m = self.b.len();
        let a = CscMatrix::new_from_triplets(m, n, self.i, self.j, self.v);
        let p = CscMatrix::zeros((n, n));
        let settings = DefaultSettings {
            verbose: false,
            tol_gap_abs: TOL,
            tol_gap_rel: TOL,
            tol_feas: TOL,
            max_iter: 200,
            ..DefaultSettings::default()
        };
        let mut solver =
            DefaultSolver::new(&p, &q, &a, &self.b, &self.cones, settings).map_err(|e| {
                ContactError::Solver {
                    status: format!("{e:?}"),
                }
            })?;
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                Ok((solver.solution.x.clone(), solver.solution.iterations))
            }
            status => Err(ContactError::Solver {
                status: format!("{status:?}"),
            }),
        }
    }
}

/// Step 1 (4.14): min ‖w − G f‖ over the friction cones, as min t s.t. ‖w − G f‖ ≤ t.
pub fn project(set: &WrenchSet, w: &Vector6<f64>) -> Result<ContactForces, ContactError> {
    let start = Instant::now();
    check_target(w)?;
    let nf = 3 * set.n_contacts();
    let mut out = ContactForces::zeros(set.n_contacts());
    let w_norm = w.norm();
    if w_norm > 0.0 {
        let scale = set.scale();
        let mut rows = Rows::new();
        // (t, w − G f) ∈ SOC(7).
        rows.entry(0, nf, -1.0);
        rows.b.push(0.0);
        rows.wrench_rows(set, scale, &(w / w_norm));
        rows.cones.push(SecondOrderConeT(7));
        rows.friction_cones(set);
        let mut q = vec![0.0; nf + 1];
        q[nf] = 1.0;
        let (x, iterations) = rows.solve(nf + 1, q)?;
        unscale(&x[..nf], w_norm / scale, &mut out.forces);
        out.iterations = iterations as usize;
    }
    out.wrench = set.wrench(&out.forces);
    out.residual = (w - out.wrench).norm();
    out.solve_time = start.elapsed().as_secs_f64();
    Ok(out)
}

/// Least σ (in the norm and total of `set`) of cone forces with G f = `target`; `target` must be
/// reachable, e.g. the wrench of a [`project`] solution.
pub fn min_force(set: &WrenchSet, target: &Vector6<f64>) -> Result<ContactForces, ContactError> {
    let start = Instant::now();
    check_target(target)?;
    let n = set.n_contacts();
    let nf = 3 * n;
    let mut out = ContactForces::zeros(n);
    let t_norm = target.norm();
    if t_norm > 0.0 {
        let scale = set.scale();
        let mut rows = Rows::new();
        rows.wrench_rows(set, scale, &(target / t_norm));
        rows.cones.push(ZeroConeT(6));
        rows.friction_cones(set);
        // Epigraph variables: t (one for σ = max, one per contact for Σ|f_i|).
        let n_t = match (set.norm(), set.total()) {
            (ForceNorm::Normal, Total::Sum) => 0,
            (ForceNorm::Magnitude, Total::Sum) => n,
            (_, Total::Max) => 1,
        };
        let mut q = vec![0.0; nf + n_t];
        match (set.norm(), set.total()) {
            (ForceNorm::Normal, Total::Sum) => (0..n).for_each(|i| q[3 * i] = 1.0),
            (ForceNorm::Normal, Total::Max) => {
                q[nf] = 1.0;
                // t − f_i1 ≥ 0.
                let r0 = rows.b.len();
                for i in 0..n {
                    rows.entry(r0 + i, nf, -1.0);
                    rows.entry(r0 + i, 3 * i, 1.0);
                    rows.b.push(0.0);
                }
                rows.cones.push(NonnegativeConeT(n));
            }
            (ForceNorm::Magnitude, total) => {
                for i in 0..n {
                    let t = if total == Total::Sum { nf + i } else { nf };
                    q[t] = 1.0;
                    // (t, f_i) ∈ SOC(4).
                    let r0 = rows.b.len();
                    rows.entry(r0, t, -1.0);
                    for k in 0..3 {
                        rows.entry(r0 + 1 + k, 3 * i + k, -1.0);
                    }
                    rows.b.extend([0.0; 4]);
                    rows.cones.push(SecondOrderConeT(4));
                }
            }
        }
        let (x, iterations) = rows.solve(nf + n_t, q)?;
        unscale(&x[..nf], t_norm / scale, &mut out.forces);
        out.iterations = iterations as usize;
    }
    out.wrench = set.wrench(&out.forces);
    out.residual = (target - out.wrench).norm();
    out.solve_time = start.elapsed().as_secs_f64();
    Ok(out)
}

fn unscale(x: &[f64], factor: f64, out: &mut [f64]) {
    for (o, v) in out.iter_mut().zip(x) {
        *o = v * factor;
    }
}
