//! The whole control step against references built here from env-core's dynamics: the PD law by
//! its formula, step 1 against clarabel, step 2 against a direct KKT solve of (4.15), and the
//! contact-link constraints against vertex Jacobians.

use env_core::dynamics::{crba, jacobian, jdot_qdot, nonlinear_effects, Data};
use env_core::envs::cylinder_balance_pose::standing_pose;
use env_core::mocap::ContactState;
use env_core::model::humanoid::{humanoid, Feet, FEET_LINKS};
use env_core::model::{Robot, BASE_NQ, BASE_NV};
use env_core::rng::Rng;
use nalgebra::{DMatrix, DVector, Vector3};

use crate::tracking::{Method, Reference, Tracker, TrackerConfig};

/// The flat-feet standing pose on the floor (z = 0).
fn standing(robot: &Robot) -> Vec<f64> {
    let mut q = standing_pose(robot, Feet::Flat, 0.254).unwrap();
    q[2] -= 2.0 * 0.254;
    q
}

/// A measured state near the stance and a reference near it.
fn state(robot: &Robot, rng: &mut Rng, still: bool) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
    let q0 = standing(robot);
    let mut q = q0.clone();
    let mut q_ref = q0.clone();
    let mut v = vec![0.0; robot.nv];
    let mut a_ref = vec![0.0; robot.nv];
    for j in 0..robot.joints.len() {
        q[BASE_NQ + j] += 0.05 * rng.normal();
        q_ref[BASE_NQ + j] += 0.05 * rng.normal();
        a_ref[BASE_NV + j] = 0.5 * rng.normal();
        if !still {
            v[BASE_NV + j] = 0.3 * rng.normal();
        }
    }
    (q, v, q_ref, a_ref)
}

struct Kkt {
    qdd: DVector<f64>,
    tau: DVector<f64>,
}

/// (4.15) by LU of its KKT system, from M, c, J_C and J̇_C q̇ computed here.
fn kkt(
    robot: &Robot,
    q: &[f64],
    v: &[f64],
    t: &Tracker,
    active: &[usize],
    config: &TrackerConfig,
    penalize: bool,
) -> Kkt {
    let report = t.last();
    let mut data = Data::new(robot);
    let nv = robot.nv;
    let nj = nv - 6;
    let m = crba(robot, &mut data, q).clone();
    let c = nonlinear_effects(robot, &mut data, q, v).clone();
    let nc = 6 * active.len();
    let mut jc = DMatrix::zeros(nc, nv);
    let mut link_rhs = DVector::zeros(nc);
    let mut w = DVector::zeros(nc);
    for (r, &i) in active.iter().enumerate() {
        let link = t.contact_links()[i].link;
        let jdq = jdot_qdot(robot, &mut data, q, v, link, &Vector3::zeros());
        jc.rows_mut(6 * r, 6)
            .copy_from(jacobian(robot, &mut data, q, link, &Vector3::zeros()));
        link_rhs
            .rows_mut(6 * r, 6)
            .copy_from(&(report.link_acc_des(i) - jdq));
        w.rows_mut(6 * r, 6).copy_from(&report.link_wrench(i));
    }
    let n = nv + nj;
    let rows = if penalize { nv } else { nv + nc };
    let mut k = DMatrix::zeros(n + rows, n + rows);
    let mut rhs = DVector::zeros(n + rows);
    let mut hq = DMatrix::identity(nv, nv) * config.w_q;
    let mut gq = report.qdd_des() * config.w_q;
    if penalize {
        hq += jc.transpose() * &jc * config.link_weight;
        gq += jc.transpose() * &link_rhs * config.link_weight;
    }
    k.view_mut((0, 0), (nv, nv)).copy_from(&hq);
    for j in 0..nj {
        let e = robot.joints[j].limits.effort;
        k[(nv + j, nv + j)] = config.torque_weight / (e * e);
    }
    rhs.rows_mut(0, nv).copy_from(&gq);
    let mut eom = DMatrix::zeros(nv, n);
    eom.view_mut((0, 0), (nv, nv)).copy_from(&m);
    for j in 0..nj {
        eom[(6 + j, nv + j)] = -1.0;
    }
    k.view_mut((n, 0), (nv, n)).copy_from(&eom);
    k.view_mut((0, n), (n, nv)).copy_from(&eom.transpose());
    rhs.rows_mut(n, nv).copy_from(&(jc.transpose() * &w - &c));
    if !penalize {
        k.view_mut((n + nv, 0), (nc, nv)).copy_from(&jc);
        k.view_mut((0, n + nv), (nv, nc)).copy_from(&jc.transpose());
        rhs.rows_mut(n + nv, nc).copy_from(&link_rhs);
    }
    let x = k.lu().solve(&rhs).unwrap();
    Kkt {
        qdd: x.rows(0, nv).into_owned(),
        tau: x.rows(nv, nj).into_owned(),
    }
}

