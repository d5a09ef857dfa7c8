//! Step 2: the closed-form torques against a direct KKT solve of (4.15), built here from the
//! problem statement (not from the solver's H, g, A, b).

use env_core::rng::Rng;
use nalgebra::{DMatrix, DVector};

use crate::tracking::torques::{torque_limit_weight, TorqueProblem, TorqueSolver};

fn spd(rng: &mut Rng, n: usize) -> DMatrix<f64> {
    let a = DMatrix::from_fn(n, n, |_, _| rng.normal());
    &a * a.transpose() + DMatrix::identity(n, n) * 0.5
}

fn vector(rng: &mut Rng, n: usize) -> DVector<f64> {
    DVector::from_fn(n, |_, _| rng.normal())
}

/// min ½(q̈−q̂̈)ᵀW_q(q̈−q̂̈) + ½τᵀW_ττ [+ ½‖J_Cq̈ − (r̂̈ − J̇q̇)‖²_{W_c}] subject to
/// M q̈ − Nᵀτ = J_Cᵀw − c [and J_C q̈ = r̂̈ − J̇q̇], by LU of the full KKT system.
fn kkt(p: &TorqueProblem) -> DVector<f64> {
    let n_g = p.mass.nrows();
    let n_j = n_g - 6;
    let n_c = p.jc.nrows();
    let n = n_g + n_j;
    let rows = if p.w_c.is_some() { n_g } else { n_g + n_c };
    let mut k = DMatrix::zeros(n + rows, n + rows);
    let mut rhs = DVector::zeros(n + rows);
    let link = p.link_acc_des - p.jc_dot_qd;
    let mut hq = p.w_q.clone();
    let mut gq = p.w_q * p.qdd_des;
    if let Some(w_c) = p.w_c {
        hq += p.jc.transpose() * w_c * p.jc;
        gq += p.jc.transpose() * w_c * &link;
    }
    k.view_mut((0, 0), (n_g, n_g)).copy_from(&hq);
    k.view_mut((n_g, n_g), (n_j, n_j)).copy_from(p.w_tau);
    rhs.rows_mut(0, n_g).copy_from(&gq);
    // Equations of motion: [M, −Nᵀ] x = J_Cᵀ w − c.
    let mut eom = DMatrix::zeros(n_g, n);
    eom.view_mut((0, 0), (n_g, n_g)).copy_from(p.mass);
    for j in 0..n_j {
        eom[(6 + j, n_g + j)] = -1.0;
    }
    k.view_mut((n, 0), (n_g, n)).copy_from(&eom);
    k.view_mut((0, n), (n, n_g)).copy_from(&eom.transpose());
    rhs.rows_mut(n, n_g)
        .copy_from(&(p.jc.transpose() * p.wrench - p.bias));
    if p.w_c.is_none() {
        k.view_mut((n + n_g, 0), (n_c, n_g)).copy_from(p.jc);
        k.view_mut((0, n + n_g), (n_g, n_c))
            .copy_from(&p.jc.transpose());
        rhs.rows_mut(n + n_g, n_c).copy_from(&link);
    }
    k.lu().solve(&rhs).unwrap().rows(0, n).into_owned()
}

