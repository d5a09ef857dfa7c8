//! The torque mapping QP (2.21)–(2.29) against independent references: the same least-squares
//! problem solved by SVD, forward dynamics by ABA and the cylinder's Newton–Euler equations, and a
//! static stance whose mapped torques and wrenches must hold the robot and cylinder still with the
//! COP on the desired one.

mod full_body_support;

use baselines::balance::full_body::{
    measure_cop, CopPlane, CylinderParams, CylinderState, FootWrench, FullBodyConfig,
    HumanoidGeometry, MappingInput, SimplifiedModels, TorqueMapping, CYLINDER_NV,
};
use env_core::dynamics::{aba, jacobian, Data};
use env_core::model::humanoid::Feet;
use env_core::rng::Rng;
use full_body_support::*;
use nalgebra::{DMatrix, DVector, Vector3};

struct Problem {
    g: HumanoidGeometry,
    cylinder: CylinderParams,
    pose: Pose,
    v: Vec<f64>,
    cyl: CylinderState,
    qdd_des: Vec<f64>,
    rdd_des: Vec<f64>,
    plane: CopPlane,
    cop_des: Vector3<f64>,
}

fn setup(feet: Feet, config: &[f64], mass: f64) -> Problem {
    let g = HumanoidGeometry::humanoid(feet);
    let cylinder = if mass.is_finite() {
        CylinderParams::solid(0.254, mass).unwrap()
    } else {
        // Fixed: infinite mass and inertia.
        CylinderParams {
            radius: 0.254,
            mass,
            inertia: mass,
        }
    };
    let models = SimplifiedModels::derive(&g, &cylinder, 9.81);
    let pose = pose_from_configuration(&g, &models, config);
    let mut data = Data::new(&g.robot);
    env_core::dynamics::forward_kinematics(&g.robot, &mut data, &pose.q);
    let pts: Vec<Vector3<f64>> = (0..2)
        .map(|s| foot_pose(&g, &data, s).act_point(&g.plane_point))
        .collect();
    let x = foot_pose(&g, &data, 0).rotation.column(0).into_owned();
    let plane = CopPlane {
        p0: 0.5 * (pts[0] + pts[1]),
        alpha: (-x.z).atan2(x.x),
    };
    let nv = g.robot.nv;
    Problem {
        cop_des: plane.p0,
        v: vec![0.0; nv],
        cyl: CylinderState {
            centre: pose.centre,
            ..Default::default()
        },
        qdd_des: vec![0.0; nv + CYLINDER_NV],
        rdd_des: vec![0.0; 14],
        plane,
        g,
        cylinder,
        pose,
    }
}

fn solve(p: &Problem) -> (TorqueMapping, Vec<f64>) {
    solve_with(p, &FullBodyConfig::default())
}

fn solve_with(p: &Problem, c: &FullBodyConfig) -> (TorqueMapping, Vec<f64>) {
    let nj = p.g.num_joints();
    let ankles = [
        p.g.ankle_pitch[0],
        p.g.ankle_pitch[1],
        p.g.ankle_roll[0],
        p.g.ankle_roll[1],
    ];
    let w = c.mapping_weights(nj, &ankles, &p.g.effort);
    let mut m = TorqueMapping::new(&p.g.robot, p.cylinder, 9.81, w).unwrap();
    let mut data = Data::new(&p.g.robot);
    let input = MappingInput {
        q: &p.pose.q,
        v: &p.v,
        cylinder: &p.cyl,
        foot_links: p.g.foot_links,
        qdd_des: &p.qdd_des,
        rdd_des: &p.rdd_des,
        plane: &p.plane,
        cop_des: &p.cop_des,
    };
    let y = m.solve(&p.g.robot, &mut data, &input).unwrap().to_vec();
    (m, y)
}

