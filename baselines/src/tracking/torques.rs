//! Step 2 (4.15)-(4.20), spec §8.1: joint accelerations and torques x = [q̈; τ] closest (in W) to
//! x̂ = [q̂̈; 0] under the equations of motion with the step-1 wrenches, M q̈ − Nᵀτ = J_Cᵀw* − c,
//! and the contact-link accelerations J_C q̈ = r̂̈ − J̇_C q̇. Torque limits enter only through W_τ
//! (see [`torque_limit_weight`]). With more contact rows than joints (6N_C > N_J) the link rows
//! move into the cost with weight W_c.
//!
//! Both cases are min ½xᵀHx − gᵀx s.t. Ax = b, solved in closed form
//! x* = H⁻¹g + H⁻¹Aᵀ(AH⁻¹Aᵀ)⁻¹(b − AH⁻¹g), which is (4.20) for H = W, g = Wx̂.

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

/// Closed-form step 2 with preallocated workspace (resized only when the sizes change).
#[derive(Clone, Debug, Default)]
pub struct TorqueSolver {
    h: DMatrix<f64>,
    g: DVector<f64>,
    a: DMatrix<f64>,
    b: DVector<f64>,
    y: DMatrix<f64>,
    s: DMatrix<f64>,
    x: DVector<f64>,
    lam: DVector<f64>,
    wx: DVector<f64>,
    wc_jc: DMatrix<f64>,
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
        let n = n_g + n_j;
        let penalized = p.w_c.is_some();
        let m = if penalized { n_g } else { n_g + n_c };
        self.h.resize_mut(n, n, 0.0);
        self.g.resize_vertically_mut(n, 0.0);
        self.a.resize_mut(m, n, 0.0);
        self.b.resize_vertically_mut(m, 0.0);
        self.y.resize_mut(n, m, 0.0);
        self.s.resize_mut(m, m, 0.0);
        self.x.resize_vertically_mut(n, 0.0);
        self.lam.resize_vertically_mut(m, 0.0);
        self.wx.resize_vertically_mut(n_c, 0.0);

        // H = W = blkdiag(W_q, W_τ); g = W x̂ with x̂ = [q̂̈; 0].
        self.h.fill(0.0);
        self.h.view_mut((0, 0), (n_g, n_g)).copy_from(p.w_q);
        self.h.view_mut((n_g, n_g), (n_j, n_j)).copy_from(p.w_tau);
        self.g.fill(0.0);
        self.g.rows_mut(0, n_g).gemv(1.0, p.w_q, p.qdd_des, 0.0);

        // A = [[M, −Nᵀ], [J_C, 0]] with N = [0 I]; b = [J_Cᵀw* − c; r̂̈ − J̇_C q̇].
        self.a.fill(0.0);
        self.a.view_mut((0, 0), (n_g, n_g)).copy_from(p.mass);
        for j in 0..n_j {
            self.a[(6 + j, n_g + j)] = -1.0;
        }
        self.b.rows_mut(0, n_g).gemv_tr(1.0, p.jc, p.wrench, 0.0);
        self.b.rows_mut(0, n_g).axpy(-1.0, p.bias, 1.0);
        // wx = r̂̈ − J̇_C q̇.
        self.wx.copy_from(p.link_acc_des);
        self.wx.axpy(-1.0, p.jc_dot_qd, 1.0);
        match p.w_c {
            None => {
                self.a.view_mut((n_g, 0), (n_c, n_g)).copy_from(p.jc);
                self.b.rows_mut(n_g, n_c).copy_from(&self.wx);
            }
            Some(w_c) => {
                // H += J_Cᵀ W_c J_C on the q̈ block; g += J_Cᵀ W_c (r̂̈ − J̇_C q̇).
                self.wc_jc.resize_mut(n_c, n_g, 0.0);
                self.wc_jc.gemm(1.0, w_c, p.jc, 0.0);
                self.h
                    .view_mut((0, 0), (n_g, n_g))
                    .gemm_tr(1.0, p.jc, &self.wc_jc, 1.0);
                self.g
                    .rows_mut(0, n_g)
                    .gemv_tr(1.0, &self.wc_jc, &self.wx, 1.0);
            }
        }

        if !spd::factor(&mut self.h) {
            return Err(ContactError::Singular {
                what: "the step-2 cost W (+ J_Cᵀ W_c J_C)",
            });
        }
        // Y = H⁻¹Aᵀ, S = A Y, x0 = H⁻¹g.
        self.a.transpose_to(&mut self.y);
        spd::solve_columns(&self.h, &mut self.y);
        self.s.gemm(1.0, &self.a, &self.y, 0.0);
        if !spd::factor(&mut self.s) {
            return Err(ContactError::Singular {
                what: "A W⁻¹ Aᵀ (J_C must have full row rank with 6N_C <= N_J; otherwise pass w_c)",
            });
        }
        self.x.copy_from(&self.g);
        spd::solve_vector(&self.h, &mut self.x);
        // λ = S⁻¹(b − A x0); x = x0 + Y λ.
        self.lam.copy_from(&self.b);
        self.lam.gemv(-1.0, &self.a, &self.x, 1.0);
        spd::solve_vector(&self.s, &mut self.lam);
        self.x.gemv(1.0, &self.y, &self.lam, 1.0);

        qdd.resize_vertically_mut(n_g, 0.0);
        tau.resize_vertically_mut(n_j, 0.0);
        qdd.copy_from(&self.x.rows(0, n_g));
        tau.copy_from(&self.x.rows(n_g, n_j));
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
