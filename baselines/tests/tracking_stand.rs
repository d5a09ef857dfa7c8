//! The tracker holds a standing reference on flat ground in rapier: the robot stays put and
//! upright, the simulated contact forces carry its weight, and they match the optimized ones.

mod tracking_support;

use baselines::tracking::{Method, Reference, Tracker, TrackerConfig};
use env_core::mocap::ContactState;
use env_core::model::humanoid::{humanoid, Feet, FEET_LINKS};
use env_core::model::BASE_NQ;
use tracking_support::*;

fn stand(method: Method, seconds: f64) {
    let robot = humanoid(Feet::Flat);
    let q0 = standing(&robot);
    let zero = vec![0.0; robot.nv];
    let faces = [ContactState::Face; 2];
    let reference = Reference {
        q: &q0,
        v: &zero,
        a: &zero,
        contacts: &faces,
    };
    let config = TrackerConfig {
        method,
        ..TrackerConfig::default()
    };
    let mut tracker = Tracker::new(&robot, &FEET_LINKS, config).unwrap();
    let mut sim = Sim::new(&robot, &q0);
    let steps = (seconds / sim.world.dt()).round() as usize;
    let weight = robot.total_mass() * 9.81;
    let (mut worst_joint, mut worst_tilt, mut worst_drift) = (0.0f64, 0.0f64, 0.0f64);
    let (mut err2, mut n) = (0.0, 0usize);
    let mut last = None;
    for k in 0..steps {
        let r = sim.step(&mut tracker, &reference);
        let drift =
            ((r.q[0] - q0[0]).powi(2) + (r.q[1] - q0[1]).powi(2) + (r.q[2] - q0[2]).powi(2)).sqrt();
        worst_drift = worst_drift.max(drift);
        worst_tilt = worst_tilt.max(tilt(&r.q));
        for j in BASE_NQ..robot.nq {
            worst_joint = worst_joint.max((r.q[j] - q0[j]).abs());
        }
        // After the first 0.1 s of settling, the optimized wrench on each foot against rapier's.
        if k as f64 * sim.world.dt() > 0.1 {
            for i in 0..2 {
                err2 += (r.optimized[i] - r.simulated[i]).norm_squared();
                n += 1;
            }
        }
        last = Some(r);
    }
    let r = last.unwrap();
    let support = r.simulated[0][2] + r.simulated[1][2];
    let wrench_rms = (err2 / n as f64).sqrt() / weight;
    eprintln!(
        "{method:?}, {seconds} s: drift {worst_drift:.2e} m, tilt {worst_tilt:.2e} rad, joint error {worst_joint:.2e} rad, \
         support {support:.2} N vs weight {weight:.2} N, optimized vs simulated foot wrench RMS {:.2}% of weight",
        100.0 * wrench_rms
    );
    assert!(worst_drift < 0.01, "the base drifted {worst_drift} m");
    assert!(worst_tilt < 0.02, "the pelvis tilted {worst_tilt} rad");
    // The floor contact settles the feet a few millimetres off the reference, which the closed
    // chain of both legs can only meet in the weighted least-squares sense of step 2.
    assert!(worst_joint < 0.05, "a joint moved {worst_joint} rad");
    assert!(
        (support - weight).abs() < 0.01 * weight,
        "{support} vs {weight}"
    );
    assert!(
        wrench_rms < 0.05,
        "wrench RMS error {wrench_rms} of body weight"
    );
}

#[test]
fn a_standing_reference_is_held_with_algorithm1() {
    stand(Method::Algorithm1, 2.0);
}

#[test]
fn a_standing_reference_is_held_with_clarabel() {
    stand(Method::Clarabel, 0.5);
}

/// A smooth feasible motion with both feet planted: arms and waist swing sinusoidally about the
/// stance (base and legs held), q̇ and q̈ analytic.
#[test]
fn a_swinging_upper_body_is_tracked() {
    let robot = humanoid(Feet::Flat);
    let q0 = standing(&robot);
    let swing: Vec<(usize, f64)> = [
        ("waist_yaw", 0.3),
        ("waist_pitch", 0.15),
        ("l_shoulder_pitch", 0.8),
        ("r_shoulder_pitch", -0.8),
        ("l_shoulder_roll", 0.25),
        ("r_elbow_pitch", -0.15),
    ]
    .iter()
    .map(|&(n, a)| (robot.joints.iter().position(|j| j.name == n).unwrap(), a))
    .collect();
    let w = 2.0 * std::f64::consts::PI * 0.5;
    let mut tracker = Tracker::new(
        &robot,
        &FEET_LINKS,
        TrackerConfig {
            kp: 400.0,
            kd: 40.0,
            ..TrackerConfig::default()
        },
    )
    .unwrap();
    let mut sim = Sim::new(&robot, &q0);
    let (mut q, mut v, mut a) = (q0.clone(), vec![0.0; robot.nv], vec![0.0; robot.nv]);
    let faces = [ContactState::Face; 2];
    let (mut err2, mut n, mut worst_tilt) = (0.0, 0usize, 0.0f64);
    for k in 0..1500 {
        let t = k as f64 * sim.world.dt();
        for &(j, amp) in &swing {
            q[BASE_NQ + j] = q0[BASE_NQ + j] + amp * (w * t).sin();
            v[6 + j] = amp * w * (w * t).cos();
            a[6 + j] = -amp * w * w * (w * t).sin();
        }
        let reference = Reference {
            q: &q,
            v: &v,
            a: &a,
            contacts: &faces,
        };
        let r = sim.step(&mut tracker, &reference);
        worst_tilt = worst_tilt.max(tilt(&r.q));
        for &(j, _) in &swing {
            err2 += (r.q[BASE_NQ + j] - q[BASE_NQ + j]).powi(2);
            n += 1;
        }
    }
    let rms = (err2 / n as f64).sqrt();
    eprintln!(
        "3 s of upper-body swing: RMS error of the swinging joints {rms:.4} rad, pelvis tilt up to {worst_tilt:.4} rad"
    );
    assert!(rms < 0.03, "joint RMS error {rms}");
    assert!(worst_tilt < 0.05, "{worst_tilt}");
}
