//! The continuous algebraic Riccati equation AᵀP + PA − PBR⁻¹BᵀP + Q = 0 and the LQR gain.
//!
//! Method: the stabilizing solution spans the stable invariant subspace [I; P] of the Hamiltonian
//! H = [[A, −G], [−Q, −Aᵀ]] (G = BR⁻¹Bᵀ). The matrix sign function W = sign(H), by Newton's iteration
//! with determinant scaling (Byers 1987), gives it through (W + I)[I; P] = 0, solved in the least-squares
//! sense. That estimate is then polished by Newton–Kleinman steps, each an exact Lyapunov solve with
//! the current closed loop, which restores the accuracy the sign iteration loses on badly scaled H
//! (the flat-foot model mixes a 80 rad/s foot mode with a 0.09 rad/s drift). The Lyapunov solves
//! use the Kronecker form, O(n⁶): meant for the small models of this suite (up to a few tens of
//! states).

use super::validate;
use super::ControlError;
use nalgebra::{Complex, DMatrix};

/// The LQR design for ẋ = Ax + Bu with cost ∫ xᵀQx + uᵀRu: u = −Kx.
#[derive(Clone, Debug)]
pub struct Lqr {
    /// Gain K = R⁻¹BᵀP, shape (m, n).
    pub k: DMatrix<f64>,
    /// Stabilizing solution P of the CARE, shape (n, n), symmetric positive semidefinite.
    pub p: DMatrix<f64>,
    /// eig(A − BK), sorted by real part then imaginary part.
    pub closed_loop_eigenvalues: Vec<Complex<f64>>,
}

/// The argument names used in error messages: the primal problem or its observer dual.
#[derive(Clone, Copy)]
pub(crate) struct Names {
    pub a: &'static str,
    pub b: &'static str,
    pub q: &'static str,
    pub r: &'static str,
    pub pair: &'static str,
}

const PRIMAL: Names = Names {
    a: "A",
    b: "B",
    q: "Q",
    r: "R",
    pair: "(A, B) is not stabilizable",
};

const MAX_SIGN_ITERATIONS: usize = 100;
const MAX_NEWTON_STEPS: usize = 20;
/// Modes with Re λ above −tol·max(1, ‖A‖) count as unstable in the stabilizability test.
const UNSTABLE_TOL: f64 = 1e-9;
/// A PBH singular value below this (relative to ‖[A B]‖) marks a mode as uncontrollable.
const PBH_TOL: f64 = 1e-10;

/// Stabilizing solution P of AᵀP + PA − PBR⁻¹BᵀP + Q = 0.
pub fn solve_care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>, ControlError> {
    Ok(care(a, b, q, r, PRIMAL)?.0)
}

/// LQR gain, CARE solution and closed-loop eigenvalues.
pub fn lqr(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<Lqr, ControlError> {
    lqr_named(a, b, q, r, PRIMAL)
}

pub(crate) fn lqr_named(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    names: Names,
) -> Result<Lqr, ControlError> {
    let (p, r_inv_bt) = care(a, b, q, r, names)?;
    let k = &r_inv_bt * &p;
    let closed_loop_eigenvalues = sorted_eigenvalues(&(a - b * &k));
    Ok(Lqr {
        k,
        p,
        closed_loop_eigenvalues,
    })
}

/// Eigenvalues of a real square matrix, sorted by (real, imaginary) part.
pub fn sorted_eigenvalues(m: &DMatrix<f64>) -> Vec<Complex<f64>> {
    let mut e: Vec<Complex<f64>> = m.complex_eigenvalues().iter().copied().collect();
    e.sort_by(|x, y| x.re.total_cmp(&y.re).then(x.im.total_cmp(&y.im)));
    e
}

/// Returns P and R⁻¹Bᵀ.
fn care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    names: Names,
) -> Result<(DMatrix<f64>, DMatrix<f64>), ControlError> {
    let n = validate::square(names.a, a)?;
    if b.nrows() != n || b.ncols() == 0 {
        return Err(ControlError::Shape {
            name: names.b,
            expected: format!("({n}, m) with m >= 1 (rows must match {})", names.a),
            got: b.shape(),
        });
    }
    validate::finite(names.b, b)?;
    let m = b.ncols();
    validate::shape(names.q, q, n, n)?;
    validate::shape(names.r, r, m, m)?;
    let q = validate::weight(names.q, q, false)?;
    let r = validate::weight(names.r, r, true)?;
    check_stabilizable(a, b, names)?;

    let r_chol = r.clone().cholesky().ok_or(ControlError::NotDefinite {
        name: names.r,
        required: "symmetric positive definite",
        min_eigenvalue: 0.0,
    })?;
    let r_inv_bt = r_chol.solve(&b.transpose());
    let g = b * &r_inv_bt;
    let g = (&g + g.transpose()) * 0.5;

    let p0 = sign_function_estimate(a, &g, &q)?;
    let p = newton_kleinman(a, &g, &q, p0)?;
    Ok((p, r_inv_bt))
}