fn compare(n_j: usize, n_contacts: usize, penalize: bool, rng: &mut Rng) -> f64 {
    let n_g = n_j + 6;
    let n_c = 6 * n_contacts;
    let mass = spd(rng, n_g);
    let bias = vector(rng, n_g);
    let jc = DMatrix::from_fn(n_c, n_g, |_, _| rng.normal());
    let jc_dot_qd = vector(rng, n_c);
    let wrench = vector(rng, n_c) * 100.0;
    let qdd_des = vector(rng, n_g);
    let link_acc_des = vector(rng, n_c);
    let w_q = spd(rng, n_g);
    let tau_max: Vec<f64> = (0..n_j).map(|_| rng.uniform_in(20.0, 200.0)).collect();
    let w_tau = torque_limit_weight(&tau_max, 10.0).unwrap();
    let w_c = spd(rng, n_c) * 100.0;
    let p = TorqueProblem {
        mass: &mass,
        bias: &bias,
        jc: &jc,
        jc_dot_qd: &jc_dot_qd,
        wrench: &wrench,
        qdd_des: &qdd_des,
        link_acc_des: &link_acc_des,
        w_q: &w_q,
        w_tau: &w_tau,
        w_c: penalize.then_some(&w_c),
    };
    let (mut qdd, mut tau) = (DVector::zeros(0), DVector::zeros(0));
    TorqueSolver::new().solve(&p, &mut qdd, &mut tau).unwrap();
    let reference = kkt(&p);
    let x = DVector::from_iterator(n_g + n_j, qdd.iter().chain(tau.iter()).copied());
    // The constraints hold, and x matches the KKT solution.
    let eom = &mass * &qdd - jc.transpose() * &wrench + &bias;
    let eom_base = eom.rows(0, 6).norm();
    let eom_joints = (eom.rows(6, n_j) - &tau).norm();
    assert!(
        eom_base + eom_joints < 1e-8 * (1.0 + wrench.norm()),
        "equations of motion: {eom_base} {eom_joints}"
    );
    (x - &reference).norm() / (1.0 + reference.norm())
}

#[test]
fn closed_form_equals_kkt_with_link_constraints() {
    let mut rng = Rng::new(31);
    let mut worst = 0.0f64;
    for trial in 0..200 {
        // 6 N_C <= N_J: one or two contact links on 12 to 30 joints.
        let n_j = 12 + trial % 19;
        let n_contacts = 1 + trial % 2;
        worst = worst.max(compare(n_j, n_contacts, false, &mut rng));
    }
    eprintln!("constrained step 2: worst |x − x_KKT|/(1+|x_KKT|) = {worst:.2e}");
    assert!(worst < 1e-9);
}

#[test]
fn closed_form_equals_kkt_with_penalized_link_rows() {
    let mut rng = Rng::new(32);
    let mut worst = 0.0f64;
    for trial in 0..200 {
        // 6 N_C > N_J: two or three contact links on 6 to 11 joints, plus penalized cases that fit.
        let n_j = 6 + trial % 6;
        let n_contacts = 2 + trial % 2;
        worst = worst.max(compare(n_j, n_contacts, true, &mut rng));
        worst = worst.max(compare(18, 1, true, &mut rng));
    }
    eprintln!("penalized step 2: worst |x − x_KKT|/(1+|x_KKT|) = {worst:.2e}");
    assert!(worst < 1e-9);
}

#[test]
fn too_many_contact_rows_need_a_penalty() {
    let n_g = 12;
    let m = DMatrix::identity(n_g, n_g);
    let v = DVector::zeros(n_g);
    let jc = DMatrix::from_element(12, n_g, 1.0);
    let r = DVector::zeros(12);
    let w_tau = DMatrix::identity(6, 6);
    let p = TorqueProblem {
        mass: &m,
        bias: &v,
        jc: &jc,
        jc_dot_qd: &r,
        wrench: &r,
        qdd_des: &v,
        link_acc_des: &r,
        w_q: &m,
        w_tau: &w_tau,
        w_c: None,
    };
    let (mut qdd, mut tau) = (DVector::zeros(0), DVector::zeros(0));
    let e = TorqueSolver::new()
        .solve(&p, &mut qdd, &mut tau)
        .unwrap_err();
    assert!(e.to_string().contains("W_c"), "{e}");
    let short = DVector::zeros(5);
    let e = TorqueSolver::new()
        .solve(&TorqueProblem { bias: &short, ..p }, &mut qdd, &mut tau)
        .unwrap_err();
    assert!(e.to_string().starts_with("c must have shape (12,)"), "{e}");
    assert!(torque_limit_weight(&[1.0, 0.0], 1.0).is_err());
}
