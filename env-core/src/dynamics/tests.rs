//! Physics checks of the algorithms against each other, finite differences and conservation laws.
//! The Pinocchio comparison lives in `py/tests/test_dynamics_pinocchio.py`.

use nalgebra::{DMatrix, DVector, Vector3};

use super::*;
use crate::model::humanoid::{humanoid, Feet};
use crate::model::spatial::{Inertia, Se3};
use crate::model::{Robot, BASE_NQ};
use crate::rng::Rng;

fn random_state(robot: &Robot, rng: &mut Rng) -> (Vec<f64>, Vec<f64>) {
    let mut q = robot.neutral();
    for k in 0..3 {
        q[k] = rng.uniform_in(-1.0, 1.0);
    }
    for k in 3..7 {
        q[k] = rng.normal();
    }
    robot.normalize(&mut q);
    for x in q.iter_mut().skip(BASE_NQ) {
        *x = rng.uniform_in(-1.5, 1.5);
    }
    let v = (0..robot.nv).map(|_| rng.uniform_in(-2.0, 2.0)).collect();
    (q, v)
}

fn rel_err(a: &DVector<f64>, b: &DVector<f64>) -> f64 {
    (a - b).norm() / b.norm().max(1.0)
}

#[test]
fn mass_matrix_is_symmetric_positive_definite_and_matches_rnea() {
    let robot = humanoid(Feet::Flat);
    let mut data = Data::new(&robot);
    let mut rng = Rng::new(1);
    for _ in 0..20 {
        let (q, v) = random_state(&robot, &mut rng);
        let a: Vec<f64> = (0..robot.nv).map(|_| rng.uniform_in(-3.0, 3.0)).collect();
        let m = crba(&robot, &mut data, &q).clone();
        assert!((&m - m.transpose()).abs().max() < 1e-12);
        assert!(m.clone().cholesky().is_some(), "M is not positive definite");
        let c = nonlinear_effects(&robot, &mut data, &q, &v).clone();
        let tau = rnea(&robot, &mut data, &q, &v, &a).clone();
        let expect = &m * DVector::from_column_slice(&a) + &c;
        assert!(rel_err(&tau, &expect) < 1e-12, "RNEA != M a + c");
    }
}

#[test]
fn aba_inverts_rnea() {
    let robot = humanoid(Feet::Geta);
    let mut data = Data::new(&robot);
    let mut rng = Rng::new(2);
    for _ in 0..20 {
        let (q, v) = random_state(&robot, &mut rng);
        let a = DVector::from_fn(robot.nv, |_, _| rng.uniform_in(-3.0, 3.0));
        let tau = rnea(&robot, &mut data, &q, &v, a.as_slice()).clone();
        let back = aba(&robot, &mut data, &q, &v, tau.as_slice()).clone();
        assert!(
            rel_err(&back, &a) < 1e-10,
            "ABA(RNEA(a)) != a: {}",
            rel_err(&back, &a)
        );
    }
}

#[test]
fn articulated_inertia_transform_matches_rigid_transform() {
    let i = Inertia {
        mass: 2.0,
        com: Vector3::new(0.1, -0.2, 0.3),
        inertia_com: nalgebra::Matrix3::new(0.3, 0.01, 0.02, 0.01, 0.2, 0.03, 0.02, 0.03, 0.4),
    };
    let m = Se3::from_xyz_rpy([0.3, -0.1, 0.5], [0.4, -0.7, 1.1]);
    let moved = aba::act_inertia6(&m, &aba::inertia6(&i));
    let direct = aba::inertia6(&m.act_inertia(&i));
    assert!((moved - direct).abs().max() < 1e-13);
}

/// Total kinetic energy from the body twists, independently of M.
fn kinetic_energy(robot: &Robot, data: &mut Data, q: &[f64], v: &[f64]) -> f64 {
    forward_kinematics_velocity(robot, data, q, v);
    robot
        .bodies
        .iter()
        .zip(&data.v)
        .map(|(b, vb)| b.inertia.kinetic_energy(vb))
        .sum()
}

