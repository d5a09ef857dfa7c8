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
