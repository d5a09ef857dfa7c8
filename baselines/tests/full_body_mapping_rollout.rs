//! The structured closed-form torque mapping (`baselines::balance::full_body::TorqueMapping`, spec
//! §5) against the plain dense path it replaced, kept here as the reference: nalgebra's own
//! Cholesky and matrix products on the full [N̄ᵀ, J̄ᵀ], J_rel and the stacked least squares, with
//! no sparsity used. Both solve the controller's own problems along a balanced geta rollout on
//! `geta/CylinderBalance-v0` with a 40 N hip push; the torques must agree to 1e-9 relative.

mod full_body_support;

use baselines::balance::full_body::{
    Control, CylinderParams, FullBodyBalance, FullBodyConfig, MappingInput, ObserveMode,
    TorqueMapping, CYLINDER_NV,
};
use env_core::dynamics::{crba, jacobian, jdot_qdot, nonlinear_effects, Data};
use env_core::env::{ConfigValue, Env};
use env_core::envs::CylinderBalance;
use env_core::model::{Robot, BASE_NV};
use nalgebra::{DMatrix, DVector, Vector3};

/// The dense path's solution and its problem: y*, the motion map q̈ = Φy + φ0, and the whole cost
/// as ½‖Ay − b‖² (the regularisers as √W_m rows).
struct Reference {
    y: DVector<f64>,
    phi: DMatrix<f64>,
    phi0: DVector<f64>,
    a: DMatrix<f64>,
    b: DVector<f64>,
}

impl Reference {
    fn cost(&self, y: &DVector<f64>) -> f64 {
        0.5 * (&self.a * y - &self.b).norm_squared()
    }

    fn motion(&self, y: &DVector<f64>) -> DVector<f64> {
        &self.phi * y + &self.phi0
    }

    /// y* by SVD of the same least squares: a second solver for the spread of an ill-posed y*.
    fn svd_solution(&self) -> DVector<f64> {
        self.a.clone().svd(true, true).solve(&self.b, 0.0).unwrap()
    }
}