#[test]
fn energy_is_conserved_in_a_gravity_free_rollout() {
    let robot = humanoid(Feet::Flat);
    let mut data = Data::new(&robot);
    data.gravity = Vector3::zeros();
    let mut rng = Rng::new(3);
    let (q0, v0) = random_state(&robot, &mut rng);
    let zero = vec![0.0; robot.nv];
    let (nq, nv) = (robot.nq, robot.nv);
    let mut q = q0.clone();
    let mut v = v0.clone();
    let e0 = kinetic_energy(&robot, &mut data, &q, &v);
    let dt = 1e-3;
    let mut qs = vec![0.0; nq];
    // RK4 on (q, v): stage k moves from q along k_q with the integrator on the base's SE(3).
    let stage = |q: &[f64], v: &[f64], data: &mut Data| -> Vec<f64> {
        aba(&robot, data, q, v, &zero).as_slice().to_vec()
    };
    for _ in 0..500 {
        let a1 = stage(&q, &v, &mut data);
        let v1 = v.clone();
        let vel = |base: &[f64], k: &[f64], h: f64| -> Vec<f64> {
            base.iter().zip(k).map(|(x, y)| x + h * y).collect()
        };
        let v2 = vel(&v, &a1, dt / 2.0);
        robot.integrate(&q, &v1, dt / 2.0, &mut qs);
        let a2 = stage(&qs, &v2, &mut data);
        let v3 = vel(&v, &a2, dt / 2.0);
        robot.integrate(&q, &v2, dt / 2.0, &mut qs);
        let a3 = stage(&qs, &v3, &mut data);
        let v4 = vel(&v, &a3, dt);
        robot.integrate(&q, &v3, dt, &mut qs);
        let a4 = stage(&qs, &v4, &mut data);
        let mut vbar = vec![0.0; nv];
        for k in 0..nv {
            vbar[k] = (v1[k] + 2.0 * v2[k] + 2.0 * v3[k] + v4[k]) / 6.0;
            v[k] += dt * (a1[k] + 2.0 * a2[k] + 2.0 * a3[k] + a4[k]) / 6.0;
        }
        let qn = q.clone();
        robot.integrate(&qn, &vbar, dt, &mut q);
    }
    let e1 = kinetic_energy(&robot, &mut data, &q, &v);
    let drift = (e1 - e0).abs() / e0;
    assert!(e0 > 10.0, "the rollout should move: E0 = {e0}");
    assert!(drift < 1e-6, "energy drift {drift:e} over 0.5 s");
}

#[test]
fn jacobian_matches_finite_differences_of_point_motion() {
    let robot = humanoid(Feet::Flat);
    let mut data = Data::new(&robot);
    let mut rng = Rng::new(4);
    let link = robot.link_index("l_foot").unwrap();
    let point = Vector3::new(0.1, -0.02, -0.07);
    let (q, v) = random_state(&robot, &mut rng);
    let j = jacobian(&robot, &mut data, &q, link, &point).clone();
    let jv = &j * DVector::from_column_slice(&v);
    let h = 1e-6;
    let pos = |t: f64, data: &mut Data| {
        let mut qt = vec![0.0; robot.nq];
        robot.integrate(&q, &v, t, &mut qt);
        forward_kinematics(&robot, data, &qt);
        link_pose(&robot, data, link)
    };
    let (p1, p0) = (pos(h, &mut data), pos(-h, &mut data));
    let lin = (p1.act_point(&point) - p0.act_point(&point)) / (2.0 * h);
    let dr = p1.rotation * p0.rotation.transpose();
    let w = Vector3::new(
        dr[(2, 1)] - dr[(1, 2)],
        dr[(0, 2)] - dr[(2, 0)],
        dr[(1, 0)] - dr[(0, 1)],
    ) / (2.0 * 2.0 * h);
    for k in 0..3 {
        assert!((jv[k] - lin[k]).abs() < 1e-6, "linear row {k}");
        assert!((jv[k + 3] - w[k]).abs() < 1e-6, "angular row {k}");
    }
    // Jdot qdot: the derivative of J v along the constant-v trajectory.
    let jd = jdot_qdot(&robot, &mut data, &q, &v, link, &point);
    let jv_at = |t: f64, data: &mut Data| {
        let mut qt = vec![0.0; robot.nq];
        robot.integrate(&q, &v, t, &mut qt);
        jacobian(&robot, data, &qt, link, &point) * DVector::from_column_slice(&v)
    };
    let fd = (jv_at(h, &mut data) - jv_at(-h, &mut data)) / (2.0 * h);
    for k in 0..6 {
        assert!(
            (jd[k] - fd[k]).abs() < 1e-5 * fd.norm().max(1.0),
            "Jdot qdot row {k}"
        );
    }
}

/// The shared-pass variants give what the self-contained calls give: `point_jacobian` after a full
/// forward kinematics, and `point_jdot_qdot` after RNEA, whose accelerations carry the world's −g.
#[test]
fn point_jacobian_and_jdot_qdot_reuse_a_full_pass() {
    let robot = humanoid(Feet::Geta);
    let mut data = Data::new(&robot);
    let mut rng = Rng::new(11);
    let (q, v) = random_state(&robot, &mut rng);
    let point = Vector3::new(0.02, -0.01, 0.03);
    for link in [robot.links.len() - 1, robot.links.len() / 2] {
        let j = jacobian(&robot, &mut data, &q, link, &point).clone();
        let jd = jdot_qdot(&robot, &mut data, &q, &v, link, &point);
        nonlinear_effects(&robot, &mut data, &q, &v);
        let jd_rnea = point_jdot_qdot(&robot, &data, link, &point);
        for k in 0..6 {
            let g = if k < 3 { data.gravity[k] } else { 0.0 };
            assert!(
                (jd_rnea[k] + g - jd[k]).abs() < 1e-12 * jd.norm().max(1.0),
                "row {k}"
            );
        }
        assert_eq!(point_jacobian(&robot, &mut data, link, &point), &j);
    }
}