/// PBH test on every mode with Re λ ≥ 0: rank [A − λI, B] = n.
fn check_stabilizable(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    names: Names,
) -> Result<(), ControlError> {
    let n = a.nrows();
    let m = b.ncols();
    let scale = a.norm().max(b.norm()).max(f64::MIN_POSITIVE);
    let unstable_tol = UNSTABLE_TOL * a.norm().max(1.0);
    for lambda in a.complex_eigenvalues().iter() {
        if lambda.re < -unstable_tol {
            continue;
        }
        let mut pbh = DMatrix::<Complex<f64>>::zeros(n, n + m);
        for i in 0..n {
            for j in 0..n {
                pbh[(i, j)] = Complex::new(a[(i, j)], 0.0);
            }
            pbh[(i, i)] -= lambda;
            for j in 0..m {
                pbh[(i, n + j)] = Complex::new(b[(i, j)], 0.0);
            }
        }
        let sigma = pbh
            .singular_values()
            .iter()
            .fold(f64::INFINITY, |acc, &s| acc.min(s));
        if sigma < PBH_TOL * scale {
            return Err(ControlError::NotStabilizable {
                pair: names.pair,
                eigenvalue_re: lambda.re,
                eigenvalue_im: lambda.im,
                pbh_sigma: sigma,
            });
        }
    }
    Ok(())
}

fn no_solution(reason: impl Into<String>) -> ControlError {
    ControlError::NoStabilizingSolution {
        reason: reason.into(),
    }
}

/// P from the stable invariant subspace of H via sign(H).
fn sign_function_estimate(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    q: &DMatrix<f64>,
) -> Result<DMatrix<f64>, ControlError> {
    let n = a.nrows();
    let n2 = 2 * n;
    let mut z = DMatrix::<f64>::zeros(n2, n2);
    z.view_mut((0, 0), (n, n)).copy_from(a);
    z.view_mut((0, n), (n, n)).copy_from(&(-g));
    z.view_mut((n, 0), (n, n)).copy_from(&(-q));
    z.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));

    let imaginary_axis = || {
        no_solution("the Hamiltonian has eigenvalues on the imaginary axis (is (Q, A) detectable?)")
    };
    let mut scaling = true;
    let mut converged = false;
    for _ in 0..MAX_SIGN_ITERATIONS {
        let lu = z.clone().lu();
        let log_det: f64 = lu.u().diagonal().iter().map(|d| d.abs().ln()).sum();
        let z_inv = lu.try_inverse().ok_or_else(imaginary_axis)?;
        if !log_det.is_finite() {
            return Err(imaginary_axis());
        }
        let c = if scaling {
            (log_det / n2 as f64).exp()
        } else {
            1.0
        };
        let next = (&z / c + z_inv * c) * 0.5;
        let change = (&next - &z).norm() / next.norm();
        z = next;
        if !change.is_finite() {
            return Err(imaginary_axis());
        }
        // Scaling speeds up the start but spoils the final quadratic convergence.
        if change < 1e-2 {
            scaling = false;
        }
        if change < 1e-12 {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(no_solution(
            "the matrix sign iteration of the Hamiltonian did not converge (eigenvalues at or near \
             the imaginary axis)",
        ));
    }
    // (W + I)[I; P] = 0  ⇔  [W12; W22 + I] P = −[W11 + I; W21].
    let mut lhs = DMatrix::<f64>::zeros(n2, n);
    let mut rhs = DMatrix::<f64>::zeros(n2, n);
    lhs.view_mut((0, 0), (n, n))
        .copy_from(&z.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n))
        .copy_from(&(z.view((n, n), (n, n)) + DMatrix::<f64>::identity(n, n)));
    rhs.view_mut((0, 0), (n, n))
        .copy_from(&(-(z.view((0, 0), (n, n)) + DMatrix::<f64>::identity(n, n))));
    rhs.view_mut((n, 0), (n, n))
        .copy_from(&(-z.view((n, 0), (n, n))));
    let p = lhs
        .svd(true, true)
        .solve(&rhs, f64::EPSILON * n2 as f64)
        .map_err(|e| no_solution(format!("the stable subspace is degenerate ({e})")))?;
    Ok((&p + p.transpose()) * 0.5)
}

/// Error-free transformations (Knuth's TwoSum, FMA TwoProduct) for the compensated residual.
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let z = s - a;
    (s, (a - (s - z)) + (b - z))
}

fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    (p, a.mul_add(b, -p))
}

/// A compensated sum of products (Ogita–Rump–Oishi Dot2): as accurate as twice the precision.
#[derive(Clone, Copy, Default)]
struct Dot2 {
    hi: f64,
    lo: f64,
}

impl Dot2 {
    fn add_prod(&mut self, x: f64, y: f64) {
        let (p, e) = two_prod(x, y);
        let (s, q) = two_sum(self.hi, p);
        self.hi = s;
        self.lo += q + e;
    }

    fn add(&mut self, x: f64) {
        let (s, q) = two_sum(self.hi, x);
        self.hi = s;
        self.lo += q;
    }

    fn split(self) -> (f64, f64) {
        two_sum(self.hi, self.lo)
    }
}

/// Res(P) = AᵀP + PA − PGP + Q in compensated arithmetic. Near the solution the terms cancel to
/// far below their size, so a plain f64 residual is rounding noise and Newton's correction from
/// it stalls about cond·ε away from the solution (1e-8 relative on ill-conditioned cases).
fn residual(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    q: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> DMatrix<f64> {
    let n = a.nrows();
    // GP as a double-double pair.
    let mut gp_hi = DMatrix::<f64>::zeros(n, n);
    let mut gp_lo = DMatrix::<f64>::zeros(n, n);
    for i in 0..n {
        for j in 0..n {
            let mut d = Dot2::default();
            for k in 0..n {
                d.add_prod(g[(i, k)], p[(k, j)]);
            }
            let (h, l) = d.split();
            gp_hi[(i, j)] = h;
            gp_lo[(i, j)] = l;
        }
    }
    let mut r = DMatrix::<f64>::zeros(n, n);
    for i in 0..n {
        for j in 0..n {
            let mut d = Dot2::default();
            for k in 0..n {
                d.add_prod(a[(k, i)], p[(k, j)]);
                d.add_prod(p[(i, k)], a[(k, j)]);
                d.add_prod(-p[(i, k)], gp_hi[(k, j)]);
                d.add_prod(-p[(i, k)], gp_lo[(k, j)]);
            }
            d.add(q[(i, j)]);
            r[(i, j)] = d.split().0;
        }
    }
    (&r + r.transpose()) * 0.5
}

/// Newton–Kleinman polishing: (A − GP)ᵀΔ + Δ(A − GP) = −Res(P), P ← P + Δ, while the residual falls.
fn newton_kleinman(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    q: &DMatrix<f64>,
    mut p: DMatrix<f64>,
) -> Result<DMatrix<f64>, ControlError> {
    // Newton's method converges monotonically from a stabilizing start; the f64 residual is at
    // rounding level long before P is, so steps are judged by their size, not by the residual.
    let mut last_step = f64::INFINITY;
    for _ in 0..MAX_NEWTON_STEPS {
        let res = residual(a, g, q, &p);
        let ac = a - g * &p;
        let delta = solve_lyapunov(&ac, &(-&res))?;
        let step = delta.norm();
        if !step.is_finite() || step >= last_step {
            break;
        }
        p += &delta;
        p = (&p + p.transpose()) * 0.5;
        last_step = step;
        if step <= f64::EPSILON * p.norm() {
            break;
        }
    }
    let ac = a - g * &p;
    if ac.complex_eigenvalues().iter().any(|l| l.re >= 0.0) {
        return Err(no_solution(
            "the computed solution does not stabilize A − BK (eigenvalues near the imaginary axis)",
        ));
    }
    Ok(p)
}

/// X with AᵀX + XA = W, by the Kronecker form (I ⊗ Aᵀ + Aᵀ ⊗ I) vec X = vec W.
pub(crate) fn solve_lyapunov(
    a: &DMatrix<f64>,
    w: &DMatrix<f64>,
) -> Result<DMatrix<f64>, ControlError> {
    let n = a.nrows();
    let mut kron = DMatrix::<f64>::zeros(n * n, n * n);
    // Column-major vec: vec(AᵀX) = (I ⊗ Aᵀ) vec X, vec(XA) = (Aᵀ ⊗ I) vec X.
    for blk in 0..n {
        for i in 0..n {
            for j in 0..n {
                kron[(blk * n + i, blk * n + j)] += a[(j, i)];
                kron[(blk * n + i, j * n + i)] += a[(j, blk)];
            }
        }
    }
    let rhs = DMatrix::from_column_slice(n * n, 1, w.as_slice());
    let x = kron
        .lu()
        .solve(&rhs)
        .ok_or_else(|| no_solution("the Lyapunov equation of the closed loop is singular"))?;
    Ok(DMatrix::from_column_slice(n, n, x.as_slice()))
}
