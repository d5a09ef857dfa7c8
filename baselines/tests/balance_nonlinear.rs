//! The balance loops on env-core's nonlinear models (RK4, exact Kane dynamics): push recovery
//! and agreement of the models' linearization with the spec's printed numbers.

mod common;

use baselines::balance::{BalanceConfig, GetaCopModel, LqrBalance};
use common::*;
use env_core::sim::models::{
    rk4_step, FlatFoot, Frontal, FrontalParams, GetaFoot, GetaGeometry, PlanarModel, SagittalParams,
};
use nalgebra::SVector;

/// 10 RK4 substeps per 2 ms control step resolve the 80 rad/s foot mode.
const SUBSTEPS: usize = 10;

/// Closes `ctl` around `model` for `seconds`, pushing the lump mass with `push` N for the first
/// `push_s` seconds; returns the final (q, q̇) and the peak |u_i| / limit.
fn simulate<const N: usize, M: PlanarModel<N>>(
    model: &M,
    ctl: &mut LqrBalance,
    measure: impl Fn(&SVector<f64, N>) -> Vec<f64>,
    push: f64,
    push_s: f64,
    seconds: f64,
) -> (SVector<f64, N>, SVector<f64, N>, f64) {
    let dt = ctl.dt();
    let (mut q, mut qd) = (SVector::<f64, N>::zeros(), SVector::<f64, N>::zeros());
    let mut u = vec![0.0; ctl.input_dim()];
    let mut peak = 0.0f64;
    for k in 0..(seconds / dt).round() as usize {
        ctl.act(&measure(&q), &mut u).unwrap();
        for (ui, lim) in u.iter().zip(ctl.u_limit()) {
            peak = peak.max(ui.abs() / lim);
        }
        let f = if (k as f64) * dt < push_s { push } else { 0.0 };
        for _ in 0..SUBSTEPS {
            rk4_step(model, &mut q, &mut qd, &u, f, dt / SUBSTEPS as f64);
        }
        assert!(
            q.iter().all(|v| v.is_finite()),
            "diverged at t = {}",
            k as f64 * dt
        );
    }
    (q, qd, peak)
}

#[test]
fn models_linearize_to_the_spec_systems() {
    let (a, b) = FlatFoot::new(SagittalParams::default()).state_space();
    let (a_spec, b_spec) = flat_ab();
    let (ea, eb) = (rel_err(&a, &a_spec), rel_err(&b, &b_spec));
    assert!(ea < 1e-10 && eb < 1e-10, "flat: A {ea:e}, B {eb:e}");
    let geta = GetaFoot::new(SagittalParams::default(), GetaGeometry::default());
    let (a, b) = geta.state_space();
    let (a_spec, b_spec) = geta_ab(&CH3, geta.rho());
    let (ea, eb) = (rel_err(&a, &a_spec), rel_err(&b, &b_spec));
    assert!(ea < 1e-10 && eb < 1e-10, "geta: A {ea:e}, B {eb:e}");
}

#[test]
fn flat_loop_survives_the_dissertation_push_on_the_nonlinear_model() {
    // Ch. 2: flat feet survive a 20 N × 100 ms push at the hip.
    let model = FlatFoot::new(SagittalParams::default());
    let mut ctl = LqrBalance::flat(&model, &BalanceConfig::sagittal_flat_default()).unwrap();
    let (q, qd, peak) = simulate(
        &model,
        &mut ctl,
        |q| q.iter().copied().collect(),
        20.0,
        0.1,
        8.0,
    );
    assert!(
        q.amax() < 5e-3 && qd.amax() < 5e-3,
        "not recovered: q {q:?} q̇ {qd:?}"
    );
    assert!(peak <= 1.0);
}

#[test]
fn geta_loop_survives_the_dissertation_push_on_the_nonlinear_model() {
    // Ch. 2: geta feet survive 40 N × 100 ms. The COP must stay between the teeth meanwhile.
    let model = GetaFoot::new(SagittalParams::default(), GetaGeometry::default());
    let mut ctl = LqrBalance::geta(&model, &BalanceConfig::sagittal_geta_default()).unwrap();
    let cop = GetaCopModel::of(&model);
    let dt = ctl.dt();
    let (mut q, mut qd) = (SVector::<f64, 3>::zeros(), SVector::<f64, 3>::zeros());
    let mut u = [0.0; 2];
    let mut worst_s = 0.0f64;
    for k in 0..(6.0 / dt) as usize {
        ctl.act(q.as_slice(), &mut u).unwrap();
        let push = if k < 50 { 40.0 } else { 0.0 };
        for _ in 0..SUBSTEPS {
            rk4_step(&model, &mut q, &mut qd, &u, push, dt / SUBSTEPS as f64);
        }
        let x = ctl.applied_estimate();
        let xd = ctl.estimate_rate();
        let s = cop
            .cop_offset(
                [x[0], x[1], x[2]],
                [x[3], x[4], x[5]],
                [xd[3], xd[4], xd[5]],
                u[0],
            )
            .unwrap();
        worst_s = worst_s.max(s.abs());
    }
    assert!(
        q.amax() < 1e-3 && qd.amax() < 1e-3,
        "not recovered: q {q:?} q̇ {qd:?}"
    );
    assert!(
        worst_s < model.geometry.a_t,
        "desired COP left the teeth: |s| = {worst_s}"
    );
}

#[test]
fn frontal_loop_moves_the_cop_to_its_reference_on_the_nonlinear_model() {
    let model = Frontal::new(FrontalParams::default());
    let mut ctl = LqrBalance::frontal(&model, &BalanceConfig::frontal_default()).unwrap();
    ctl.set_cop_reference(0.05).unwrap();
    // The sensors see the COP (the base) and the COM (exact, with sin θ).
    let (q, qd, _) = simulate(
        &model,
        &mut ctl,
        |q| {
            vec![
                q[0],
                model.com_y(&SVector::<f64, 2>::from_column_slice(q.as_slice())),
            ]
        },
        0.0,
        0.0,
        6.0,
    );
    assert!(
        (q[0] - 0.05).abs() < 1e-3 && q[1].abs() < 1e-3 && qd.amax() < 1e-3,
        "{q:?} {qd:?}"
    );
}