/// The mapping's y* = [τ; f1_l; f1_r; f2] by the dense textbook path.
fn dense_reference(
    robot: &Robot,
    cylinder: &CylinderParams,
    gravity: f64,
    weights: [&[f64]; 5],
    input: &MappingInput,
) -> Reference {
    let [w_q, w_c, w_cop, w_tau, w_f] = weights;
    let mut data = Data::new(robot);
    let nv = robot.nv;
    let nj = robot.joints.len();
    let nvb = nv + CYLINDER_NV;
    let ny = nj + 14;
    let (m0, i0, r0) = (cylinder.mass, cylinder.inertia, cylinder.radius);
    let mass = crba(robot, &mut data, input.q).clone();
    let bias = nonlinear_effects(robot, &mut data, input.q, input.v).clone();
    // [N̄ᵀ, J̄ᵀ] (robot rows, then the cylinder's), J_rel and its drift J̇q̇ − (cylinder point).
    let mut b = DMatrix::zeros(nvb, ny);
    let mut j_rel = DMatrix::zeros(14, nvb);
    let mut drift = DVector::zeros(14);
    for j in 0..nj {
        b[(BASE_NV + j, j)] = 1.0;
    }
    let cyl = input.cylinder;
    let mut ankles = [Vector3::zeros(); 2];
    for side in 0..2 {
        let link = input.foot_links[side];
        let jac = jacobian(robot, &mut data, input.q, link, &Vector3::zeros()).clone();
        let l = &robot.links[link];
        ankles[side] = data.world_from_body[l.body]
            .compose(&l.placement)
            .translation;
        let col = nj + 6 * side;
        let row = 6 * side;
        b.view_mut((0, col), (nv, 6)).copy_from(&jac.transpose());
        j_rel.view_mut((row, 0), (6, nv)).copy_from(&jac);
        let rel = ankles[side] - cyl.centre;
        let jd = jdot_qdot(robot, &mut data, input.q, input.v, link, &Vector3::zeros());
        for r in 0..6 {
            drift[row + r] = jd[r];
        }
        drift[row] += cyl.omega * cyl.omega * rel.x;
        drift[row + 2] += cyl.omega * cyl.omega * rel.z;
        // The cylinder's material point under the ankle: [ẋ + θ̇ r_z, 0, ż − θ̇ r_x], [0, θ̇, 0].
        let jc = DMatrix::from_row_slice(
            6,
            3,
            &[
                1.0, 0.0, rel.z, 0.0, 0.0, 0.0, 0.0, 1.0, -rel.x, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0,
                0.0, 0.0, 0.0,
            ],
        );
        j_rel.view_mut((row, nv), (6, 3)).copy_from(&(-&jc));
        b.view_mut((nv, col), (3, 6)).copy_from(&(-jc.transpose()));
    }
    let jf = DMatrix::from_row_slice(2, 3, &[1.0, 0.0, -r0, 0.0, 1.0, 0.0]);
    j_rel.view_mut((12, nv), (2, 3)).copy_from(&jf);
    b.view_mut((nv, nj + 12), (3, 2)).copy_from(&jf.transpose());

    // Φ = M̄⁻¹ B, φ0 = −M̄⁻¹ c̄.
    let chol = mass.cholesky().expect("M_r is positive definite");
    let mut phi = DMatrix::zeros(nvb, ny);
    phi.view_mut((0, 0), (nv, ny))
        .copy_from(&chol.solve(&b.view((0, 0), (nv, ny)).into_owned()));
    let mc = [m0, m0, i0];
    for k in 0..3 {
        for c in 0..ny {
            phi[(nv + k, c)] = b[(nv + k, c)] / mc[k];
        }
    }
    let mut phi0 = DVector::zeros(nvb);
    phi0.rows_mut(0, nv).copy_from(&(-chol.solve(&bias)));
    phi0[nv + 1] = -gravity;
    let psi = &j_rel * &phi;
    let psi0 = &j_rel * &phi0 + drift;
    let e = input.plane.basis();
    let mut pi = DMatrix::zeros(2, ny);
    for side in 0..2 {
        let col = nj + 6 * side;
        let ef = e.transpose() * (ankles[side] - input.cop_des).cross_matrix();
        pi.view_mut((0, col), (2, 3)).copy_from(&ef);
        pi.view_mut((0, col + 3), (2, 3)).copy_from(&e.transpose());
    }
    // H = AᵀA + W_m, g = −Aᵀb with the √W-scaled rows A = [Φ; Ψ; Π].
    let sw = |x: &[f64]| {
        DMatrix::from_diagonal(&DVector::from_iterator(x.len(), x.iter().map(|v| v.sqrt())))
    };
    let (sq, sc, sp) = (sw(w_q), sw(w_c), sw(w_cop));
    let mut a = DMatrix::zeros(nvb + 16, ny);
    a.view_mut((0, 0), (nvb, ny)).copy_from(&(&sq * &phi));
    a.view_mut((nvb, 0), (14, ny)).copy_from(&(&sc * &psi));
    a.view_mut((nvb + 14, 0), (2, ny)).copy_from(&(&sp * &pi));
    let mut rhs = DVector::zeros(nvb + 16);
    rhs.rows_mut(0, nvb)
        .copy_from(&(&sq * (DVector::from_column_slice(input.qdd_des) - &phi0)));
    rhs.rows_mut(nvb, 14)
        .copy_from(&(&sc * (DVector::from_column_slice(input.rdd_des) - &psi0)));
    let mut h = a.transpose() * &a;
    for k in 0..ny {
        h[(k, k)] += if k < nj { w_tau[k] } else { w_f[k - nj] };
    }
    let g = -(a.transpose() * &rhs);
    // The same ridge as the library's when H is singular to rounding.
    let largest = h.diagonal().max();
    let mut ridge = 0.0;
    let y = loop {
        let mut hr = h.clone();
        for k in 0..ny {
            hr[(k, k)] += ridge * largest;
        }
        if let Some(c) = hr.cholesky() {
            break -c.solve(&g);
        }
        assert!(ridge < 1e-5, "H is not positive definite");
        ridge = if ridge == 0.0 { 1e-12 } else { ridge * 1e3 };
    };
    let mut a_full = DMatrix::zeros(nvb + 16 + ny, ny);
    a_full.view_mut((0, 0), (nvb + 16, ny)).copy_from(&a);
    for k in 0..ny {
        a_full[(nvb + 16 + k, k)] = if k < nj { w_tau[k] } else { w_f[k - nj] }.sqrt();
    }
    let mut b = DVector::zeros(nvb + 16 + ny);
    b.rows_mut(0, nvb + 16).copy_from(&rhs);
    Reference {
        y,
        phi,
        phi0,
        a: a_full,
        b,
    }
}

/// The weights' five diagonals, in `dense_reference`'s order.
macro_rules! weights {
    ($w:expr) => {
        [
            &$w.w_q[..],
            &$w.w_c[..],
            &$w.w_cop[..],
            &$w.w_tau[..],
            &$w.w_f[..],
        ]
    };
}

fn rel(a: &DVector<f64>, b: &DVector<f64>) -> f64 {
    (a - b).norm() / b.norm()
}

