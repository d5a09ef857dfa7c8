//! Desired COP (2.11)–(2.15): the exact lump acceleration against finite differences of the
//! position, and the COP against an independent moment balance about the ankle.

mod common;

use baselines::balance::{flat_desired_cop, BalanceConfig, BalancePlane, GetaCopModel, LqrBalance};
use common::*;

const MODEL: GetaCopModel = GetaCopModel {
    r0: 0.5,
    rho: 0.45,
    l0: 0.8,
    h_t: 0.06,
    m2: 61.0,
    g: G,
};

/// Lump position p = c + ρ n(θ0) + L n(ψ), c = (r0 θ0, r0) (spec §2).
fn lump_position(q: [f64; 3]) -> [f64; 2] {
    let (th0, psi, l) = (q[0], q[0] + q[1], MODEL.l0 + q[2]);
    [
        MODEL.r0 * th0 + MODEL.rho * th0.sin() + l * psi.sin(),
        MODEL.r0 + MODEL.rho * th0.cos() + l * psi.cos(),
    ]
}

#[test]
fn lump_acceleration_matches_finite_differences() {
    let cases = [
        ([0.1, -0.3, 0.05], [0.7, -1.1, 0.4], [2.0, -3.0, 1.5]),
        ([-0.4, 0.6, -0.1], [-0.2, 0.9, -0.6], [-1.0, 0.5, 4.0]),
        ([0.0, 0.0, 0.0], [1.5, 0.0, 0.0], [0.0, 0.0, 0.0]),
    ];
    for (q, qd, qdd) in cases {
        let at = |t: f64| {
            let qt: Vec<f64> = (0..3)
                .map(|i| q[i] + qd[i] * t + 0.5 * qdd[i] * t * t)
                .collect();
            lump_position([qt[0], qt[1], qt[2]])
        };
        let h = 1e-4;
        let (pm, p0, pp) = (at(-h), at(0.0), at(h));
        let exact = MODEL.lump_acceleration(q, qd, qdd);
        for i in 0..2 {
            let fd = (pp[i] - 2.0 * p0[i] + pm[i]) / (h * h);
            assert!(
                (fd - exact[i]).abs() < 1e-5 * (1.0 + fd.abs()),
                "axis {i}: fd {fd}, exact {}",
                exact[i]
            );
        }
    }
}

/// y-component of r × f in the x–z plane (positive clockwise, like the spec's angles).
fn moment(r: [f64; 2], f: [f64; 2]) -> f64 {
    r[1] * f[0] - r[0] * f[1]
}

#[test]
fn geta_cop_satisfies_the_moment_balance_about_the_ankle() {
    let q: [f64; 3] = [0.08, -0.15, 0.02];
    let qd = [0.5, -0.7, 0.1];
    let qdd = [1.2, -2.0, 0.8];
    let tau = 35.0;
    let th0 = q[0];
    // An ankle somewhere in the world; P0 is its projection h_t down along −n(θ0).
    let ankle = [0.3, 0.95];
    let p0 = [
        ankle[0] - MODEL.h_t * th0.sin(),
        ankle[1] - MODEL.h_t * th0.cos(),
    ];
    let cop = MODEL.desired_cop(p0, q, qd, qdd, tau).unwrap();
    let acc = MODEL.lump_acceleration(q, qd, qdd);
    let f = [MODEL.m2 * acc[0], MODEL.m2 * (acc[1] + MODEL.g)];
    let r = [cop[0] - ankle[0], cop[1] - ankle[1]];
    // The support force at the COP balances the ankle torque, and the COP lies on the tooth plane.
    assert!(
        (moment(r, f) - tau).abs() < 1e-10 * tau.abs(),
        "moment {} vs τ {tau}",
        moment(r, f)
    );
    let normal = [th0.sin(), th0.cos()];
    let height = r[0] * normal[0] + r[1] * normal[1];
    assert!((height + MODEL.h_t).abs() < 1e-14);
}

#[test]
fn geta_cop_at_rest_upright_is_under_the_ankle_and_moves_with_torque() {
    let z = [0.0; 3];
    let p0 = [0.0, 1.0];
    assert_eq!(MODEL.desired_cop(p0, z, z, z, 0.0).unwrap(), p0);
    // Static: s = −τ / (m2 g); a positive (clockwise) ankle torque moves the COP backward.
    let s = MODEL.cop_offset(z, z, z, 59.84).unwrap();
    assert!((s + 59.84 / (MODEL.m2 * G)).abs() < 1e-14);
    // Free fall of the lump: no support force, no COP.
    assert!(MODEL.cop_offset(z, z, [0.0, 0.0, -G - 1.0], 0.0).is_err());
}

#[test]
fn flat_cop_rolls_r0_theta1_along_the_sole() {
    let (p0, alpha, th1, r0) = ([0.2, 1.0], 0.3, 0.04, 0.5);
    let cop = flat_desired_cop(p0, alpha, th1, r0);
    let d = [cop[0] - p0[0], cop[1] - p0[1]];
    assert!(((d[0] * d[0] + d[1] * d[1]).sqrt() - r0 * th1).abs() < 1e-15);
    // Along the sole direction t(α) = (cos α, −sin α): toe-ward for θ1 > 0.
    assert!((d[0] * alpha.cos() - d[1] * alpha.sin() - r0 * th1).abs() < 1e-15);
}

#[test]
fn geta_cop_of_a_loop_uses_its_estimate_rate_and_torque() {
    let (a, b) = geta_ab(&CH3, MODEL.rho);
    let mut ctl = LqrBalance::new(
        BalancePlane::SagittalGeta,
        &a,
        &b,
        &BalanceConfig::sagittal_geta_default(),
        0.0,
    )
    .unwrap();
    ctl.reset(Some(&[0.01, -0.01, 0.0, 0.05, 0.0, 0.0]))
        .unwrap();
    let mut u = [0.0; 2];
    ctl.act(&[0.012, -0.011, 0.001], &mut u).unwrap();
    let p0 = [0.1, 0.9];
    let got = MODEL.desired_cop_of(&ctl, p0).unwrap();
    let x = ctl.applied_estimate();
    let xd = ctl.estimate_rate();
    let want = MODEL
        .desired_cop(
            p0,
            [x[0], x[1], x[2]],
            [x[3], x[4], x[5]],
            [xd[3], xd[4], xd[5]],
            u[0],
        )
        .unwrap();
    assert_eq!(got, want);
    // The rate is the continuous observer's (2.6): x̂̇ = A x̂ + B u + F (y − C x̂).
    let y = nalgebra::DVector::from_column_slice(&[0.012, -0.011, 0.001]);
    let xv = nalgebra::DVector::from_column_slice(x);
    let rate = &a * &xv
        + &b * nalgebra::DVector::from_column_slice(&u)
        + ctl.observer_gain() * (y - xv.rows(0, 3));
    assert!((rate - nalgebra::DVector::from_column_slice(xd)).amax() < 1e-12);
}