/// q̈_r by ABA and q̈_c by the cylinder's Newton–Euler equations, from y = [τ; f1_l; f1_r; f2].
fn forward_dynamics(p: &Problem, y: &[f64]) -> (Vec<f64>, [f64; 3], [Vector3<f64>; 2]) {
    let robot = &p.g.robot;
    let (nv, nj) = (robot.nv, p.g.num_joints());
    let mut data = Data::new(robot);
    let mut gf = vec![0.0; nv];
    gf[6..].copy_from_slice(&y[..nj]);
    let mut ankles = [Vector3::zeros(); 2];
    let (mut fx, mut fz, mut my) = (0.0, 0.0, 0.0);
    for side in 0..2 {
        let w = &y[nj + 6 * side..nj + 6 * side + 6];
        let j = jacobian(
            robot,
            &mut data,
            &p.pose.q,
            p.g.foot_links[side],
            &Vector3::zeros(),
        );
        for c in 0..nv {
            gf[c] += (0..6).map(|r| j[(r, c)] * w[r]).sum::<f64>();
        }
        ankles[side] = foot_pose(&p.g, &data, side).translation;
        // The reaction −w on the cylinder at the ankle point.
        let r = ankles[side] - p.cyl.centre;
        fx -= w[0];
        fz -= w[2];
        my -= r.z * w[0] - r.x * w[2] + w[4];
    }
    let f2 = &y[nj + 12..];
    fx += f2[0];
    fz += f2[1];
    my += -p.cylinder.radius * f2[0];
    let qdd = aba(robot, &mut data, &p.pose.q, &p.v, &gf)
        .as_slice()
        .to_vec();
    let m0 = p.cylinder.mass;
    let qdd_c = if m0.is_finite() {
        [fx / m0, fz / m0 - 9.81, my / p.cylinder.inertia]
    } else {
        [0.0; 3]
    };
    (qdd, qdd_c, ankles)
}

/// The mapping's cost as one stacked least-squares problem ‖Ay − b‖², solved by SVD.
fn svd_reference(m: &TorqueMapping, p: &Problem) -> DVector<f64> {
    let w = m.weights();
    let (phi, phi0) = m.phi();
    let (psi, psi0) = m.psi();
    let pi = m.pi();
    let ny = m.num_unknowns();
    let (nq, nc) = (phi.nrows(), psi.nrows());
    let rows = nq + nc + 2 + ny;
    let mut a = DMatrix::zeros(rows, ny);
    let mut b = DVector::zeros(rows);
    for i in 0..nq {
        let s = w.w_q[i].sqrt();
        a.row_mut(i).copy_from(&(phi.row(i) * s));
        b[i] = s * (p.qdd_des[i] - phi0[i]);
    }
    for i in 0..nc {
        let s = w.w_c[i].sqrt();
        a.row_mut(nq + i).copy_from(&(psi.row(i) * s));
        b[nq + i] = s * (p.rdd_des[i] - psi0[i]);
    }
    for r in 0..2 {
        a.row_mut(nq + nc + r)
            .copy_from(&(pi.row(r) * w.w_cop[r].sqrt()));
    }
    let nj = w.w_tau.len();
    for k in 0..ny {
        let wk = if k < nj { w.w_tau[k] } else { w.w_f[k - nj] };
        a[(nq + nc + 2 + k, k)] = wk.sqrt();
    }
    a.svd(true, true).solve(&b, 0.0).unwrap()
}

#[test]
fn closed_form_equals_an_svd_least_squares_solve_and_the_dynamics() {
    let mut rng = Rng::new(3);
    for (feet, config) in [
        (Feet::Geta, vec![0.03, -0.02, -0.01]),
        (Feet::Flat, vec![-0.02, 0.01, 0.02, -0.015]),
    ] {
        let mut p = setup(feet, &config, 157.0);
        for x in p.v.iter_mut() {
            *x = rng.uniform_in(-0.3, 0.3);
        }
        p.cyl.omega = 0.4;
        p.cyl.velocity = Vector3::new(0.254 * 0.4, 0.0, 0.0);
        for x in p.qdd_des.iter_mut().chain(p.rdd_des.iter_mut()) {
            *x = rng.uniform_in(-1.0, 1.0);
        }
        p.cop_des += Vector3::new(0.02, -0.01, 0.0);

        // Well-conditioned weights: y* itself must match to 1e-9. With the defaults the internal
        // wrenches between the feet (which move nothing) are fixed only by the 1e-8 regulariser,
        // cond(H) reaches ~1e17 and y* is only defined to ~1e-3 along them; the motion Φy + φ0 is
        // well defined, and is compared to 1e-6.
        let conditioned = conditioned_config();
        let (m, y) = solve_with(&p, &conditioned);
        let reference = svd_reference(&m, &p);
        let err = (DVector::from_column_slice(&y) - &reference).norm() / reference.norm();
        println!("{feet:?}: |y* - y_svd| / |y_svd| = {err:.3e}");
        assert!(err < 1e-9, "{err}");

        let (m_default, y_default) = solve(&p);
        let reference = svd_reference(&m_default, &p);
        let (phi, phi0) = m_default.phi();
        let motion = |y: &DVector<f64>| phi * y + phi0;
        let want = motion(&reference);
        let err = (motion(&DVector::from_column_slice(&y_default)) - &want).norm() / want.norm();
        println!("{feet:?}, default weights: |q̈(y*) - q̈(y_svd)| / |q̈(y_svd)| = {err:.3e}");
        assert!(err < 1e-6, "{err}");

        // Φy + φ0 is the forward dynamics of the robot (ABA) and of the cylinder (Newton–Euler).
        let (qdd, qdd_c, _) = forward_dynamics(&p, &y_default);
        let pred = m_default.predicted_acceleration();
        let nv = qdd.len();
        let scale = qdd.iter().fold(1.0_f64, |a, x| a.max(x.abs()));
        for i in 0..nv {
            assert!(
                (pred[i] - qdd[i]).abs() < 1e-8 * scale,
                "{i}: {} vs {}",
                pred[i],
                qdd[i]
            );
        }
        for k in 0..3 {
            assert!((pred[nv + k] - qdd_c[k]).abs() < 1e-9, "cylinder {k}");
        }
    }
}

