//! §4.6.4's extreme reference: a static pose leaning forward at the ankles, its centre of mass
//! beyond the toes, with both feet flat. Tracked alone it makes the robot fall; with the fall
//! guard blending toward the (safe) standing pose, the robot ends standing between the two poses,
//! with the centre of pressure at the toe edge of the support (Fig. 4.12).

mod tracking_support;

use baselines::tracking::{FallGuard, Reference, Tracker, TrackerConfig};
use env_core::dynamics::{center_of_mass, forward_kinematics, link_pose, Data};
use env_core::mocap::ContactState;
use env_core::model::humanoid::{humanoid, Feet, ANKLE_TO_TOE, FEET_LINKS};
use env_core::model::spatial::Se3;
use env_core::model::{Robot, BASE_NQ};
use nalgebra::{Rotation3, UnitQuaternion, Vector3};
use tracking_support::*;

/// `q0` turned about the ankles by `delta` (both ankle pitches), with the feet kept in place.
fn lean(robot: &Robot, q0: &[f64], delta: f64) -> Vec<f64> {
    let mut q = q0.to_vec();
    for name in ["l_ankle_pitch", "r_ankle_pitch"] {
        let j = robot.joints.iter().position(|j| j.name == name).unwrap();
        q[BASE_NQ + j] += delta;
    }
    let foot = robot.link_index("l_foot").unwrap();
    let mut data = Data::new(robot);
    forward_kinematics(robot, &mut data, q0);
    let before = link_pose(robot, &data, foot);
    forward_kinematics(robot, &mut data, &q);
    let after = link_pose(robot, &data, foot);
    let fix = before.compose(&after.inverse());
    let base = Se3::from_quat_xyzw(Vector3::new(q[0], q[1], q[2]), [q[3], q[4], q[5], q[6]]);
    let moved = fix.compose(&base);
    let r = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(moved.rotation));
    q[0..3].copy_from_slice(moved.translation.as_slice());
    q[3..7].copy_from_slice(&[r.i, r.j, r.k, r.w]);
    q
}

struct Outcome {
    fell: bool,
    pelvis_drop: f64,
    /// Mean and largest COP x (over the steps with the feet on the floor) and mean COM x over the
    /// last second, and the toe edge's x.
    cop_x: f64,
    cop_max: f64,
    com_x: f64,
    toe_x: f64,
    mean_weight: f64,
    /// Steps of the last second without a foot on the floor (no COP: under 1 N of support).
    airborne: usize,
}