#[test]
fn com_jacobian_and_centroidal_momentum_match_direct_sums() {
    let robot = humanoid(Feet::Flat);
    let mut data = Data::new(&robot);
    let mut rng = Rng::new(5);
    let (q, v) = random_state(&robot, &mut rng);
    let vv = DVector::from_column_slice(&v);
    let total = robot.total_mass();
    // Direct momentum sums over bodies.
    forward_kinematics_velocity(&robot, &mut data, &q, &v);
    let com = center_of_mass(&robot, &mut data, &q);
    let (mut p, mut l) = (Vector3::zeros(), Vector3::zeros());
    for (i, b) in robot.bodies.iter().enumerate() {
        let m = data.world_from_body[i];
        let yi = m.act_inertia(&b.inertia);
        let h = yi.mul_motion(&m.act_motion(&data.v[i]));
        p += h.lin;
        l += h.ang - com.cross(&h.lin);
    }
    let jc = com_jacobian(&robot, &mut data, &q) * &vv;
    assert!((jc - p / total).norm() < 1e-12);
    let ag = centroidal_momentum_matrix(&robot, &mut data, &q) * &vv;
    assert!((ag.fixed_rows::<3>(0) - p).norm() < 1e-11);
    assert!((ag.fixed_rows::<3>(3) - l).norm() < 1e-11);
    // Kinetic energy from M equals the sum over bodies.
    let m: DMatrix<f64> = crba(&robot, &mut data, &q).clone();
    let e = 0.5 * vv.dot(&(&m * &vv));
    assert!((e - kinetic_energy(&robot, &mut data, &q, &v)).abs() < 1e-10 * e);
}

#[test]
fn principal_axis_joint_transforms_match_the_axis_angle_rotation() {
    use nalgebra::{Rotation3, Unit};
    let placement = Se3::from_xyz_rpy([0.1, -0.2, 0.3], [0.3, -0.5, 0.9]);
    let axes = [
        Vector3::x(),
        Vector3::y(),
        Vector3::z(),
        -Vector3::x(),
        -Vector3::y(),
        -Vector3::z(),
        Vector3::new(0.6, 0.0, 0.8),
    ];
    for axis in axes {
        for x in [-2.5, -0.3, 0.0, 0.7, 3.0] {
            let joint = crate::model::BodyJoint::Revolute { axis };
            let m = kinematics::joint_transform(&placement, &joint, x);
            let r = Rotation3::from_axis_angle(&Unit::new_normalize(axis), x);
            let expect = placement.rotation * r.matrix();
            assert!(
                (m.rotation - expect).abs().max() < 1e-15,
                "axis {axis:?}, x {x}"
            );
            assert_eq!(m.translation, placement.translation);
            // The world-frame subspace column is the rotated axis through the joint origin.
            let s = kinematics::world_joint_column(&m, &joint);
            let ang = m.rotation * axis;
            assert!((s.ang - ang).norm() < 1e-15);
            assert!((s.lin - m.translation.cross(&ang)).norm() < 1e-15);
        }
    }
}

#[test]
fn inertias_about_the_origin_sum_like_rigid_bodies() {
    use crate::model::spatial::{InertiaAtOrigin, Motion};
    let a = Inertia {
        mass: 2.0,
        com: Vector3::new(0.1, -0.2, 0.3),
        inertia_com: nalgebra::Matrix3::new(0.3, 0.01, 0.02, 0.01, 0.2, 0.03, 0.02, 0.03, 0.4),
    };
    let b = Inertia {
        mass: 0.5,
        com: Vector3::new(-0.4, 0.1, 0.0),
        // Principal axes: the diagonal fast path of `from_inertia`.
        inertia_com: nalgebra::Matrix3::new(0.05, 0.0, 0.0, 0.0, 0.04, 0.0, 0.0, 0.0, 0.03),
    };
    let (ma, mb) = (
        Se3::from_xyz_rpy([0.3, -0.1, 0.5], [0.4, -0.7, 1.1]),
        Se3::from_xyz_rpy([-0.2, 0.6, 0.1], [-1.2, 0.2, 0.3]),
    );
    let mut sum = InertiaAtOrigin::from_inertia(&ma, &a);
    sum += InertiaAtOrigin::from_inertia(&mb, &b);
    let expect = ma.act_inertia(&a).add(&mb.act_inertia(&b));
    let back = sum.to_inertia();
    assert!((back.mass - expect.mass).abs() < 1e-15);
    assert!((back.com - expect.com).norm() < 1e-15);
    assert!((back.inertia_com - expect.inertia_com).abs().max() < 1e-14);
    let v = Motion::new(Vector3::new(0.3, -1.0, 2.0), Vector3::new(-0.7, 0.4, 1.5));
    let (f, g) = (sum.mul_motion(&v), expect.mul_motion(&v));
    assert!((f.lin - g.lin).norm() < 1e-13 && (f.ang - g.ang).norm() < 1e-13);
}
