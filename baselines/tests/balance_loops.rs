//! The LQR balance loops closed around the exact (ZOH) linear plants of spec §1–3.

mod common;

use baselines::balance::{BalanceConfig, BalancePlane, LqrBalance};
use baselines::control::{discretize_zoh, ControlError};
use common::*;
use nalgebra::{DMatrix, DVector};

const RHO: f64 = 0.45;
// A plausible frontal model (the dissertation gives none): base 8 kg, body 61 kg at 0.8 m.
const FRONTAL: (f64, f64, f64, f64) = (8.0, 61.0, 12.0, 0.8);

fn build(plane: BalancePlane) -> (LqrBalance, DMatrix<f64>, DMatrix<f64>) {
    let (a, b) = match plane {
        BalancePlane::SagittalFlat => flat_ab(),
        BalancePlane::SagittalGeta => geta_ab(&CH3, RHO),
        BalancePlane::Frontal => frontal_ab(FRONTAL.0, FRONTAL.1, FRONTAL.2, FRONTAL.3),
    };
    let cfg = BalanceConfig::default_for(plane);
    (
        LqrBalance::new(plane, &a, &b, &cfg, FRONTAL.3).unwrap(),
        a,
        b,
    )
}

/// Runs the loop on the exact discrete plant for `steps`; returns the final state and the largest
/// |estimate error| seen in the second half.
fn run(
    ctl: &mut LqrBalance,
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    x0: &[f64],
    steps: usize,
    measure: impl Fn(&DVector<f64>) -> Vec<f64>,
) -> (DVector<f64>, f64) {
    let (phi, gamma) = discretize_zoh(a, b, ctl.dt()).unwrap();
    let mut x = DVector::from_column_slice(x0);
    let mut u = vec![0.0; ctl.input_dim()];
    let mut worst = 0.0f64;
    for step in 0..steps {
        ctl.act(&measure(&x), &mut u).unwrap();
        for (ui, lim) in u.iter().zip(ctl.u_limit()) {
            assert!(ui.abs() <= *lim);
        }
        x = &phi * &x + &gamma * DVector::from_column_slice(&u);
        if step > steps / 2 {
            let e = (DVector::from_column_slice(ctl.estimate()) - &x).amax();
            worst = worst.max(e);
        }
    }
    (x, worst)
}

fn config(x: &DVector<f64>) -> Vec<f64> {
    x.rows(0, x.len() / 2).iter().copied().collect()
}

#[test]
fn flat_loop_recovers_from_a_push() {
    let (mut ctl, a, b) = build(BalancePlane::SagittalFlat);
    ctl.reset(None).unwrap();
    // A hip push: initial forward lean rate of 0.3 rad/s and a small roll.
    let x0 = [0.02, 0.0, -0.02, 0.0, 0.3, 0.0, -0.3, 0.0];
    let (x, worst) = run(&mut ctl, &a, &b, &x0, 5000, config);
    assert!(x.amax() < 1e-3, "flat loop did not settle in 10 s: {x}");
    assert!(worst < 1e-3, "estimate error {worst}");
}

#[test]
fn geta_loop_recovers_from_a_push() {
    let (mut ctl, a, b) = build(BalancePlane::SagittalGeta);
    let x0 = [0.03, -0.03, 0.01, 0.4, -0.4, 0.0];
    let (x, worst) = run(&mut ctl, &a, &b, &x0, 5000, config);
    assert!(x.amax() < 1e-4, "geta loop did not settle: {x}");
    assert!(worst < 1e-4, "estimate error {worst}");
}

#[test]
fn frontal_loop_tracks_the_cop_reference_through_the_measurement_map() {
    let (mut ctl, a, b) = build(BalancePlane::Frontal);
    let l0 = FRONTAL.3;
    ctl.set_cop_reference(0.05).unwrap();
    // The sensors see the COP and the COM, y_COM = y + l0 sin θ; U inverts the small-angle form.
    let measure = |x: &DVector<f64>| vec![x[0], x[0] + l0 * x[1]];
    let (x, _) = run(&mut ctl, &a, &b, &[0.0, 0.02, 0.0, 0.0], 5000, measure);
    assert!(
        (x[0] - 0.05).abs() < 1e-4 && x.rows(1, 3).amax() < 1e-4,
        "{x}"
    );
    assert!((ctl.frontal_desired_cop().unwrap() - 0.05).abs() < 1e-4);
}

