//! Step 2 (4.15)-(4.20), spec §8.1: joint accelerations and torques x = [q̈; τ] closest (in W) to
//! x̂ = [q̂̈; 0] under the equations of motion with the step-1 wrenches, M q̈ − Nᵀτ = J_Cᵀw* − c,
//! and the contact-link accelerations J_C q̈ = r̂̈ − J̇_C q̇. Torque limits enter only through W_τ
//! (see [`torque_limit_weight`]). With more contact rows than joints (6N_C > N_J) the link rows
//! move into the cost with weight W_c.
//!
//! Both cases are min ½xᵀHx − gᵀx s.t. Ax = b, solved in closed form
//! x* = H⁻¹g + H⁻¹Aᵀ(AH⁻¹Aᵀ)⁻¹(b − AH⁻¹g), which is (4.20) for H = W, g = Wx̂; [`TorqueSolver`]
//! first eliminates τ through the joint rows of the equations of motion.

use nalgebra::{DMatrix, DVector};

use super::{spd, ContactError};

/// The inputs of step 2 for N_G = N_J + 6 generalized coordinates (floating base first) and the
/// 6N_C rows of the links in contact (links in the air are left out by the caller).
#[derive(Clone, Copy, Debug)]
pub struct TorqueProblem<'a> {
    /// M, N_G × N_G.
    pub mass: &'a DMatrix<f64>,
    /// c (Coriolis, centrifugal and gravity), N_G.
    pub bias: &'a DVector<f64>,
    /// J_C, 6N_C × N_G.
    pub jc: &'a DMatrix<f64>,
    /// J̇_C q̇, 6N_C.
    pub jc_dot_qd: &'a DVector<f64>,
    /// w*, the step-1 contact wrenches, 6N_C.
    pub wrench: &'a DVector<f64>,
    /// q̂̈ from the PD law (4.8), N_G.
    pub qdd_des: &'a DVector<f64>,
    /// r̂̈ of the contact links, 6N_C.
    pub link_acc_des: &'a DVector<f64>,
    /// W_q ≻ 0, N_G × N_G.
    pub w_q: &'a DMatrix<f64>,
    /// W_τ ≻ 0, N_J × N_J.
    pub w_tau: &'a DMatrix<f64>,
    /// W_c ≻ 0 (6N_C × 6N_C): the link rows' penalty, required when 6N_C > N_J; when given,
    /// the link rows are penalized even if they would fit as constraints.
    pub w_c: Option<&'a DMatrix<f64>>,
}

/// W_τ that penalizes each torque relative to its limit: weight / τ_max,j² on the diagonal.
pub fn torque_limit_weight(tau_max: &[f64], weight: f64) -> Result<DMatrix<f64>, ContactError> {
    if let Some(bad) = tau_max.iter().find(|t| !(t.is_finite() && **t > 0.0)) {
        return Err(ContactError::value(
            "tau_max",
            format!("torque limits must be finite and > 0, got {bad}"),
        ));
    }
    if !(weight.is_finite() && weight > 0.0) {
        return Err(ContactError::value(
            "weight",
            format!("must be finite and > 0, got {weight}"),
        ));
    }
    Ok(DMatrix::from_diagonal(&DVector::from_iterator(
        tau_max.len(),
        tau_max.iter().map(|t| weight / (t * t)),
    )))
}

/// Closed-form step 2 with preallocated workspace (resized only when the sizes change; no call
/// allocates once sized).
///
/// The joint rows of the equations of motion give τ = M_J q̈ − b_J exactly (N = [0 I], M_J and
/// b_J the rows 6.. of M and b = J_Cᵀw* − c), so τ is eliminated before the closed form: with
/// H = W_q + M_Jᵀ W_τ M_J [+ J_Cᵀ W_c J_C], g = W_q q̂̈ + M_Jᵀ W_τ b_J [+ J_Cᵀ W_c r],
/// A = [M_B; J_C] (or M_B alone when the link rows are penalized) and r = r̂̈ − J̇_C q̇,
/// q̈* = H⁻¹g + H⁻¹Aᵀ(AH⁻¹Aᵀ)⁻¹(b' − AH⁻¹g) is (4.20) on N_G instead of N_G + N_J unknowns.
#[derive(Clone, Debug, Default)]
pub struct TorqueSolver {
    b_eom: DVector<f64>,
    r: DVector<f64>,
    /// W_τ M_J (N_J × N_G) and W_τ b_J.
    t: DMatrix<f64>,
    tb: DVector<f64>,
    /// W_c J_C and W_c r, when the link rows are penalized.
    wc_j: DMatrix<f64>,
    wc_r: DVector<f64>,
    h: DMatrix<f64>,
    g: DVector<f64>,
    /// Aᵀ (N_G × m), so that its columns (A's rows) are contiguous.
    at: DMatrix<f64>,
    b: DVector<f64>,
    y: DMatrix<f64>,
    s: DMatrix<f64>,
    x: DVector<f64>,
    lam: DVector<f64>,
}

