//! The walk env's contract: kwargs, the step counter against hand-made contact sequences, and the
//! cylinder roll against the rolling constraint x = r θ.

use super::*;
use crate::env::ConfigValue;

fn kw(pairs: &[(&str, ConfigValue)]) -> Vec<(String, ConfigValue)> {
    pairs
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect()
}

const RULE: StepRule = StepRule {
    min_swing: 0.05,
    min_stance: 0.1,
    min_force: 100.0,
};

/// Runs `c` over (left N, right N, ticks, roll per tick) segments of 10 ms ticks; the ticks (from 1)
/// at which a step completed, with its roll.
fn count(c: &mut StepCounter, segments: &[(f64, f64, usize, f64)]) -> Vec<(usize, f64)> {
    let (mut roll, mut k, mut steps_at) = (0.0, 0, vec![]);
    for &(l, r, ticks, d_roll) in segments {
        for _ in 0..ticks {
            roll += d_roll;
            k += 1;
            if c.update([l, r], roll, 0.01, &RULE) {
                steps_at.push((k, c.last_roll));
            }
        }
    }
    steps_at
}

#[test]
fn a_step_completes_when_a_lifted_foot_lands_and_carries_the_roll_since_the_last_one() {
    // Left foot up for 0.3 s while the cylinder rolls 0.1 rad; a 0.02 s bounce of the right foot
    // (shorter than min_swing) is no step; then the right foot swings while it rolls 0.12 rad.
    let mut c = StepCounter::default();
    let steps_at = count(
        &mut c,
        &[
            (300.0, 300.0, 10, 0.0),
            (0.0, 600.0, 30, 0.1 / 30.0),
            (300.0, 300.0, 20, 0.0),
            (300.0, 0.0, 2, 0.0),
            (300.0, 300.0, 20, 0.0),
            (600.0, 0.0, 20, 0.12 / 20.0),
            (300.0, 300.0, 15, 0.0),
        ],
    );
    // Each placement counts once it has held 0.1 s = 10 ticks (landings at ticks 41 and 103), with
    // the roll up to its landing.
    assert_eq!(c.steps, 2);
    assert_eq!(steps_at.len(), 2);
    assert_eq!(steps_at[0].0, 50);
    assert!((steps_at[0].1 - 0.1).abs() < 1e-12, "{steps_at:?}");
    assert_eq!(steps_at[1].0, 112);
    assert!((steps_at[1].1 - 0.12).abs() < 1e-12, "{steps_at:?}");
}

#[test]
fn swing_foot_taps_are_no_steps() {
    // The left foot lifts, taps the cylinder for 30 ms three times while it hangs low (each after
    // more than min_swing in the air), and lands only at tick 141; a landing that carries under
    // min_force is no placement either until it loads.
    let mut c = StepCounter::default();
    let mut segments = vec![(300.0, 300.0, 10, 0.0), (0.0, 600.0, 10, 0.0)];
    for _ in 0..3 {
        segments.push((40.0, 600.0, 3, 0.0));
        segments.push((0.0, 600.0, 10, 0.0));
    }
    segments.push((0.0, 600.0, 81, 0.1 / 81.0));
    segments.push((50.0, 600.0, 20, 0.0));
    segments.push((300.0, 300.0, 5, 0.0));
    let steps_at = count(&mut c, &segments);
    assert_eq!(steps_at.len(), 1, "{steps_at:?}");
    // Held 0.1 s by tick 150, but loaded only at tick 161.
    assert_eq!(steps_at[0].0, 161);
    assert!((steps_at[0].1 - 0.1).abs() < 1e-12, "{steps_at:?}");
}

#[test]
fn bad_kwargs_name_the_parameter() {
    for (pairs, name) in [
        (
            vec![
                ("roll_per_step", ConfigValue::Float(0.1)),
                ("speed", ConfigValue::Float(0.2)),
            ],
            "speed",
        ),
        (
            vec![("roll_per_step", ConfigValue::Float(-0.1))],
            "roll_per_step",
        ),
        (vec![("speed", ConfigValue::Float(f64::NAN))], "speed"),
        (vec![("feet", ConfigValue::Str("skates".into()))], "feet"),
        (
            vec![("min_swing_time", ConfigValue::Float(0.0))],
            "min_swing_time",
        ),
        // CylinderBalance's rest term has no meaning for a walk.
        (
            vec![("rest_weight", ConfigValue::Float(0.1))],
            "rest_weight",
        ),
    ] {
        let e = CylinderWalk::from_kwargs(&kw(&pairs))
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains(name), "{name}: {e}");
    }
    let c = CylinderWalkConfig::from_kwargs(&kw(&[("speed", ConfigValue::Float(0.05))])).unwrap();
    assert_eq!(c.command, Command::Speed(0.05));
    let d = CylinderWalkConfig::default();
    assert_eq!(d.command, Command::RollPerStep(0.1));
    assert_eq!(d.balance.feet, Feet::Geta);
}

#[test]
fn holding_the_pose_keeps_both_feet_down_and_the_roll_obeys_x_equals_r_theta() {
    let mut env = CylinderWalk::from_kwargs(&[]).unwrap();
    env.reset(Some(3)).unwrap();
    let robot = env.robot().clone();
    let q0 = env.balance().initial_configuration().to_vec();
    // Position targets at the initial pose (the action maps mid + a * half of each joint range).
    let hold: Vec<f64> = robot
        .joints
        .iter()
        .enumerate()
        .map(|(j, joint)| {
            let (lo, hi) = (joint.limits.lower, joint.limits.upper);
            (q0[7 + j] - 0.5 * (lo + hi)) / (0.5 * (hi - lo))
        })
        .collect();
    let mut info = vec![0.0; INFO_KEYS.len()];
    let x0 = env.balance().cylinder().translation().x;
    for _ in 0..250 {
        let out = env.step(&hold).unwrap();
        assert!(!out.terminated && !out.truncated);
    }
    env.info(&mut info);
    let get = |k: &str| info[INFO_KEYS.iter().position(|&n| n == k).unwrap()];
    assert_eq!(get("steps"), 0.0);
    assert_eq!((get("left_contact"), get("right_contact")), (1.0, 1.0));
    assert_eq!(get("reward_tracking"), 0.0);
    // No slip on the floor: the centre moves r θ.
    let dx = get("cylinder_x") - x0;
    let roll = get("cylinder_roll");
    assert!(
        roll.abs() > 1e-5,
        "the cylinder should move under the hold: {roll}"
    );
    assert!(
        (dx - 0.254 * roll).abs() < 1e-3 * roll.abs().max(1e-3),
        "{dx} vs r θ = {}",
        0.254 * roll
    );
}