fn static_stance(feet: Feet, config: &[f64], mass: f64) {
    let mut p = setup(feet, config, mass);
    let com = p.pose.com;
    // Static balance: the COP under the COM.
    p.cop_des = Vector3::new(com.x, com.y, p.plane.p0.z);
    let (_, y) = solve(&p);
    let (qdd, qdd_c, ankles) = forward_dynamics(&p, &y);
    let nj = p.g.num_joints();
    let max_qdd = qdd.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
    let max_c = qdd_c.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
    // Feet relative to the cylinder (v = 0, so r̈ = J q̈ minus the cylinder point's acceleration).
    let mut data = Data::new(&p.g.robot);
    let mut max_r = 0.0_f64;
    for side in 0..2 {
        let j = jacobian(
            &p.g.robot,
            &mut data,
            &p.pose.q,
            p.g.foot_links[side],
            &Vector3::zeros(),
        );
        let r = ankles[side] - p.cyl.centre;
        let cyl = [
            qdd_c[0] + qdd_c[2] * r.z,
            0.0,
            qdd_c[1] - qdd_c[2] * r.x,
            0.0,
            qdd_c[2],
            0.0,
        ];
        for row in 0..6 {
            let a: f64 = (0..qdd.len()).map(|c| j[(row, c)] * qdd[c]).sum();
            max_r = max_r.max((a - cyl[row]).abs());
        }
    }
    let wrenches: Vec<FootWrench> = (0..2)
        .map(|s| FootWrench {
            point: ankles[s],
            force: Vector3::new(y[nj + 6 * s], y[nj + 6 * s + 1], y[nj + 6 * s + 2]),
            moment: Vector3::new(y[nj + 6 * s + 3], y[nj + 6 * s + 4], y[nj + 6 * s + 5]),
        })
        .collect();
    let cop = measure_cop(&p.plane, &wrenches, 1.0).unwrap();
    let cop_err = (cop - p.cop_des).norm();
    let weight: f64 = wrenches.iter().map(|w| w.force.z).sum();
    println!(
        "{feet:?} m0 {mass}: max|q̈_r| {max_qdd:.2e}, max|q̈_c| {max_c:.2e}, max|r̈| {max_r:.2e}, \
         COP error {cop_err:.2e} m, feet load {weight:.3} N (robot weight {:.3} N), max |τ|/limit {:.3}",
        p.g.robot.total_mass() * 9.81,
        (0..nj).map(|j| y[j].abs() / p.g.effort[j]).fold(0.0, f64::max)
    );
    assert!(max_qdd < 5e-4, "robot accelerates: {max_qdd}");
    assert!(max_c < 5e-4, "cylinder accelerates: {max_c}");
    assert!(max_r < 1e-5, "feet slide on the cylinder: {max_r}");
    assert!(cop_err < 1e-6, "COP {cop} vs desired {}", p.cop_des);
    assert!((weight - p.g.robot.total_mass() * 9.81).abs() < 0.1);
    for j in 0..nj {
        assert!(y[j].abs() <= p.g.effort[j], "joint {j}: {} N·m", y[j]);
    }
}

#[test]
fn static_stance_on_a_fixed_cylinder_is_held_with_the_cop_on_the_desired_one() {
    static_stance(Feet::Flat, &[0.0, 0.0, 0.0, -0.01], f64::INFINITY);
    static_stance(Feet::Geta, &[0.0, 0.0, -0.01], f64::INFINITY);
}

#[test]
fn static_stance_on_the_free_cylinder_is_an_equilibrium() {
    static_stance(Feet::Flat, &[0.0, 0.0, 0.0, -0.01], 157.0);
    static_stance(Feet::Geta, &[0.0, 0.0, -0.01], 157.0);
}