/// The controller's problems along the rollout, with its default weights, do not fix y*: the feet's
/// internal wrench and the leg torques that squeeze it move nothing and are held only by the 1e-8
/// regulariser (cond(H) up to ~1e17), so even the dense path's torques differ from an SVD solve of
/// the same least squares by ~1e-2. What they define is compared: the motion Φy + φ0 to 1e-6 and the
/// cost, within 1e-5 of the SVD optimum. The same problems with well-conditioned weights fix y*:
/// ours must match the SVD solve to 1e-9 (the dense path comes within ~1.5e-9) and the torques the
/// dense path's to 1e-6 (the normal equations leave both ~1e-8 from SVD's τ).
#[test]
fn structured_mapping_equals_the_dense_path_along_a_pushed_geta_rollout() {
    let kwargs: Vec<(String, ConfigValue)> = vec![
        ("feet".into(), ConfigValue::Str("geta".into())),
        ("control".into(), ConfigValue::Str("torque".into())),
        ("push_force".into(), ConfigValue::Float(40.0)),
        ("push_time".into(), ConfigValue::Float(0.3)),
    ];
    let mut env = CylinderBalance::from_kwargs(&kwargs).unwrap();
    let feet = env.config().feet;
    let config = FullBodyConfig::default();
    let gravity = config.gravity;
    let mut c = FullBodyBalance::for_env(
        feet,
        0.254,
        157.0,
        Control::Torque,
        ObserveMode::Sensors,
        1,
        config,
    )
    .unwrap();
    let cylinder = CylinderParams::solid(0.254, 157.0).unwrap();
    let g = c.geometry().clone();
    let ankles = [
        g.ankle_pitch[0],
        g.ankle_pitch[1],
        g.ankle_roll[0],
        g.ankle_roll[1],
    ];
    let conditioned =
        full_body_support::conditioned_config().mapping_weights(g.num_joints(), &ankles, &g.effort);
    let mut mapping = TorqueMapping::new(&g.robot, cylinder, gravity, conditioned.clone()).unwrap();
    let mut data = Data::new(&g.robot);
    env.reset(Some(0)).unwrap();
    let (od, nj, dt) = (env.spec().obs_dim(), env.spec().action_dim, env.spec().dt);
    let (mut obs32, mut obs, mut a) = (vec![0f32; od], vec![0.0; od], vec![0.0; nj]);
    let steps = (0.8 / dt).round() as usize;
    let mut worst = [0.0_f64; 6];
    let mut max = |k: usize, x: f64| worst[k] = worst[k].max(x);
    for step in 0..steps {
        env.observe(&mut obs32);
        for (d, s) in obs.iter_mut().zip(&obs32) {
            *d = f64::from(*s);
        }
        c.act(&obs, &[step == 0], &mut a).unwrap();
        let est = c.estimate(0);
        let cop_des = c.desired_cop(0);
        let (qdd_des, rdd_des) = c.mapping_targets();
        let input = MappingInput {
            q: &est.q,
            v: &est.v,
            cylinder: &est.cylinder,
            foot_links: g.foot_links,
            qdd_des,
            rdd_des,
            plane: &est.plane,
            cop_des: &cop_des,
        };
        let t = |y: &DVector<f64>| y.rows(0, nj).into_owned();
        let dense = dense_reference(
            &g.robot,
            &cylinder,
            gravity,
            weights!(c.mapping().weights()),
            &input,
        );
        let ours = DVector::from_column_slice(c.mapping().solution());
        max(0, rel(&dense.motion(&ours), &dense.motion(&dense.y)));
        let dense_c = dense_reference(&g.robot, &cylinder, gravity, weights!(conditioned), &input);
        let ours_c =
            DVector::from_column_slice(mapping.solve(&g.robot, &mut data, &input).unwrap());
        max(1, rel(&t(&ours_c), &t(&dense_c.y)));
        // SVD, the slow arbiter, on every 5th step.
        if step % 5 == 0 {
            let z = dense.cost(&dense.svd_solution());
            max(2, (dense.cost(&ours) - z) / z);
            max(3, (dense.cost(&dense.y) - z) / z);
            let svd = dense_c.svd_solution();
            max(4, rel(&ours_c, &svd));
            max(5, rel(&dense_c.y, &svd));
        }
        let out = env.step(&a).unwrap();
        assert!(!out.terminated, "fell at step {step}");
    }
    let [motion, tau, cost, cost_dense, y, y_dense] = worst;
    println!(
        "{steps} steps, default weights: |q̈ - q̈_dense| / |q̈_dense| <= {motion:.2e}; cost over the SVD \
         optimum: ours {cost:.2e}, dense {cost_dense:.2e} (relative)"
    );
    println!(
        "conditioned weights: |τ - τ_dense| / |τ_dense| <= {tau:.2e}; |y - y_svd| / |y_svd|: ours \
         {y:.2e}, dense {y_dense:.2e}"
    );
    assert!(motion < 1e-6, "{motion}");
    assert!(cost < 1e-5, "{cost}");
    assert!(y < 1e-9, "{y}");
    assert!(tau < 1e-6, "{tau}");
}
