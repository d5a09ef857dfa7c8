//! Least squares under linear constraints, for the gait problems (3.35) and (3.43): both minimize
//! ½‖r(x)‖² (zero at a cyclic gait) subject to linear equalities, inequalities and bounds.
//!
//! [`Method::Sqp`] is a Levenberg–Marquardt SQP: each step minimizes the Gauss–Newton model
//! ½‖r + J d‖² + ½λ dᵀ(diag JᵀJ) d under the linear constraints exactly, a QP solved by clarabel;
//! the iterates stay feasible after the first step. [`Method::Penalty`] is the alternative the issue
//! names: plain Levenberg–Marquardt on r extended by √ρ times the constraint violations. J is by
//! forward differences (r has no closed-form derivative through the impulse QP).

use super::GaitError;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT::NonnegativeConeT,
    SupportedConeT::ZeroConeT,
};
use nalgebra::{DMatrix, DVector, SVector};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    Sqp,
    Penalty,
}

impl Method {
    pub fn parse(s: &str) -> Result<Method, String> {
        match s {
            "sqp" => Ok(Method::Sqp),
            "penalty" => Ok(Method::Penalty),
            _ => Err(format!("method must be \"sqp\" or \"penalty\", got {s:?}")),
        }
    }
}

/// a·x = b rows, a·x ≤ b rows, and bounds (infinite for none).
#[derive(Clone, Debug)]
pub struct LinearConstraints<const N: usize> {
    pub equalities: Vec<(SVector<f64, N>, f64)>,
    pub inequalities: Vec<(SVector<f64, N>, f64)>,
    pub lower: SVector<f64, N>,
    pub upper: SVector<f64, N>,
}

impl<const N: usize> LinearConstraints<N> {
    pub fn unbounded() -> Self {
        LinearConstraints {
            equalities: Vec::new(),
            inequalities: Vec::new(),
            lower: SVector::repeat(f64::NEG_INFINITY),
            upper: SVector::repeat(f64::INFINITY),
        }
    }

    /// Largest violation of any row or bound (0 when feasible).
    pub fn violation(&self, x: &SVector<f64, N>) -> f64 {
        let mut v = 0.0f64;
        for (a, b) in &self.equalities {
            v = v.max((a.dot(x) - b).abs());
        }
        for (a, b) in &self.inequalities {
            v = v.max(a.dot(x) - b);
        }
        for i in 0..N {
            v = v.max(self.lower[i] - x[i]).max(x[i] - self.upper[i]);
        }
        v
    }

    /// The violations as penalty residuals √ρ·(…), appended to `out`.
    fn penalty_rows(&self, x: &SVector<f64, N>, sqrt_rho: f64, out: &mut Vec<f64>) {
        for (a, b) in &self.equalities {
            out.push(sqrt_rho * (a.dot(x) - b));
        }
        for (a, b) in &self.inequalities {
            out.push(sqrt_rho * (a.dot(x) - b).max(0.0));
        }
        for i in 0..N {
            if self.lower[i].is_finite() {
                out.push(sqrt_rho * (self.lower[i] - x[i]).max(0.0));
            }
            if self.upper[i].is_finite() {
                out.push(sqrt_rho * (x[i] - self.upper[i]).max(0.0));
            }
        }
    }
}

#[derive(Clone, Copy, Debug)]
pub struct LmOptions {
    pub method: Method,
    pub max_iter: usize,
    /// Stop once ½‖r‖² is below this.
    pub tol_cost: f64,
    /// ρ of the penalty method.
    pub penalty: f64,
}

impl Default for LmOptions {
    fn default() -> Self {
        LmOptions {
            method: Method::Sqp,
            max_iter: 100,
            tol_cost: 1e-20,
            penalty: 1e8,
        }
    }
}

#[derive(Clone, Debug)]
pub struct LmResult<const N: usize> {
    pub x: SVector<f64, N>,
    /// ½‖r(x)‖² of the original residual (without penalty rows).
    pub cost: f64,
    pub violation: f64,
    pub iterations: usize,
    pub evaluations: usize,
}

/// The constraint rows feasible for infeasible starts: first steps may raise the cost.
const FEASIBLE: f64 = 1e-9;