fn rel(a: &DVector<f64>, b: &DVector<f64>) -> f64 {
    (a - b).norm() / b.norm().max(1.0)
}

fn run(
    states: [ContactState; 2],
    penalize: bool,
    still: bool,
    seed: u64,
) -> (Tracker, Vec<f64>, Vec<f64>) {
    let robot = humanoid(Feet::Flat);
    let mut rng = Rng::new(seed);
    let (q, v, q_ref, a_ref) = state(&robot, &mut rng, still);
    // The perturbed pose lifts the soles off the floor; these tests are of steps 1-2's algebra
    // on the reference's contacts as given, so no vertex is gated.
    let config = TrackerConfig {
        penalize_links: penalize,
        contact_gate: f64::INFINITY,
        ..TrackerConfig::default()
    };
    let mut t = Tracker::new(&robot, &FEET_LINKS, config).unwrap();
    let v_ref = vec![0.0; robot.nv];
    let mut tau = vec![0.0; robot.joints.len()];
    let r = Reference {
        q: &q_ref,
        v: &v_ref,
        a: &a_ref,
        contacts: &states,
    };
    t.step(&q, &v, &r, &mut tau).unwrap();
    let active: Vec<usize> = (0..2)
        .filter(|&i| states[i] != ContactState::None)
        .collect();
    let reference = kkt(&robot, &q, &v, &t, &active, &config, penalize);
    let e_tau = rel(t.last().tau(), &reference.tau);
    let e_qdd = rel(t.last().qdd(), &reference.qdd);
    eprintln!("{states:?} penalize {penalize}: |Δτ|/|τ| {e_tau:.1e}, |Δq̈|/|q̈| {e_qdd:.1e}");
    assert!(e_tau < 1e-9 && e_qdd < 1e-9, "{e_tau} {e_qdd}");
    assert!(t.last().tau().iter().zip(&tau).all(|(a, b)| a == b));
    // The PD law (4.8) on the joints.
    for j in 0..robot.joints.len() {
        let (iq, iv) = (BASE_NQ + j, BASE_NV + j);
        let want = a_ref[iv] + config.kd * (0.0 - v[iv]) + config.kp * (q_ref[iq] - q[iq]);
        assert!((t.last().qdd_des()[iv] - want).abs() < 1e-12);
    }
    (t, q, v)
}

#[test]
fn full_step_torques_equal_a_kkt_solve() {
    use ContactState::*;
    for (k, states) in [[Face, Face], [Face, None], [Edge, Point], [None, None]]
        .into_iter()
        .enumerate()
    {
        for penalize in [false, true] {
            run(states, penalize, false, 10 + k as u64);
        }
    }
}

#[test]
fn the_equations_of_motion_hold_with_the_optimized_wrenches() {
    let robot = humanoid(Feet::Flat);
    let (t, q, v) = run([ContactState::Face, ContactState::Face], false, false, 3);
    let r = t.last();
    let mut data = Data::new(&robot);
    let m = crba(&robot, &mut data, &q).clone();
    let c = nonlinear_effects(&robot, &mut data, &q, &v).clone();
    let mut rhs = -c.clone();
    for j in 0..robot.joints.len() {
        rhs[6 + j] += r.tau()[j];
    }
    for i in 0..2 {
        let link = t.contact_links()[i].link;
        let jac = jacobian(&robot, &mut data, &q, link, &Vector3::zeros()).clone();
        rhs += jac.transpose() * r.link_wrench(i);
        // Face contact: the sole does not accelerate, J q̈ + J̇ q̇ = 0, but for the damping of its
        // rates along the floor's normal and about the horizontal axes (kd_face).
        let jdq = jdot_qdot(&robot, &mut data, &q, &v, link, &Vector3::zeros());
        let mut acc = &jac * r.qdd() + jdq;
        let vel = &jac * DVector::from_column_slice(&v);
        for k in [2, 3, 4] {
            acc[k] += t.config().kd_face * vel[k];
        }
        assert!(acc.norm() < 1e-9, "foot {i} accelerates by {}", acc.norm());
    }
    let resid = (&m * r.qdd() - &rhs).norm() / rhs.norm();
    assert!(resid < 1e-10, "{resid}");
    // Forces stay in their cones (μ = 0.8) and their base wrench is step 1's.
    for f in r.forces().forces.chunks_exact(3) {
        assert!(f[0] >= 0.0 && f[1].hypot(f[2]) <= 0.8 * f[0] * (1.0 + 1e-12));
    }
}