#[test]
fn saturated_loop_keeps_an_accurate_estimate() {
    // A push large enough to saturate the ankle for a while. The observer fed with the applied
    // input tracks the plant; the textbook A_s = A − BK − FC observer (which assumes u = −Kx̂) does not.
    let (mut ctl, a, b) = build(BalancePlane::SagittalGeta);
    let (phi, gamma) = discretize_zoh(&a, &b, ctl.dt()).unwrap();
    let c = config_output(3);
    let k = ctl.gain().clone();
    let f = ctl.observer_gain().clone();
    let (phi_s, gamma_s) = discretize_zoh(&(&a - &b * &k - &f * &c), &f, ctl.dt()).unwrap();
    let mut x = DVector::from_column_slice(&[0.0, 0.0, 0.0, 1.2, -1.2, 0.0]);
    let mut x_naive = DVector::zeros(6);
    let mut u = [0.0; 2];
    let (mut saturated, mut err_ours, mut err_naive) = (0, 0.0f64, 0.0f64);
    for _ in 0..1000 {
        let y = &c * &x;
        ctl.act(y.as_slice(), &mut u).unwrap();
        saturated += usize::from(u[0].abs() == 400.0);
        x_naive = &phi_s * &x_naive + &gamma_s * &y;
        x = &phi * &x + &gamma * DVector::from_column_slice(&u);
        err_ours = err_ours.max((DVector::from_column_slice(ctl.estimate()) - &x).amax());
        err_naive = err_naive.max((&x_naive - &x).amax());
    }
    assert!(
        saturated > 10,
        "the push did not saturate the ankle ({saturated} steps)"
    );
    assert!(
        err_naive > 10.0 * err_ours,
        "ours {err_ours}, naive {err_naive}"
    );
}

#[test]
fn act_is_the_clipped_state_feedback_of_the_estimate() {
    let (mut ctl, _, _) = build(BalancePlane::SagittalFlat);
    let x0 = [0.001, 0.0, 0.0, 0.01, 0.0, 0.01, 0.0, 0.0];
    ctl.reset(Some(&x0)).unwrap();
    let mut u = [0.0; 2];
    ctl.act(&[0.001, 0.0, 0.0, 0.01], &mut u).unwrap();
    let want = -ctl.gain() * DVector::from_column_slice(&x0);
    for i in 0..2 {
        assert!((u[i] - want[i].clamp(-ctl.u_limit()[i], ctl.u_limit()[i])).abs() < 1e-12);
    }
    assert_eq!(ctl.applied_estimate(), &x0);
    assert_eq!(ctl.last_input(), &u);
}

#[test]
fn bad_inputs_are_rejected_with_named_errors() {
    let (mut ctl, a, b) = build(BalancePlane::SagittalFlat);
    let mut u = [0.0; 2];
    let err = ctl.act(&[0.0; 3], &mut u).unwrap_err();
    assert!(
        matches!(err, ControlError::Shape { name: "y", .. }),
        "{err}"
    );
    let err = ctl.act(&[0.0; 4], &mut [0.0; 1]).unwrap_err();
    assert!(
        matches!(err, ControlError::Shape { name: "out", .. }),
        "{err}"
    );
    let err = ctl.act(&[0.0, f64::NAN, 0.0, 0.0], &mut u).unwrap_err();
    assert!(
        matches!(err, ControlError::InvalidValue { name: "y", .. }),
        "{err}"
    );
    assert!(ctl.set_cop_reference(0.1).is_err());
    assert!(matches!(
        ctl.reset(Some(&[0.0; 7])),
        Err(ControlError::Shape { name: "x0", .. })
    ));
    let mut cfg = BalanceConfig::sagittal_flat_default();
    cfg.u_limit = vec![400.0];
    let err = LqrBalance::new(BalancePlane::SagittalFlat, &a, &b, &cfg, 0.0).unwrap_err();
    assert!(
        matches!(
            err,
            ControlError::InvalidValue {
                name: "u_limit",
                ..
            }
        ),
        "{err}"
    );
    let err = LqrBalance::new(BalancePlane::SagittalGeta, &a, &b, &cfg, 0.0).unwrap_err();
    assert!(
        matches!(err, ControlError::Shape { name: "A", .. }),
        "{err}"
    );
}