/// Minimizes ½‖r(x)‖² under `cons` from `x0`. `r` returns `None` where it is undefined (e.g. an
/// impact without impulses inside the friction cones); such trial points are rejected.
pub fn minimize<const N: usize, F>(
    mut r: F,
    x0: &SVector<f64, N>,
    cons: &LinearConstraints<N>,
    opts: &LmOptions,
) -> Result<LmResult<N>, GaitError>
where
    F: FnMut(&SVector<f64, N>) -> Option<DVector<f64>>,
{
    let sqrt_rho = opts.penalty.sqrt();
    let mut evaluations = 0usize;
    // The minimized residual: r itself (SQP) or r with the penalty rows.
    let mut eval = |x: &SVector<f64, N>| -> Option<(DVector<f64>, f64)> {
        evaluations += 1;
        let base = r(x)?;
        let cost = 0.5 * base.norm_squared();
        if !cost.is_finite() {
            return None;
        }
        Some(match opts.method {
            Method::Sqp => (base, cost),
            Method::Penalty => {
                let mut v: Vec<f64> = base.iter().copied().collect();
                cons.penalty_rows(x, sqrt_rho, &mut v);
                (DVector::from_vec(v), cost)
            }
        })
    };
    let mut x = *x0;
    let (mut res, mut cost) = eval(&x).ok_or_else(|| GaitError::Infeasible {
        reason: "the residual is undefined at the start point".into(),
    })?;
    let mut merit = 0.5 * res.norm_squared();
    let mut lambda = 1e-3;
    let mut iterations = 0;
    while iterations < opts.max_iter && merit > opts.tol_cost {
        iterations += 1;
        let jac = jacobian(&mut eval, &x, &res);
        let jtj = jac.transpose() * &jac;
        let jtr = jac.transpose() * &res;
        let infeasible_start = opts.method == Method::Sqp && cons.violation(&x) > FEASIBLE;
        let mut accepted = false;
        for _ in 0..12 {
            let d = match opts.method {
                // A failed QP (badly scaled J across a contact switch) is a rejected step.
                Method::Sqp => sqp_step(&jtj, &jtr, lambda, &x, cons).unwrap_or(None),
                Method::Penalty => penalty_step(&jtj, &jtr, lambda),
            };
            let Some(d) = d else {
                lambda *= 4.0;
                continue;
            };
            let predicted = -(jtr.dot(&d) + 0.5 * d.dot(&(&jtj * &d)));
            let x_new = x + SVector::<f64, N>::from_iterator(d.iter().copied());
            if let Some((res_new, cost_new)) = eval(&x_new) {
                let merit_new = 0.5 * res_new.norm_squared();
                if merit_new < merit || infeasible_start {
                    let ratio = (merit - merit_new) / predicted.max(f64::MIN_POSITIVE);
                    lambda = if ratio > 0.75 {
                        (lambda / 3.0).max(1e-12)
                    } else if ratio < 0.25 {
                        lambda * 2.0
                    } else {
                        lambda
                    };
                    let small = d.norm() < 1e-15 * (1.0 + x.norm());
                    x = x_new;
                    res = res_new;
                    cost = cost_new;
                    merit = merit_new;
                    accepted = !small;
                    break;
                }
            }
            lambda *= 4.0;
        }
        if !accepted {
            break;
        }
    }
    Ok(LmResult {
        x,
        cost,
        violation: cons.violation(&x),
        iterations,
        evaluations,
    })
}

/// Checks that the constraint set is not empty (the QP nearest `x0` exists).
pub fn check_feasible<const N: usize>(
    cons: &LinearConstraints<N>,
    x0: &SVector<f64, N>,
) -> Result<(), GaitError> {
    let id = DMatrix::identity(N, N);
    sqp_step(&id, &DVector::zeros(N), 0.0, x0, cons).map(|_| ())
}

