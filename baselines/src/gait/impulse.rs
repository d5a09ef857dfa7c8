//! The impulse QP (3.31) in the null space of Q: over the swing leg's pre-impact velocity w ∈ ℝ³,
//! minimize ½‖P q̇(w) − θ̇‖²_W subject to the friction cones (3.20), and optionally one linear
//! equality on w (the speed row (3.38) of maintenance).
//!
//! The QP is convex, so when the unconstrained minimizer (a 3 × 3, or with the equality a 4 × 4, KKT
//! solve) is inside the cones it is the optimum and clarabel is skipped; otherwise clarabel solves
//! it, with each friction row normalized to unit length.
//!
//! The cones are enforced with slacks s ≥ 0 (N q̇ + s ≥ 0) costing ½ρ‖s‖² ([`CONE_PENALTY`]): the
//! cost is then defined at every state, which the outer optimizer needs from random starts, and a
//! cost below ε bounds the cone violation by √(2ε/ρ).

use super::GaitError;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT::NonnegativeConeT,
    SupportedConeT::ZeroConeT,
};
use env_core::sim::models::impact::{
    FlatState, ImpactModel, ImpactParams, ImpactVector, SupportContact,
};
use nalgebra::{Matrix3, Matrix4, RowVector3, SMatrix, Vector3, Vector4};

/// Friction margins above −this (N s) count as inside the cones.
pub const FRICTION_TOL: f64 = 1e-9;
/// ρ of the cone slacks: E < 1e-8 then allows at most 1.4e-6 N s of cone violation.
pub const CONE_PENALTY: f64 = 1e4;

#[derive(Clone, Debug)]
pub struct ImpulseSolution {
    /// Swing leg pre-impact velocity [α̇_c⁻, θ̇_c2⁻, l̇_c⁻].
    pub w: Vector3<f64>,
    pub qdot: ImpactVector,
    /// P q̇: the new support leg's velocities.
    pub velocity: Vector4<f64>,
    /// ½‖P q̇ − θ̇‖²_W + ½ρ‖s‖².
    pub cost: f64,
    /// Cone slacks s (zero when the impulses are inside the cones), normalized rows.
    pub slack: nalgebra::SVector<f64, 7>,
    /// Whether the friction constraints were active (clarabel was needed).
    pub constrained: bool,
}

/// The linear equality e·w = c.
pub type WEquality = (RowVector3<f64>, f64);

/// (3.31) for both support contacts, the better consistent one (the support foot sticks if it can).
pub fn best_impulse(
    params: &ImpactParams,
    theta_c: &Vector4<f64>,
    x_sf: &FlatState,
    target: &Vector4<f64>,
    weights: &Vector4<f64>,
    equality: impl Fn(&ImpactModel) -> Option<WEquality>,
) -> Result<(ImpactModel, ImpulseSolution), GaitError> {
    let mut best: Option<(ImpactModel, ImpulseSolution)> = None;
    let mut last_err = GaitError::FrictionInfeasible;
    for contact in [SupportContact::Stick, SupportContact::Release] {
        let model = ImpactModel::new(params, theta_c, x_sf, contact)?;
        match solve_impulse_qp(&model, target, weights, equality(&model)) {
            Ok(sol) => {
                if best.as_ref().is_none_or(|(_, b)| sol.cost < b.cost) {
                    best = Some((model, sol));
                }
            }
            Err(e) => last_err = e,
        }
    }
    best.ok_or(last_err)
}

pub fn solve_impulse_qp(
    model: &ImpactModel,
    target: &Vector4<f64>,
    weights: &Vector4<f64>,
    equality: Option<WEquality>,
) -> Result<ImpulseSolution, GaitError> {
    let pz: SMatrix<f64, 4, 3> = model.selector * model.null_basis;
    let r0 = model.selector * model.particular - target;
    let w_diag = Matrix4::from_diagonal(weights);
    let h: Matrix3<f64> = pz.transpose() * w_diag * pz;
    let g: Vector3<f64> = pz.transpose() * (w_diag * r0);
    let w = unconstrained(&h, &g, equality).ok_or(GaitError::Solver {
        status: "singular impulse QP (P Z is rank deficient)".into(),
    })?;
    let margins = model.friction * model.velocities(&w);
    let (w, constrained) = if margins.min() >= -FRICTION_TOL {
        (w, false)
    } else {
        (clarabel_qp(model, &h, &g, equality)?, true)
    };
    let qdot = model.velocities(&w);
    let velocity = model.selector * qdot;
    let r = velocity - target;
    let slack = normalized_margins(model, &w).map(|m| (-m).max(0.0));
    Ok(ImpulseSolution {
        w,
        qdot,
        velocity,
        cost: 0.5 * r.dot(&w_diag.diagonal().component_mul(&r))
            + 0.5 * CONE_PENALTY * slack.norm_squared(),
        slack,
        constrained,
    })
}

