//! `FullBodyBalance` end to end on synthetic observations: a static stance must map to torques and
//! wrenches that hold it (checked by ABA), or to position targets equal to the stance; batches keep
//! envs apart; bad input is a clear error.

mod full_body_support;

use baselines::balance::full_body::{
    Control, FullBodyBalance, FullBodyConfig, ObserveMode, CYLINDER_NV, FLAT_HINGE,
};
use env_core::dynamics::{aba, jacobian, Data};
use env_core::model::humanoid::Feet;
use env_core::sim::models::{FlatFoot, GetaFoot, PlanarModel};
use full_body_support::*;
use nalgebra::Vector3;

fn controller(feet: Feet, control: Control, observe: ObserveMode, n: usize) -> FullBodyBalance {
    FullBodyBalance::for_env(
        feet,
        0.254,
        157.0,
        control,
        observe,
        n,
        FullBodyConfig::default(),
    )
    .unwrap()
}

#[test]
fn lumped_models_are_the_humanoid_on_the_cylinder() {
    for feet in [Feet::Flat, Feet::Geta] {
        let c = controller(feet, Control::Torque, ObserveMode::Sensors, 1);
        let m = c.models();
        let s = m.sagittal;
        println!(
            "{feet:?}: {s:?}\n  geta {:?}\n  frontal {:?}",
            m.geta, m.frontal
        );
        let total = c.geometry().robot.total_mass();
        assert!((s.m1 + s.m2 - total).abs() < 1e-12);
        assert!((m.frontal.m_b + m.frontal.m_p - total).abs() < 1e-12);
        // The COM of a 1.70 m humanoid sits a little above half its height.
        assert!(s.l0 > 0.8 && s.l0 < 1.0, "l0 = {}", s.l0);
        assert_eq!((s.r0, s.m0), (0.254, 157.0));
        assert!((s.i0 - 0.5 * 157.0 * 0.254 * 0.254).abs() < 1e-12);
        if feet == Feet::Geta {
            let g = m.geta.unwrap();
            assert!((g.a_t - 0.095).abs() < 1e-12 && (g.h_t - 0.105).abs() < 1e-12);
        }
    }
}