#[test]
fn edge_and_point_contacts_keep_their_vertices_still() {
    // At rest J̇q̇ = 0, so the projected link accelerations (4.10)/(4.11) must give the chosen
    // vertices zero acceleration while the link may rotate about them.
    let robot = humanoid(Feet::Flat);
    let (t, q, _) = run([ContactState::Edge, ContactState::Point], false, true, 4);
    let r = t.last();
    let mut data = Data::new(&robot);
    for i in 0..2 {
        let link = t.contact_links()[i].link;
        let pose = {
            env_core::dynamics::forward_kinematics(&robot, &mut data, &q);
            env_core::dynamics::link_pose(&robot, &data, link)
        };
        assert_eq!(r.vertices(i).len(), 2 - i);
        for p in r.vertices(i) {
            let local = pose.rotation.transpose() * p;
            let jv = jacobian(&robot, &mut data, &q, link, &local).clone();
            let acc = (jv.rows(0, 3) * r.qdd()).norm();
            assert!(acc < 1e-9, "link {i} vertex accelerates by {acc}");
        }
        let spin =
            (jacobian(&robot, &mut data, &q, link, &Vector3::zeros()).rows(3, 3) * r.qdd()).norm();
        assert!(
            spin > 1e-3,
            "link {i} should rotate about its contact, got {spin}"
        );
    }
}

#[test]
fn algorithm1_and_clarabel_give_the_same_base_wrench() {
    let robot = humanoid(Feet::Flat);
    let mut rng = Rng::new(5);
    for _ in 0..5 {
        let (q, v, q_ref, a_ref) = state(&robot, &mut rng, false);
        let v_ref = vec![0.0; robot.nv];
        let states = [ContactState::Face, ContactState::Edge];
        let r = Reference {
            q: &q_ref,
            v: &v_ref,
            a: &a_ref,
            contacts: &states,
        };
        let mut out = Vec::new();
        for method in [Method::Algorithm1, Method::Clarabel] {
            let config = TrackerConfig {
                method,
                contact_gate: f64::INFINITY,
                ..TrackerConfig::default()
            };
            let mut t = Tracker::new(&robot, &FEET_LINKS, config).unwrap();
            let mut tau = vec![0.0; 25];
            t.step(&q, &v, &r, &mut tau).unwrap();
            out.push((t.last().forces().wrench, t.last().forces().residual));
        }
        let scale = out[0].0.norm();
        assert!((out[0].0 - out[1].0).norm() < 1e-6 * scale, "{:?}", out);
        assert!((out[0].1 - out[1].1).abs() < 1e-6 * scale);
    }
}

