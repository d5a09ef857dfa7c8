//! expm and the ZOH discretization against closed forms and fine RK4 integration, and the
//! discrete observer against the continuous one.

mod common;

use baselines::control::{discretize_zoh, expm, kalman_gain, lqr, ControlError, DiscreteObserver};
use common::*;
use env_core::rng::Rng;
use nalgebra::{DMatrix, DVector};

#[test]
fn expm_of_rotation_generator_is_a_rotation() {
    // Norms from 1e-3 to 1e3 exercise every Padé degree and many squarings.
    for &w in &[1e-3, 0.1, 0.9, 2.0, 5.0, 40.0, 1000.0] {
        let a = DMatrix::from_row_slice(2, 2, &[0.0, w, -w, 0.0]);
        let e = expm(&a).unwrap();
        let want = DMatrix::from_row_slice(2, 2, &[w.cos(), w.sin(), -w.sin(), w.cos()]);
        let tol = 1e-15 * w.max(1.0) * 10.0;
        assert!((&e - &want).amax() < tol, "w = {w}: {e} vs {want}");
    }
}

#[test]
fn expm_of_jordan_block_is_the_truncated_series() {
    // J = λI + N with N nilpotent: e^J = e^λ (I + N + N²/2 + N³/6).
    let lambda = -1.3;
    let mut j = DMatrix::from_diagonal_element(4, 4, lambda);
    for i in 0..3 {
        j[(i, i + 1)] = 1.0;
    }
    let e = expm(&(j * 3.0)).unwrap();
    let el = (3.0 * lambda).exp();
    for i in 0..4 {
        for k in i..4 {
            let p = (k - i) as i32;
            let fact = [1.0, 1.0, 2.0, 6.0][p as usize];
            let want = el * 3f64.powi(p) / fact;
            assert!(
                (e[(i, k)] - want).abs() < 1e-13 * want.abs().max(1e-3),
                "({i},{k})"
            );
        }
    }
}

#[test]
fn expm_of_diagonalizable_matrix_matches_eigen_form() {
    let mut rng = Rng::new(11);
    for &scale in &[0.01, 1.0, 8.0] {
        let v = random_matrix(&mut rng, 5, 5) + DMatrix::identity(5, 5) * 3.0;
        let d: Vec<f64> = (0..5).map(|i| scale * (i as f64 - 2.5)).collect();
        let v_inv = v.clone().try_inverse().unwrap();
        let a = &v * DMatrix::from_diagonal(&DVector::from_vec(d.clone())) * &v_inv;
        let want = &v
            * DMatrix::from_diagonal(&DVector::from_iterator(5, d.iter().map(|x| x.exp())))
            * &v_inv;
        assert!(rel_err(&expm(&a).unwrap(), &want) < 1e-12, "scale {scale}");
    }
}

#[test]
fn zoh_matches_fine_rk4_of_the_held_input() {
    let (a, b) = flat_ab();
    let dt = 0.002;
    let (phi, gamma) = discretize_zoh(&a, &b, dt).unwrap();
    let x0 = DVector::from_vec(vec![0.01, -0.02, 0.03, 0.01, 0.1, -0.2, 0.3, 0.05]);
    let u = DVector::from_vec(vec![12.0, -30.0]);
    let mut x = x0.clone();
    let steps = 400;
    for _ in 0..steps {
        x = rk4(&x, dt / steps as f64, |x| &a * x + &b * &u);
    }
    let x_zoh = &phi * &x0 + &gamma * &u;
    assert!(
        (&x - &x_zoh).norm() < 1e-11 * x.norm(),
        "{}",
        (&x - &x_zoh).norm()
    );
    // Forward Euler is not even close at 2 ms because of the 80 rad/s foot mode.
    let euler = &x0 + (&a * &x0 + &b * &u) * dt;
    assert!((&x - &euler).norm() > 1e3 * (&x - &x_zoh).norm());
}

#[test]
fn zoh_rejects_bad_arguments() {
    let (a, b) = flat_ab();
    let err = discretize_zoh(&a, &b, 0.0).unwrap_err();
    assert!(
        matches!(err, ControlError::InvalidValue { name: "dt", .. }),
        "{err}"
    );
    let err = discretize_zoh(&a, &b.rows(0, 6).into_owned(), 0.01).unwrap_err();
    assert!(
        matches!(err, ControlError::Shape { name: "B", .. }),
        "{err}"
    );
    let err = expm(&DMatrix::zeros(2, 3)).unwrap_err();
    assert!(
        matches!(err, ControlError::Shape { name: "A", .. }),
        "{err}"
    );
}

fn flat_observer() -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let (a, b) = flat_ab();
    let c = config_output(4);
    let mut q_o = DMatrix::zeros(8, 8);
    q_o.view_mut((4, 4), (4, 4)).fill_with_identity();
    let f = kalman_gain(&a, &c, &q_o, &(DMatrix::identity(4, 4) * 1e-4)).unwrap();
    (a, b, c, f)
}

