//! CARE/LQR against the spec's reference numbers (spec §6), analytic solutions, the defining
//! equation on random systems, and the error cases.

mod common;

use baselines::control::{kalman_gain, lqr, solve_care, sorted_eigenvalues, ControlError};
use common::*;
use env_core::rng::Rng;
use nalgebra::{Complex, DMatrix};

fn care_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> f64 {
    let g = b * r.clone().try_inverse().unwrap() * b.transpose();
    let res = a.transpose() * p + p * a - p * &g * p + q;
    // Backward-error scale: the size of the terms' rounding, ‖A‖‖P‖ and ‖G‖‖P‖².
    let scale = 2.0 * a.norm() * p.norm() + g.norm() * p.norm_squared() + q.norm();
    res.norm() / scale
}

fn assert_eigs(got: &[Complex<f64>], want: &[(f64, f64)], tol: f64) {
    assert_eq!(got.len(), want.len());
    let mut want: Vec<Complex<f64>> = want.iter().map(|&(re, im)| Complex::new(re, im)).collect();
    want.sort_by(|x, y| x.re.total_cmp(&y.re).then(x.im.total_cmp(&y.im)));
    for (g, w) in got.iter().zip(&want) {
        assert!((g - w).norm() < tol, "eigenvalue {g} vs spec {w}");
    }
}

#[test]
fn flat_foot_lqr_reproduces_spec_gain_and_poles() {
    let (a, b) = flat_ab();
    let (q, r) = (DMatrix::identity(8, 8), DMatrix::identity(2, 2));
    let d = lqr(&a, &b, &q, &r).unwrap();
    #[rustfmt::skip]
    let k_spec = DMatrix::<f64>::from_row_slice(2, 8, &[
        3945.28, 2361.66, 2377.86, 0.0, 2191.12, 967.553, 968.761, 0.0,
        0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 11.0905,
    ]);
    for i in 0..2 {
        for j in 0..8 {
            let (got, want) = (d.k[(i, j)], k_spec[(i, j)]);
            let tol = if want == 0.0 { 1e-6 } else { 5e-6 * want.abs() };
            assert!((got - want).abs() <= tol, "K[{i},{j}] = {got}, spec {want}");
        }
    }
    // The l-block is a double integrator with an analytic gain [1, √(2 m2 + 1)].
    assert!((d.k[(1, 3)] - 1.0).abs() < 1e-10);
    assert!((d.k[(1, 7)] - 123f64.sqrt()).abs() < 1e-9);
    assert_eigs(
        &d.closed_loop_eigenvalues,
        &[
            (-14.125676, 78.611461),
            (-14.125676, -78.611461),
            (-4.137040, 0.0),
            (-4.070105, 0.0),
            (-1.514557, 0.0),
            (-1.510599, 0.0),
            (-0.090906, 0.090164),
            (-0.090906, -0.090164),
        ],
        2e-6,
    );
    let res = care_residual(&a, &b, &q, &r, &d.p);
    assert!(res < 1e-13, "relative CARE residual {res:e}");
    assert!(rel_err(&d.p, &d.p.transpose()) == 0.0);
}

#[test]
fn flat_foot_example_observer_and_unstable_as() {
    let (a, b) = flat_ab();
    let c = config_output(4);
    let f = kalman_gain(&a, &c, &DMatrix::identity(8, 8), &DMatrix::identity(4, 4)).unwrap();
    assert_eq!(f.shape(), (8, 4));
    assert_eigs(
        &sorted_eigenvalues(&(&a - &f * &c)),
        &[
            (-5.06108, 0.0),
            (-2.74603, 0.63372),
            (-2.74603, -0.63372),
            (-1.15722, 0.0),
            (-0.86603, 0.5),
            (-0.86603, -0.5),
            (-0.70596, 79.88175),
            (-0.70596, -79.88175),
        ],
        2e-5,
    );
    let k = lqr(&a, &b, &DMatrix::identity(8, 8), &DMatrix::identity(2, 2))
        .unwrap()
        .k;
    let a_s = &a - &b * &k - &f * &c;
    let eigs = sorted_eigenvalues(&a_s);
    let top = eigs.last().unwrap();
    assert!(
        (top.re - 51.9577).abs() < 1e-4 && top.im == 0.0,
        "max eig(A_s) = {top}"
    );
}

#[test]
fn double_integrator_matches_analytic_riccati() {
    // ẍ = u, Q = diag(q1, q2), R = r: K = [√(q1/r), √(q2/r + 2√(q1/r))].
    let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
    let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
    for &(q1, q2, r) in &[(1.0, 1.0, 1.0), (100.0, 0.1, 1e-3), (1e-4, 5.0, 2.0)] {
        let q = DMatrix::from_row_slice(2, 2, &[q1, 0.0, 0.0, q2]);
        let d = lqr(&a, &b, &q, &DMatrix::from_element(1, 1, r)).unwrap();
        let k1 = (q1 / r).sqrt();
        let k2 = (q2 / r + 2.0 * k1).sqrt();
        assert!(
            (d.k[(0, 0)] - k1).abs() < 1e-10 * k1,
            "{} vs {k1}",
            d.k[(0, 0)]
        );
        assert!(
            (d.k[(0, 1)] - k2).abs() < 1e-10 * k2,
            "{} vs {k2}",
            d.k[(0, 1)]
        );
    }
}