fn jacobian<const N: usize>(
    eval: &mut impl FnMut(&SVector<f64, N>) -> Option<(DVector<f64>, f64)>,
    x: &SVector<f64, N>,
    res: &DVector<f64>,
) -> DMatrix<f64> {
    let mut jac = DMatrix::zeros(res.len(), N);
    for i in 0..N {
        let h = 1e-7 * x[i].abs().max(1.0);
        let mut xp = *x;
        xp[i] += h;
        let column = match eval(&xp) {
            Some((rp, _)) if rp.len() == res.len() => (rp - res) / h,
            _ => {
                let mut xm = *x;
                xm[i] -= h;
                match eval(&xm) {
                    Some((rm, _)) if rm.len() == res.len() => (res - rm) / h,
                    _ => DVector::zeros(res.len()),
                }
            }
        };
        jac.set_column(i, &column);
    }
    jac
}

fn damped(jtj: &DMatrix<f64>, lambda: f64) -> DMatrix<f64> {
    let mut h = jtj.clone();
    let scale = jtj.diagonal().max().max(1e-12);
    for i in 0..h.nrows() {
        h[(i, i)] += lambda * (jtj[(i, i)] + 1e-9 * scale);
    }
    h
}

fn penalty_step(jtj: &DMatrix<f64>, jtr: &DVector<f64>, lambda: f64) -> Option<DVector<f64>> {
    damped(jtj, lambda).cholesky().map(|c| c.solve(&-jtr))
}

/// The damped Gauss–Newton step under the linearized (here exact) linear constraints. `Ok(None)`
/// never happens for a consistent constraint set; an empty one is [`GaitError::Infeasible`].
fn sqp_step<const N: usize>(
    jtj: &DMatrix<f64>,
    jtr: &DVector<f64>,
    lambda: f64,
    x: &SVector<f64, N>,
    cons: &LinearConstraints<N>,
) -> Result<Option<DVector<f64>>, GaitError> {
    let h = damped(jtj, lambda);
    let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
    for j in 0..N {
        for i in 0..=j {
            if h[(i, j)] != 0.0 {
                pi.push(i);
                pj.push(j);
                pv.push(h[(i, j)]);
            }
        }
    }
    let p = CscMatrix::new_from_triplets(N, N, pi, pj, pv);
    let (mut ai, mut aj, mut av, mut b) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut push_row = |a: &SVector<f64, N>, rhs: f64, b: &mut Vec<f64>| {
        let scale = a.norm().max(1e-300);
        let row = b.len();
        for j in 0..N {
            if a[j] != 0.0 {
                ai.push(row);
                aj.push(j);
                av.push(a[j] / scale);
            }
        }
        b.push(rhs / scale);
    };
    for (a, rhs) in &cons.equalities {
        push_row(a, rhs - a.dot(x), &mut b);
    }
    let n_eq = b.len();
    for (a, rhs) in &cons.inequalities {
        push_row(a, rhs - a.dot(x), &mut b);
    }
    for i in 0..N {
        let mut e = SVector::<f64, N>::zeros();
        e[i] = 1.0;
        if cons.upper[i].is_finite() {
            push_row(&e, cons.upper[i] - x[i], &mut b);
        }
        if cons.lower[i].is_finite() {
            push_row(&(-e), x[i] - cons.lower[i], &mut b);
        }
    }
    let m = b.len();
    let a = CscMatrix::new_from_triplets(m, N, ai, aj, av);
    let mut cones = Vec::new();
    if n_eq > 0 {
        cones.push(ZeroConeT(n_eq));
    }
    if m > n_eq {
        cones.push(NonnegativeConeT(m - n_eq));
    }
    let settings = DefaultSettings {
        verbose: false,
        tol_gap_abs: 1e-13,
        tol_gap_rel: 1e-12,
        tol_feas: 1e-12,
        max_iter: 100,
        ..DefaultSettings::default()
    };
    let mut solver =
        DefaultSolver::new(&p, jtr.as_slice(), &a, &b, &cones, settings).map_err(|e| {
            GaitError::Solver {
                status: format!("{e:?}"),
            }
        })?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {
            Ok(Some(DVector::from_column_slice(&solver.solution.x)))
        }
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            Err(GaitError::Infeasible {
                reason:
                    "the linear constraints (contact bound (3.33), speed (3.34) and the bounds) \
                         have no common point"
                        .into(),
            })
        }
        _ => Ok(None),
    }
}