/// The contact margins with each row scaled to unit length in w (rows that do not depend on w keep
/// their scale).
fn normalized_margins(model: &ImpactModel, w: &Vector3<f64>) -> nalgebra::SVector<f64, 7> {
    let nz = model.friction * model.null_basis;
    let m = model.friction * model.velocities(w);
    nalgebra::SVector::from_fn(|i, _| {
        m[i] / nz
            .row(i)
            .norm()
            .max(1e-12)
            .max(if nz.row(i).norm() == 0.0 { 1.0 } else { 0.0 })
    })
}

fn unconstrained(
    h: &Matrix3<f64>,
    g: &Vector3<f64>,
    equality: Option<WEquality>,
) -> Option<Vector3<f64>> {
    match equality {
        None => h.cholesky().map(|c| c.solve(&-g)),
        Some((e, c)) => {
            let mut kkt = Matrix4::zeros();
            kkt.fixed_view_mut::<3, 3>(0, 0).copy_from(h);
            kkt.fixed_view_mut::<3, 1>(0, 3).copy_from(&e.transpose());
            kkt.fixed_view_mut::<1, 3>(3, 0).copy_from(&e);
            let rhs = Vector4::new(-g[0], -g[1], -g[2], c);
            kkt.lu().solve(&rhs).map(|s| Vector3::new(s[0], s[1], s[2]))
        }
    }
}

fn clarabel_qp(
    model: &ImpactModel,
    h: &Matrix3<f64>,
    g: &Vector3<f64>,
    equality: Option<WEquality>,
) -> Result<Vector3<f64>, GaitError> {
    // Variables [w; s]. Rows: e·w = c; −(N Z)ᵢ w / ‖(N Z)ᵢ‖ − sᵢ ≤ (N q_p)ᵢ / ‖(N Z)ᵢ‖; −s ≤ 0.
    let nz = model.friction * model.null_basis;
    let np = model.friction * model.particular;
    let n = 3 + 7;
    let (mut rows, mut cols, mut vals, mut b) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut cones = Vec::new();
    if let Some((e, c)) = equality {
        for j in 0..3 {
            rows.push(0);
            cols.push(j);
            vals.push(e[j]);
        }
        b.push(c);
        cones.push(ZeroConeT(1));
    }
    for i in 0..7 {
        let norm = nz.row(i).norm();
        let scale = if norm > 1e-12 { norm } else { 1.0 };
        let row = b.len();
        for j in 0..3 {
            rows.push(row);
            cols.push(j);
            vals.push(-nz[(i, j)] / scale);
        }
        rows.push(row);
        cols.push(3 + i);
        vals.push(-1.0);
        b.push(np[i] / scale);
    }
    for i in 0..7 {
        rows.push(b.len());
        cols.push(3 + i);
        vals.push(-1.0);
        b.push(0.0);
    }
    cones.push(NonnegativeConeT(14));
    let a = CscMatrix::new_from_triplets(b.len(), n, rows, cols, vals);
    let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
    for j in 0..3 {
        for i in 0..=j {
            pi.push(i);
            pj.push(j);
            pv.push(h[(i, j)]);
        }
    }
    for i in 3..n {
        pi.push(i);
        pj.push(i);
        pv.push(CONE_PENALTY);
    }
    let p = CscMatrix::new_from_triplets(n, n, pi, pj, pv);
    let mut q = vec![0.0; n];
    q[..3].copy_from_slice(g.as_slice());
    let settings = DefaultSettings {
        verbose: false,
        tol_gap_abs: 1e-12,
        tol_gap_rel: 1e-12,
        tol_feas: 1e-12,
        max_iter: 100,
        ..DefaultSettings::default()
    };
    let mut solver =
        DefaultSolver::new(&p, &q, &a, &b, &cones, settings).map_err(|e| GaitError::Solver {
            status: format!("{e:?}"),
        })?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {
            let x = &solver.solution.x;
            Ok(Vector3::new(x[0], x[1], x[2]))
        }
        status => Err(GaitError::Solver {
            status: format!("{status:?}"),
        }),
    }
}