fn track(guarded: bool, seconds: f64) -> Outcome {
    let robot = humanoid(Feet::Flat);
    let q0 = standing(&robot);
    let mut data = Data::new(&robot);
    // The lean that moves the centre of mass forward (+x), 0.3 rad.
    let q_main = [0.3, -0.3]
        .map(|d| lean(&robot, &q0, d))
        .into_iter()
        .max_by(|a, b| {
            let ca = center_of_mass(&robot, &mut data, a).x;
            let cb = center_of_mass(&robot, &mut data, b).x;
            ca.total_cmp(&cb)
        })
        .unwrap();
    forward_kinematics(&robot, &mut data, &q0);
    let ankle_x = link_pose(&robot, &data, robot.link_index("l_foot").unwrap())
        .translation
        .x;
    let toe_x = ankle_x + ANKLE_TO_TOE;
    let com_main = center_of_mass(&robot, &mut data, &q_main).x;
    assert!(
        com_main > toe_x + 0.05,
        "the main pose must be unbalanced: COM x {com_main} vs toe {toe_x}"
    );
    let zero = vec![0.0; robot.nv];
    let faces = [ContactState::Face; 2];
    let reference = Reference {
        q: &q_main,
        v: &zero,
        a: &zero,
        contacts: &faces,
    };
    // The main reference is a 0.3 rad step away: lower gains than the tracking default keep the
    // step's accelerations within the torque limits (critically damped at 5 rad/s). The COP must
    // reach the toe edge, which the default preload keeps 10% of the weight behind (the guarded
    // robot then fell), so this is the dissertation's step 1; and its PD (4.8) without the clip at
    // the joint stops, which no joint of either pose is within 0.1 rad of (with the clip the COP
    // reached 0.168 m, 2.2 cm short of the toe edge, as the guard's breathing went).
    let config = TrackerConfig {
        kp: 25.0,
        kd: 10.0,
        min_link_load: 0.0,
        stop_horizon: 0.0,
        ..TrackerConfig::default()
    };
    let mut tracker = Tracker::new(&robot, &FEET_LINKS, config).unwrap();
    if guarded {
        tracker
            .set_fall_guard(Some(
                FallGuard::new(q0.clone(), 0.2, 2.0)
                    .unwrap()
                    .with_rates(0.3, 2.0, 0.002)
                    .unwrap(),
            ))
            .unwrap();
    }
    let mut sim = Sim::new(&robot, &q0);
    let dt = sim.world.dt();
    let steps = (seconds / dt).round() as usize;
    let tail = (1.0 / dt).round() as usize;
    let (mut cop_x, mut com_x, mut w_sum, mut n) = (0.0, 0.0, 0.0, 0usize);
    let (mut n_cop, mut airborne) = (0usize, 0usize);
    let mut pelvis_drop = 0.0f64;
    let mut cop_max = f64::NEG_INFINITY;
    let mut fell = false;
    for k in 0..steps {
        let r = sim.step(&mut tracker, &reference);
        pelvis_drop = pelvis_drop.max(q0[2] - r.q[2]);
        if pelvis_drop > 0.2 || tilt(&r.q) > 1.0 {
            eprintln!(
                "fell at t = {:.3} s: pelvis drop {pelvis_drop:.3} m, tilt {:.2} rad",
                k as f64 * dt,
                tilt(&r.q)
            );
            fell = true;
            break;
        }
        if k + tail >= steps {
            // The simulated COP is NaN while no foot carries the robot; it is not averaged in.
            if r.cop.x.is_finite() {
                cop_x += r.cop.x;
                cop_max = cop_max.max(r.cop.x);
                n_cop += 1;
            } else {
                airborne += 1;
            }
            com_x += center_of_mass(&robot, &mut data, &r.q).x;
            w_sum += r.guard_weight;
            n += 1;
        }
    }
    let n = n.max(1) as f64;
    Outcome {
        fell,
        pelvis_drop,
        cop_x: cop_x / n_cop.max(1) as f64,
        cop_max,
        com_x: com_x / n,
        toe_x,
        mean_weight: w_sum / n,
        airborne,
    }
}

#[test]
fn the_extreme_pose_falls_without_the_guard() {
    let o = track(false, 3.0);
    eprintln!(
        "unguarded: fell {}, pelvis drop {:.3} m",
        o.fell, o.pelvis_drop
    );
    assert!(o.fell, "the unbalanced reference should topple the robot");
}

#[test]
fn the_fall_guard_ends_standing_with_the_cop_at_the_toe_edge() {
    let o = track(true, 6.0);
    eprintln!(
        "guarded, 6 s: fell {}, pelvis drop {:.3} m; last second: COP x mean {:.4} / max {:.4} m, COM x {:.4} m, \
         toe edge {:.4} m, mean blend weight {:.2}, steps without support {}",
        o.fell, o.pelvis_drop, o.cop_x, o.cop_max, o.com_x, o.toe_x, o.mean_weight, o.airborne
    );
    assert!(!o.fell);
    assert_eq!(
        o.airborne, 0,
        "steps of the last second with no foot on the floor"
    );
    // The COP works at the toe edge (it swings about it as the blend weight breathes) with the
    // centre of mass inside the support, far forward of the safe pose's (x = 0).
    assert!(
        o.cop_max > o.toe_x - 0.015,
        "COP reached {} vs toe edge {}",
        o.cop_max,
        o.toe_x
    );
    // The last second's mean moves with the breathing's phase: 0.146-0.163 m over episode
    // lengths of 5-8 s, before and after the vendored rapier's per-link M^-1 J^T.
    assert!(
        o.cop_x > o.toe_x - 0.05,
        "mean COP {} vs toe edge {}",
        o.cop_x,
        o.toe_x
    );
    assert!(o.com_x > 0.1 && o.com_x < o.toe_x, "COM x {}", o.com_x);
    // Between the two references: neither the safe pose (blend 1) nor the main one (blend 0).
    assert!(
        o.mean_weight > 0.05 && o.mean_weight < 0.95,
        "{}",
        o.mean_weight
    );
}