#[test]
fn discrete_observer_step_matches_fine_rk4_of_the_continuous_observer() {
    let (a, b, c, f) = flat_observer();
    let dt = 0.002;
    let obs = DiscreteObserver::new(&a, &b, &c, &f, dt).unwrap();
    let x0 = DVector::from_vec(vec![0.02, -0.01, 0.04, 0.0, 0.3, -0.1, 0.2, 0.1]);
    let u = DVector::from_vec(vec![-150.0, 40.0]);
    let y = DVector::from_vec(vec![0.03, -0.015, 0.05, 0.01]);
    let mut next = DVector::zeros(8);
    obs.step_into(&x0, &u, &y, &mut next);
    let mut x = x0.clone();
    let steps = 1000;
    for _ in 0..steps {
        x = rk4(&x, dt / steps as f64, |x| {
            &a * x + &b * &u + &f * (&y - &c * x)
        });
    }
    assert!(
        (&x - &next).norm() < 1e-10 * x.norm(),
        "{}",
        (&x - &next).norm()
    );
}

#[test]
fn discrete_observer_equals_spec_form_when_unclipped() {
    // With u = −Kx̂ the robust form is the ZOH of x̂̇ = A_s x̂ + F y (spec §4) exactly.
    let (a, b, c, f) = flat_observer();
    let k = lqr(
        &a,
        &b,
        &DMatrix::identity(8, 8),
        &(DMatrix::identity(2, 2) * 1e-2),
    )
    .unwrap()
    .k;
    let dt = 0.002;
    let x0 = DVector::from_vec(vec![0.02, -0.01, 0.04, 0.0, 0.3, -0.1, 0.2, 0.1]);
    let y = DVector::from_vec(vec![0.03, -0.015, 0.05, 0.01]);
    // Over one step u is held at −K x̂₀, so compare with the spec form integrated the same way.
    let u = -&k * &x0;
    let obs = DiscreteObserver::new(&a, &b, &c, &f, dt).unwrap();
    let mut next = DVector::zeros(8);
    obs.step_into(&x0, &u, &y, &mut next);
    let (phi_s, gamma_s) = discretize_zoh(&(&a - &f * &c), &f, dt).unwrap();
    let (_, gamma_u) = discretize_zoh(&(&a - &f * &c), &b, dt).unwrap();
    let spec = &phi_s * &x0 + &gamma_s * &y + &gamma_u * &u;
    assert!((&spec - &next).norm() < 1e-12 * next.norm());
}

#[test]
fn observer_estimate_converges_to_the_plant_state() {
    let (a, b, c, f) = flat_observer();
    let dt = 0.002;
    let obs = DiscreteObserver::new(&a, &b, &c, &f, dt).unwrap();
    let (phi, gamma) = discretize_zoh(&a, &b, dt).unwrap();
    let mut q = DMatrix::identity(8, 8);
    q[(3, 3)] = 1e4;
    let k = lqr(&a, &b, &q, &(DMatrix::identity(2, 2) * 1e-2))
        .unwrap()
        .k;
    let mut x = DVector::from_vec(vec![0.02, 0.0, -0.03, 0.01, 0.1, 0.0, -0.1, 0.0]);
    let mut x_hat = DVector::zeros(8);
    let mut next = DVector::zeros(8);
    let e0 = (&x - &x_hat).norm();
    // The observer holds y over each step, so its error lags the moving plant by O(dt·ẏ); it
    // vanishes as the controlled plant comes to rest.
    // Peak errors over the half-second windows before 3 s and before 6 s (the error oscillates).
    let (mut e_half, mut e_end) = (0.0f64, 0.0f64);
    for step in 0..3000 {
        let e = (&x - &x_hat).norm();
        if (1250..1500).contains(&step) {
            e_half = e_half.max(e);
        } else if step >= 2750 {
            e_end = e_end.max(e);
        }
        let u = -&k * &x_hat;
        let y = &c * &x;
        obs.step_into(&x_hat, &u, &y, &mut next);
        x_hat.copy_from(&next);
        x = &phi * &x + &gamma * &u;
    }
    // The slowest sampled mode is the lightly damped 80 rad/s foot mode (|z| = 0.99825 per step,
    // e^(-0.88 t)): 3 s divide the error by about 14.
    assert!(
        e_end < 1e-2 * e0,
        "estimate error {e_end:e} before 6 s (initial {e0:e})"
    );
    assert!(
        e_end < 0.2 * e_half,
        "estimate error stopped decaying: {e_half:e} at 3 s, {e_end:e} at 6 s"
    );
    assert!(
        x.norm() < 1e-2 * e0,
        "closed loop with observer did not settle: |x| = {}",
        x.norm()
    );
}