#[test]
fn a_lighter_moment_weight_trades_the_base_moment_for_its_force() {
    // On one point contact w_d's moment about the point is out of reach: each weight's forces
    // are optimal for their own norm, and the lighter one gets the force closer.
    let robot = humanoid(Feet::Flat);
    let mut rng = Rng::new(7);
    let (q, v, q_ref, a_ref) = state(&robot, &mut rng, false);
    let v_ref = vec![0.0; robot.nv];
    let states = [ContactState::Point, ContactState::None];
    let r = Reference {
        q: &q_ref,
        v: &v_ref,
        a: &a_ref,
        contacts: &states,
    };
    let weights = [1.0, 0.1];
    let mut errors = Vec::new();
    let mut scale = 0.0f64;
    for m in weights {
        let config = TrackerConfig {
            moment_weight: m,
            ..TrackerConfig::default()
        };
        let mut t = Tracker::new(&robot, &FEET_LINKS, config).unwrap();
        let mut tau = vec![0.0; 25];
        t.step(&q, &v, &r, &mut tau).unwrap();
        let report = t.last();
        let e = report.desired_wrench() - report.forces().wrench;
        assert!((report.forces().residual - e.norm()).abs() < 1e-9 * (1.0 + e.norm()));
        scale = scale.max(report.desired_wrench().norm());
        errors.push((e.fixed_rows::<3>(0).norm(), e.fixed_rows::<3>(3).norm()));
    }
    let weighted = |(f, mo): (f64, f64), m: f64| (f * f + m * m * mo * mo).sqrt();
    for (i, &m) in weights.iter().enumerate() {
        let other = errors[1 - i];
        assert!(
            weighted(errors[i], m) <= weighted(other, m) + 1e-6 * scale,
            "weight {m}: {errors:?}"
        );
    }
    assert!(errors[1].0 < errors[0].0 - 1e-3, "force errors {errors:?}");
}

#[test]
fn bad_input_names_the_parameter() {
    let robot = humanoid(Feet::Flat);
    let mut t = Tracker::new(&robot, &FEET_LINKS, TrackerConfig::default()).unwrap();
    let q = standing(&robot);
    let v = vec![0.0; robot.nv];
    let mut tau = vec![0.0; 25];
    let face = [ContactState::Face; 2];
    let ok = Reference {
        q: &q,
        v: &v,
        a: &v,
        contacts: &face,
    };
    let e = t.step(&q[..10], &v, &ok, &mut tau).unwrap_err();
    assert!(e.to_string().contains("q must have shape (32,)"), "{e}");
    let one = [ContactState::Face];
    let e = t
        .step(
            &q,
            &v,
            &Reference {
                contacts: &one,
                ..ok
            },
            &mut tau,
        )
        .unwrap_err();
    assert!(e.to_string().contains("contacts"), "{e}");
    let mut bad = v.clone();
    bad[7] = f64::NAN;
    let e = t.step(&q, &bad, &ok, &mut tau).unwrap_err();
    assert!(e.to_string().contains("v[7]"), "{e}");
    let e = Tracker::new(&robot, &["no_such_link"], TrackerConfig::default()).unwrap_err();
    assert!(e.to_string().contains("contact_links"), "{e}");
    let e = Tracker::new(
        &robot,
        &FEET_LINKS,
        TrackerConfig {
            mu: -1.0,
            ..TrackerConfig::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("mu"), "{e}");
}

#[test]
fn a_planted_reference_foot_above_the_floor_carries_no_force_until_it_lands() {
    // Both feet planted in the reference, the robot standing still: with its soles on the floor
    // step 1 loads both; with the robot 2 cm up (a late landing) the gate keeps every vertex
    // out, where the print's tracker still pushes on the air.
    let robot = humanoid(Feet::Flat);
    let zero = vec![0.0; robot.nv];
    let faces = [ContactState::Face; 2];
    let wrench = |lift: f64, gate: f64| {
        let mut q = standing(&robot);
        q[2] += lift;
        let config = TrackerConfig {
            contact_gate: gate,
            ..TrackerConfig::default()
        };
        let mut t = Tracker::new(&robot, &FEET_LINKS, config).unwrap();
        let r = Reference {
            q: &q,
            v: &zero,
            a: &zero,
            contacts: &faces,
        };
        t.step(&q, &zero, &r, &mut vec![0.0; robot.joints.len()])
            .unwrap();
        [0, 1].map(|i| t.last().link_wrench(i)[2])
    };
    let weight = robot.total_mass() * 9.81;
    for (lift, gate, loaded) in [
        (0.0, 0.005, true),
        (0.003, 0.005, true),
        (0.02, 0.005, false),
        (0.02, f64::INFINITY, true),
    ] {
        let fz = wrench(lift, gate);
        for f in fz {
            if loaded {
                assert!(f > 0.2 * weight, "lift {lift}, gate {gate}: {fz:?}");
            } else {
                assert_eq!(f, 0.0, "lift {lift}, gate {gate}: {fz:?}");
            }
        }
    }
    let bad = TrackerConfig {
        contact_gate: 0.0,
        ..TrackerConfig::default()
    };
    assert!(bad
        .validate()
        .unwrap_err()
        .to_string()
        .contains("contact_gate"));
}