#[test]
fn random_stabilizable_systems_solve_the_care() {
    let mut rng = Rng::new(7);
    let mut worst = 0.0f64;
    for trial in 0..100 {
        let n = 2 + trial % 11;
        let m = 1 + trial % 3;
        let a = random_matrix(&mut rng, n, n) * 2.0;
        let b = random_matrix(&mut rng, n, m);
        let lq = random_matrix(&mut rng, n, n);
        let q = &lq * lq.transpose() + DMatrix::identity(n, n) * 1e-3;
        let lr = random_matrix(&mut rng, m, m);
        let r = &lr * lr.transpose() + DMatrix::identity(m, m) * 0.1;
        let d = lqr(&a, &b, &q, &r).unwrap_or_else(|e| panic!("trial {trial}: {e}"));
        let res = care_residual(&a, &b, &q, &r, &d.p);
        worst = worst.max(res);
        assert!(res < 1e-13, "trial {trial} (n={n}): residual {res:e}");
        // The stabilizing solution is the unique one with Re eig(A − BK) < 0.
        assert!(
            d.closed_loop_eigenvalues.iter().all(|l| l.re < 0.0),
            "trial {trial}"
        );
        assert_eq!(solve_care(&a, &b, &q, &r).unwrap(), d.p);
    }
    println!("worst relative CARE residual over 100 systems: {worst:e}");
}

#[test]
fn shape_and_weight_errors_name_the_argument() {
    let (a, b) = flat_ab();
    let q = DMatrix::identity(8, 8);
    let r = DMatrix::identity(2, 2);
    let err = lqr(&a.columns(0, 7).into_owned(), &b, &q, &r).unwrap_err();
    assert!(
        matches!(err, ControlError::Shape { name: "A", .. }),
        "{err}"
    );
    let err = lqr(&a, &b.rows(0, 7).into_owned(), &q, &r).unwrap_err();
    assert!(
        matches!(err, ControlError::Shape { name: "B", .. }),
        "{err}"
    );
    let err = lqr(&a, &b, &DMatrix::identity(7, 7), &r).unwrap_err();
    assert!(
        matches!(err, ControlError::Shape { name: "Q", .. }),
        "{err}"
    );
    let err = lqr(&a, &b, &q, &DMatrix::identity(3, 3)).unwrap_err();
    assert!(
        matches!(err, ControlError::Shape { name: "R", .. }),
        "{err}"
    );

    let mut q_asym = q.clone();
    q_asym[(0, 1)] = 0.5;
    let err = lqr(&a, &b, &q_asym, &r).unwrap_err();
    assert!(
        matches!(err, ControlError::NotSymmetric { name: "Q", .. }),
        "{err}"
    );
    let mut q_indef = q.clone();
    q_indef[(2, 2)] = -1.0;
    let err = lqr(&a, &b, &q_indef, &r).unwrap_err();
    assert!(
        matches!(err, ControlError::NotDefinite { name: "Q", .. }),
        "{err}"
    );
    let err = lqr(&a, &b, &q, &DMatrix::from_diagonal_element(2, 2, 0.0)).unwrap_err();
    assert!(
        matches!(err, ControlError::NotDefinite { name: "R", .. }),
        "{err}"
    );
    let mut a_nan = a.clone();
    a_nan[(3, 3)] = f64::NAN;
    let err = lqr(&a_nan, &b, &q, &r).unwrap_err();
    assert!(
        matches!(err, ControlError::NonFinite { name: "A" }),
        "{err}"
    );
    assert!(err
        .to_string()
        .contains("A must contain only finite numbers"));
}

#[test]
fn unstabilizable_pair_is_rejected() {
    // An unstable mode (λ = 0.7) that B cannot reach, hidden by a random similarity transform.
    let mut rng = Rng::new(3);
    let mut a0 = random_matrix(&mut rng, 4, 4);
    for j in 0..3 {
        a0[(3, j)] = 0.0;
    }
    a0[(3, 3)] = 0.7;
    let mut b0 = random_matrix(&mut rng, 4, 1);
    b0[(3, 0)] = 0.0;
    let t = random_matrix(&mut rng, 4, 4) + DMatrix::identity(4, 4) * 2.0;
    let t_inv = t.clone().try_inverse().unwrap();
    let a = &t * &a0 * &t_inv;
    let b = &t * &b0;
    let err = lqr(&a, &b, &DMatrix::identity(4, 4), &DMatrix::identity(1, 1)).unwrap_err();
    match err {
        ControlError::NotStabilizable { eigenvalue_re, .. } => {
            assert!((eigenvalue_re - 0.7).abs() < 1e-8)
        }
        other => panic!("expected NotStabilizable, got {other}"),
    }
    // The same uncontrollable mode made stable is fine: the pair is then stabilizable.
    a0[(3, 3)] = -0.7;
    let a = &t * &a0 * &t_inv;
    let d = lqr(&a, &b, &DMatrix::identity(4, 4), &DMatrix::identity(1, 1)).unwrap();
    assert!(d
        .closed_loop_eigenvalues
        .iter()
        .any(|l| (l.re + 0.7).abs() < 1e-8));
}

#[test]
fn undetectable_mode_on_the_imaginary_axis_has_no_stabilizing_solution() {
    // Observer dual: an undamped oscillator measured by nothing is not detectable.
    let a = DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, -4.0, 0.0, 0.0, 0.0, 0.0, -1.0]);
    let c = DMatrix::from_row_slice(1, 3, &[0.0, 0.0, 1.0]);
    let err = kalman_gain(&a, &c, &DMatrix::identity(3, 3), &DMatrix::identity(1, 1)).unwrap_err();
    assert!(matches!(err, ControlError::NotStabilizable { .. }), "{err}");
    assert!(err.to_string().contains("not detectable"), "{err}");
}