/// The flat-foot loop runs the flat model's I1 → 0 limit: the geta model on `FLAT_HINGE` (ρ = r0,
/// h_t = 0). Reference: the spec §1 flat model's own linearization. As I1 shrinks, 6 of its 8
/// eigenvalues converge on the reduced model's and the other two, the foot-roll mode
/// ±j√(G1/I1)-ish, leave for infinity.
#[test]
fn the_flat_foot_loop_is_the_flat_model_without_foot_inertia() {
    let c = controller(Feet::Flat, Control::Torque, ObserveMode::Sensors, 1);
    let models = c.models();
    assert_eq!(models.sagittal_hinge(), FLAT_HINGE);
    let eig = |a: nalgebra::DMatrix<f64>| {
        let mut e: Vec<_> = a.complex_eigenvalues().iter().copied().collect();
        e.sort_by(|x, y| x.norm().total_cmp(&y.norm()));
        e
    };
    let mut previous = f64::INFINITY;
    for i1 in [1e-2, 1e-3, 1e-4] {
        let mut p = models.sagittal;
        p.i1 = i1;
        let flat = eig(FlatFoot::new(p).state_space().0);
        let reduced = eig(GetaFoot::new(p, FLAT_HINGE).state_space().0);
        assert_eq!((flat.len(), reduced.len()), (8, 6));
        let err = reduced
            .iter()
            .map(|r| {
                flat.iter()
                    .map(|f| (f - r).norm())
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(0.0, f64::max);
        let foot_mode = flat[6].norm().min(flat[7].norm());
        let g1 = (p.m1 + p.m2) * p.g * p.r0;
        println!("I1 {i1:e}: slow-mode error {err:.3e}, foot mode {foot_mode:.1} rad/s");
        assert!(
            foot_mode > 0.5 * (g1 / i1).sqrt(),
            "I1 {i1}: foot mode {foot_mode}"
        );
        assert!(
            err < previous,
            "I1 {i1}: error {err} did not shrink from {previous}"
        );
        previous = err;
    }
    assert!(previous < 1e-8, "slow modes off by {previous}");
}

#[test]
fn a_static_stance_is_held_by_the_mapped_torques() {
    for feet in [Feet::Flat, Feet::Geta] {
        for observe in [ObserveMode::Sensors, ObserveMode::Privileged] {
            let mut c = controller(feet, Control::Torque, observe, 1);
            let g = c.geometry().clone();
            let (pose, row) =
                static_observation(&g, c.models(), observe == ObserveMode::Privileged);
            let nj = g.num_joints();
            let mut a = vec![0.0; nj];
            for step in 0..3 {
                c.act(&row, &[step == 0], &mut a).unwrap();
            }
            assert!(a.iter().all(|x| x.abs() <= 1.0));
            let y = c.mapping().solution().to_vec();
            // Torques from the action, wrenches from the mapping: ABA gives the robot's motion.
            let robot = &g.robot;
            let mut data = Data::new(robot);
            let mut gf = vec![0.0; robot.nv];
            for j in 0..nj {
                gf[6 + j] = a[j] * g.effort[j];
            }
            for side in 0..2 {
                let j = jacobian(
                    robot,
                    &mut data,
                    &pose.q,
                    g.foot_links[side],
                    &Vector3::zeros(),
                );
                for col in 0..robot.nv {
                    gf[col] += (0..6)
                        .map(|r| j[(r, col)] * y[nj + 6 * side + r])
                        .sum::<f64>();
                }
            }
            let v = vec![0.0; robot.nv];
            let qdd = aba(robot, &mut data, &pose.q, &v, &gf);
            let worst = qdd.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
            let pred = c.mapping().predicted_acceleration();
            let worst_c = pred[robot.nv..robot.nv + CYLINDER_NV]
                .iter()
                .fold(0.0_f64, |m, x| m.max(x.abs()));
            let cop = c.desired_cop(0);
            println!(
                "{feet:?} {observe:?}: max|q̈| {worst:.2e}, cylinder {worst_c:.2e}, desired COP \
                 {:.2e} m from the COM's ground projection",
                ((cop.x - pose.com.x).powi(2) + (cop.y - pose.com.y).powi(2)).sqrt()
            );
            assert!(worst < 1e-3, "{feet:?} {observe:?}: {worst}");
            assert!(worst_c < 1e-3, "{feet:?} {observe:?}: {worst_c}");
            // The estimate put the robot where it is.
            let est = c.estimate(0);
            for k in 0..3 {
                assert!((est.q[k] - pose.q[k]).abs() < 1e-6, "{:?}", &est.q[..3]);
            }
        }
    }
}

#[test]
fn position_control_holds_the_initial_pose_at_rest() {
    for feet in [Feet::Flat, Feet::Geta] {
        let mut c = controller(feet, Control::Position, ObserveMode::Sensors, 1);
        let g = c.geometry().clone();
        let (pose, row) = static_observation(&g, c.models(), false);
        let mut a = vec![0.0; g.num_joints()];
        c.act(&row, &[true], &mut a).unwrap();
        for j in 0..g.num_joints() {
            let (lo, hi) = (g.lower[j], g.upper[j]);
            let target = 0.5 * (lo + hi) + a[j] * 0.5 * (hi - lo);
            let q = pose.q[7 + j].clamp(lo, hi);
            assert!((target - q).abs() < 1e-6, "joint {j}: {target} vs {q}");
        }
    }
}

#[test]
fn a_batch_keeps_its_envs_apart() {
    let feet = Feet::Geta;
    let mut one = controller(feet, Control::Torque, ObserveMode::Sensors, 1);
    let mut two = controller(feet, Control::Torque, ObserveMode::Sensors, 2);
    let g = one.geometry().clone();
    let (_, still) = static_observation(&g, one.models(), false);
    let mut moving = still.clone();
    moving[4 + 1] = 0.2; // pitch rate
    let nj = g.num_joints();
    let (mut a1, mut a2) = (vec![0.0; nj], vec![0.0; 2 * nj]);
    let batch: Vec<f64> = moving.iter().chain(&still).copied().collect();
    for step in 0..5 {
        two.act(&batch, &[step == 0, step == 0], &mut a2).unwrap();
        one.act(&still, &[step == 0], &mut a1).unwrap();
    }
    assert_eq!(&a2[nj..], &a1[..], "env 1 must not see env 0");
    assert_ne!(&a2[..nj], &a1[..]);
}

#[test]
fn bad_input_is_a_clear_error() {
    let mut c = controller(Feet::Flat, Control::Torque, ObserveMode::Sensors, 2);
    let nj = c.action_dim();
    let mut a = vec![0.0; 2 * nj];
    let err = c
        .act(&[0.0; 72], &[true, true], &mut a)
        .unwrap_err()
        .to_string();
    assert!(err.contains("obs") && err.contains("144"), "{err}");
    let mut obs = vec![0.0; 144];
    obs[3] = 1.0;
    obs[75] = 1.0;
    obs[20] = f64::NAN;
    let err = c.act(&obs, &[true, true], &mut a).unwrap_err().to_string();
    assert!(err.contains("finite"), "{err}");
    let err = c.act(&obs, &[true], &mut a).unwrap_err().to_string();
    assert!(err.contains("episode_start"), "{err}");
    let err = Control::parse("velocity").unwrap_err().to_string();
    assert!(err.contains("\"torque\" or \"position\""), "{err}");
    let err = ObserveMode::parse("state").unwrap_err().to_string();
    assert!(err.contains("\"sensors\" or \"privileged\""), "{err}");
    let err = FullBodyBalance::for_env(
        Feet::Geta,
        -1.0,
        157.0,
        Control::Torque,
        ObserveMode::Sensors,
        1,
        FullBodyConfig::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("cylinder_radius"), "{err}");
}

#[test]
fn config_keys_set_their_field_and_unknown_ones_list_the_known() {
    let mut c = FullBodyConfig::default();
    for (k, key) in FullBodyConfig::FIELDS.iter().enumerate() {
        c.set(key, 1.0 + k as f64).unwrap();
    }
    assert_eq!(c.dt, 1.0);
    assert_eq!(c.w_cop, [15.0, 16.0]);
    assert_eq!(c.geta_torque_r, 22.0);
    assert_eq!(c.geta_torque_q_roll_rate, 23.0);
    assert_eq!(c.cop_margin, 25.0);
    assert_eq!(c.pid_sagittal_flat.r, 33.0);
    assert_eq!(c.pid_lateral.r, 37.0);
    let err = c.set("w_posture", 1.0).unwrap_err().to_string();
    assert!(
        err.contains("w_posture") && err.contains("kp_joint"),
        "{err}"
    );
    c.dt = -1.0;
    assert!(c.validate().unwrap_err().to_string().contains("dt"));
}