/// Resizes only when the shape changes: nalgebra's resize reallocates even to the same shape.
fn fit(m: &mut DMatrix<f64>, rows: usize, cols: usize) {
    if m.shape() != (rows, cols) {
        *m = DMatrix::zeros(rows, cols);
    }
}

fn fit_vec(v: &mut DVector<f64>, n: usize) {
    if v.len() != n {
        *v = DVector::zeros(n);
    }
}

/// Σ a_i b_i with four accumulators (so that the loop vectorizes).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    let tail: f64 = ra.iter().zip(rb).map(|(x, y)| x * y).sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// y += α x.
fn axpy(y: &mut [f64], alpha: f64, x: &[f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// Column `c` of a column-major matrix, rows `r0..r1`.
fn col(m: &DMatrix<f64>, c: usize, r0: usize, r1: usize) -> &[f64] {
    let n = m.nrows();
    &m.as_slice()[c * n + r0..c * n + r1]
}

/// out = W X for a square W (k × k) and X's rows `r0..r0 + k` (k × n), column by column.
fn weighted(out: &mut DMatrix<f64>, w: &DMatrix<f64>, x: &DMatrix<f64>, r0: usize) {
    let k = w.nrows();
    let diagonal = (0..k).all(|j| (0..k).all(|i| i == j || w[(i, j)] == 0.0));
    for c in 0..x.ncols() {
        let xc = col(x, c, r0, r0 + k);
        let oc = &mut out.as_mut_slice()[c * k..(c + 1) * k];
        if diagonal {
            for i in 0..k {
                oc[i] = w[(i, i)] * xc[i];
            }
        } else {
            oc.fill(0.0);
            for (j, xj) in xc.iter().enumerate() {
                axpy(oc, *xj, col(w, j, 0, k));
            }
        }
    }
}

impl TorqueSolver {
    pub fn new() -> Self {
        Self::default()
    }

    /// Writes q̈* into `qdd` (N_G) and τ* into `tau` (N_J).
    pub fn solve(
        &mut self,
        p: &TorqueProblem,
        qdd: &mut DVector<f64>,
        tau: &mut DVector<f64>,
    ) -> Result<(), ContactError> {
        let (n_g, n_j, n_c) = check(p)?;
        let penalized = p.w_c.is_some();
        let m = if penalized { 6 } else { 6 + n_c };
        fit_vec(&mut self.b_eom, n_g);
        fit_vec(&mut self.r, n_c);
        fit(&mut self.t, n_j, n_g);
        fit_vec(&mut self.tb, n_j);
        fit(&mut self.h, n_g, n_g);
        fit_vec(&mut self.g, n_g);
        fit(&mut self.at, n_g, m);
        fit_vec(&mut self.b, m);
        fit(&mut self.y, n_g, m);
        fit(&mut self.s, m, m);
        fit_vec(&mut self.x, n_g);
        fit_vec(&mut self.lam, m);

        // b = J_Cᵀ w* − c; r = r̂̈ − J̇_C q̇.
        for c in 0..n_g {
            self.b_eom[c] = dot(col(p.jc, c, 0, n_c), p.wrench.as_slice()) - p.bias[c];
        }
        self.r.copy_from(p.link_acc_des);
        self.r.axpy(-1.0, p.jc_dot_qd, 1.0);

        // H = W_q + M_Jᵀ W_τ M_J, g = W_q q̂̈ + M_Jᵀ W_τ b_J.
        weighted(&mut self.t, p.w_tau, p.mass, 6);
        for i in 0..n_j {
            self.tb[i] = dot(col(p.w_tau, i, 0, n_j), &self.b_eom.as_slice()[6..]);
        }
        for j in 0..n_g {
            for i in 0..=j {
                let v = p.w_q[(i, j)] + dot(col(p.mass, i, 6, n_g), col(&self.t, j, 0, n_j));
                self.h[(i, j)] = v;
                self.h[(j, i)] = v;
            }
            self.g[j] = dot(col(p.w_q, j, 0, n_g), p.qdd_des.as_slice())
                + dot(col(p.mass, j, 6, n_g), self.tb.as_slice());
        }
        if let Some(w_c) = p.w_c {
            // H += J_Cᵀ W_c J_C, g += J_Cᵀ W_c r.
            fit(&mut self.wc_j, n_c, n_g);
            fit_vec(&mut self.wc_r, n_c);
            weighted(&mut self.wc_j, w_c, p.jc, 0);
            for i in 0..n_c {
                self.wc_r[i] = dot(col(w_c, i, 0, n_c), self.r.as_slice());
            }
            for j in 0..n_g {
                for i in 0..=j {
                    let v = dot(col(p.jc, i, 0, n_c), col(&self.wc_j, j, 0, n_c));
                    self.h[(i, j)] += v;
                    if i != j {
                        self.h[(j, i)] += v;
                    }
                }
                self.g[j] += dot(col(p.jc, j, 0, n_c), self.wc_r.as_slice());
            }
        }

        // Aᵀ = [M_Bᵀ, J_Cᵀ], b' = [b_B; r].
        for k in 0..6 {
            for c in 0..n_g {
                self.at[(c, k)] = p.mass[(k, c)];
            }
            self.b[k] = self.b_eom[k];
        }
        if !penalized {
            for k in 0..n_c {
                for c in 0..n_g {
                    self.at[(c, 6 + k)] = p.jc[(k, c)];
                }
                self.b[6 + k] = self.r[k];
            }
        }

        if !spd::factor(&mut self.h) {
            return Err(ContactError::Singular {
                what: "the step-2 cost W (+ J_Cᵀ W_c J_C)",
            });
        }
        // Y = H⁻¹Aᵀ, S = A Y, x0 = H⁻¹g.
        self.y.copy_from(&self.at);
        spd::solve_columns(&self.h, &mut self.y);
        for j in 0..m {
            for i in 0..=j {
                let v = dot(col(&self.at, i, 0, n_g), col(&self.y, j, 0, n_g));
                self.s[(i, j)] = v;
                self.s[(j, i)] = v;
            }
        }
        if !spd::factor(&mut self.s) {
            return Err(ContactError::Singular {
                what: "A W⁻¹ Aᵀ (J_C must have full row rank with 6N_C <= N_J; otherwise pass w_c)",
            });
        }
        self.x.copy_from(&self.g);
        spd::solve_vector(&self.h, &mut self.x);
        // λ = S⁻¹(b' − A x0); q̈ = x0 + Y λ; τ = M_J q̈ − b_J.
        for i in 0..m {
            self.lam[i] = self.b[i] - dot(col(&self.at, i, 0, n_g), self.x.as_slice());
        }
        spd::solve_vector(&self.s, &mut self.lam);
        for j in 0..m {
            let (y, x) = (col(&self.y, j, 0, n_g), self.x.as_mut_slice());
            axpy(x, self.lam[j], y);
        }

        fit_vec(qdd, n_g);
        fit_vec(tau, n_j);
        qdd.copy_from(&self.x);
        for j in 0..n_j {
            tau[j] = -self.b_eom[6 + j];
        }
        for c in 0..n_g {
            axpy(tau.as_mut_slice(), self.x[c], col(p.mass, c, 6, n_g));
        }
        Ok(())
    }
}

fn check(p: &TorqueProblem) -> Result<(usize, usize, usize), ContactError> {
    let n_g = p.mass.nrows();
    if n_g < 7 || p.mass.ncols() != n_g {
        return Err(ContactError::shape(
            "M",
            "(N_G, N_G) with N_G = N_J + 6 >= 7",
            format!("{:?}", p.mass.shape()),
        ));
    }
    let n_j = n_g - 6;
    let n_c = p.jc.nrows();
    let vec_len = |name: &'static str, v: &DVector<f64>, len: usize| {
        if v.len() == len {
            Ok(())
        } else {
            Err(ContactError::shape(
                name,
                format!("({len},)"),
                format!("({},)", v.len()),
            ))
        }
    };
    vec_len("c", p.bias, n_g)?;
    vec_len("qdd_des", p.qdd_des, n_g)?;
    if n_c % 6 != 0 || p.jc.ncols() != n_g {
        return Err(ContactError::shape(
            "J_C",
            format!("(6 N_C, {n_g})"),
            format!("{:?}", p.jc.shape()),
        ));
    }
    vec_len("jc_dot_qd", p.jc_dot_qd, n_c)?;
    vec_len("wrench", p.wrench, n_c)?;
    vec_len("link_acc_des", p.link_acc_des, n_c)?;
    if p.w_q.shape() != (n_g, n_g) {
        return Err(ContactError::shape(
            "W_q",
            format!("({n_g}, {n_g})"),
            format!("{:?}", p.w_q.shape()),
        ));
    }
    if p.w_tau.shape() != (n_j, n_j) {
        return Err(ContactError::shape(
            "W_tau",
            format!("({n_j}, {n_j})"),
            format!("{:?}", p.w_tau.shape()),
        ));
    }
    match p.w_c {
        Some(w_c) if w_c.shape() != (n_c, n_c) => Err(ContactError::shape(
            "W_c",
            format!("({n_c}, {n_c})"),
            format!("{:?}", w_c.shape()),
        )),
        None if n_c > n_j => Err(ContactError::value(
            "W_c",
            format!("6 N_C = {n_c} contact rows exceed N_J = {n_j} joints: the link rows must be penalized, pass W_c"),
        )),
        _ => Ok((n_g, n_j, n_c)),
    }
}
