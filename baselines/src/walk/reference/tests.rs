use super::*;
use crate::control::lqr;
use crate::walk::ik::tests::crouch;
use crate::walk::IkSettings;
use env_core::dynamics::{center_of_mass, forward_kinematics, link_pose, Data};
use env_core::model::humanoid::{humanoid, Feet, FEET_LINKS};
use env_core::model::{Robot, BASE_NQ};
use env_core::sim::models::{Frontal, FrontalParams, PlanarModel};
use nalgebra::{DMatrix, RowVector4};

fn planner(dt: f64) -> FrontalPlanner {
    let model = Frontal::new(FrontalParams::default());
    let (a, b) = model.state_space();
    // A stiff COP loop, so each shift settles within the step.
    let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1e4, 1e3, 10.0, 10.0]));
    let k = lqr(&a, &b, &q, &DMatrix::identity(1, 1)).unwrap().k;
    let gain = RowVector4::from_iterator(k.iter().copied());
    FrontalPlanner::new(FrontalParams::default(), &gain, dt).unwrap()
}

fn walk(robot: &Robot, params: WalkParams) -> Result<StaticWalkReference, WalkError> {
    let mut q0 = crouch(robot);
    q0[2] += params.axis_height + params.radius;
    let ik = WholeBodyIk::new(robot, &q0, IkSettings::default())?;
    StaticWalkReference::new(params, planner(params.dt), ik, &q0, Foot::Left)
}

/// World corners of a foot's sole, by env-core's FK.
fn sole_corners(robot: &Robot, data: &mut Data, q: &[f64], foot: usize) -> [Vector3<f64>; 4] {
    let link = robot.link_index(FEET_LINKS[foot]).unwrap();
    forward_kinematics(robot, data, q);
    let m = link_pose(robot, data, link);
    robot.sole(link).unwrap().corners.map(|c| m.act_point(&c))
}

#[test]
fn ten_kinematic_steps_roll_alpha_each_on_continuous_reachable_references() {
    let robot = humanoid(Feet::Flat);
    let params = WalkParams::default();
    let mut w = walk(&robot, params).unwrap();
    let mut data = Data::new(&robot);
    let mut prev = w.reference().clone();
    let mut step_start_rolls = vec![0.0];
    let mut single_support_ticks = 0;
    let mut phases = vec![prev.phase];
    for _ in 0..20_000 {
        let sensors = w.ideal_sensors();
        let r = w.tick(&sensors).unwrap().clone();
        // Continuity: no joint faster than its URDF velocity limit.
        for (j, joint) in robot.joints.iter().enumerate() {
            let rate = (r.q[BASE_NQ + j] - prev.q[BASE_NQ + j]).abs() / params.dt;
            assert!(
                rate <= joint.limits.velocity,
                "{} at {rate} rad/s in {:?} of step {}",
                joint.name,
                r.phase,
                r.steps
            );
        }
        // The feet targets are reached (env-core FK of the sole points, independent of the IK).
        for (f, link_name) in FEET_LINKS.iter().enumerate() {
            let link = robot.link_index(link_name).unwrap();
            forward_kinematics(&robot, &mut data, &r.q);
            let m = link_pose(&robot, &data, link);
            let sole = robot.sole(link).unwrap();
            let p = m.act_point(&Vector3::new(0.0, 0.0, -sole.ankle_height));
            let dp = (p - r.feet[f].translation).amax();
            let dr = rotation_log(&(m.rotation.transpose() * r.feet[f].rotation)).amax();
            assert!(dp <= 1e-9 && dr <= 1e-9, "foot {f}: {dp:e} m, {dr:e} rad");
        }
        // Single support (S in the air): the COM stays above P's sole.
        let s_idx = if r.swing == Foot::Left { 0 } else { 1 };
        let s_corners = sole_corners(&robot, &mut data, &r.q, s_idx);
        let s_low = s_corners.iter().map(|c| c.z).fold(f64::INFINITY, f64::min);
        let airborne = matches!(
            r.phase,
            FootPhase::Lift | FootPhase::Swing | FootPhase::TouchDown
        ) && s_low > params.axis_height + params.radius + 1e-3;
        if airborne {
            single_support_ticks += 1;
            let p = sole_corners(&robot, &mut data, &r.q, 1 - s_idx);
            let com = center_of_mass(&robot, &mut data, &r.q);
            let (x0, x1) = p
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), c| {
                    (a.min(c.x), b.max(c.x))
                });
            let (y0, y1) = p
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), c| {
                    (a.min(c.y), b.max(c.y))
                });
            assert!(
                com.x > x0 && com.x < x1 && com.y > y0 && com.y < y1,
                "COM {com} outside [{x0}, {x1}] x [{y0}, {y1}] in step {}",
                r.steps
            );
        }
        if r.steps > prev.steps {
            step_start_rolls.push(r.roll);
        }
        if phases.last() != Some(&r.phase) {
            phases.push(r.phase);
        }
        prev = r;
        if prev.steps == 10 {
            break;
        }
    }
    assert_eq!(prev.steps, 10, "phases: {phases:?}");
    // Every state in order, every step.
    let cycle = [
        FootPhase::Roll,
        FootPhase::Shift,
        FootPhase::Lift,
        FootPhase::Swing,
        FootPhase::TouchDown,
    ];
    assert_eq!(phases.len(), 5 * 10 + 1);
    for (k, p) in phases.iter().enumerate() {
        assert_eq!(*p, cycle[k % 5], "state {k}");
    }
    // 0.1 rad of cylinder roll per step.
    for (k, pair) in step_start_rolls.windows(2).enumerate() {
        let roll = pair[1] - pair[0];
        assert!((roll - 0.1).abs() < 1e-12, "step {k} rolled {roll}");
    }
    assert!(single_support_ticks > 10 * 100, "{single_support_ticks}");
}

#[test]
fn bad_parameters_name_the_parameter() {
    let robot = humanoid(Feet::Flat);
    for (params, name) in [
        (
            WalkParams {
                roll_time: 0.0,
                ..WalkParams::default()
            },
            "roll_time",
        ),
        (
            WalkParams {
                feet_y: f64::NAN,
                ..WalkParams::default()
            },
            "feet_y",
        ),
    ] {
        let e = walk(&robot, params).unwrap_err().to_string();
        assert!(e.contains(name), "{e}");
    }
    let q0 = crouch(&robot);
    let ik = WholeBodyIk::new(&robot, &q0, IkSettings::default()).unwrap();
    let e = StaticWalkReference::new(WalkParams::default(), planner(0.01), ik, &q0, Foot::Left)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("invalid planner:"), "{e}");
}

#[test]
fn a_swing_foot_that_keeps_its_load_is_never_lifted() {
    // The walk is driven by the sensors, not by a clock: with S loaded it waits in b.
    let robot = humanoid(Feet::Flat);
    let mut w = walk(&robot, WalkParams::default()).unwrap();
    for _ in 0..2000 {
        let mut sensors = w.ideal_sensors();
        sensors.swing_force = 300.0;
        w.tick(&sensors).unwrap();
    }
    let r = w.reference().clone();
    assert_eq!((r.phase, r.steps), (FootPhase::Shift, 0));
    // S holds its pose on the cylinder, rotated α from the top.
    let alpha: f64 = 0.1;
    let s = r.feet[0].translation;
    let expected = Vector3::new(0.254 * alpha.sin(), 0.09, 0.254 + 0.254 * alpha.cos());
    assert!((s - expected).amax() < 1e-12, "{s}");
    assert!((r.step_roll - alpha).abs() < 1e-15);
}

#[test]
fn a_side_by_side_start_makes_a_half_step_without_roll_then_rolls_alpha_per_step() {
    let robot = humanoid(Feet::Flat);
    let params = WalkParams::default();
    let mut q0 = crouch(&robot);
    q0[2] += params.axis_height + params.radius;
    let ik = WholeBodyIk::new(&robot, &q0, IkSettings::default()).unwrap();
    let mut w =
        StaticWalkReference::side_by_side(params, planner(params.dt), ik, &q0, Foot::Left).unwrap();
    // Both feet on top, level, at ±feet_y: the pose the balance envs start in.
    let r = w.reference().clone();
    assert_eq!(
        (r.phase, r.swing, r.steps),
        (FootPhase::Shift, Foot::Left, 0)
    );
    let top = params.axis_height + params.radius;
    for (f, y) in [(0, params.feet_y), (1, -params.feet_y)] {
        let p = r.feet[f].translation;
        assert!((p - Vector3::new(0.0, y, top)).amax() < 1e-12, "{p}");
        assert!((r.feet[f].rotation - Matrix3::identity()).amax() < 1e-12);
    }
    let mut ends = vec![];
    let mut landing = None;
    for _ in 0..8000 {
        let sensors = w.ideal_sensors();
        let before = w.reference().clone();
        let r = w.tick(&sensors).unwrap().clone();
        if r.steps > before.steps {
            ends.push(r.roll);
            if landing.is_none() {
                // The half step's S landed α behind P, which stayed on top.
                landing = Some((before.feet, before.swing));
            }
        }
        if r.steps == 3 {
            break;
        }
    }
    assert_eq!(ends.len(), 3, "{ends:?}");
    assert!(ends[0].abs() < 1e-15, "the half step rolled {}", ends[0]);
    for pair in ends.windows(2) {
        assert!((pair[1] - pair[0] - 0.1).abs() < 1e-12, "{ends:?}");
    }
    let (feet, swing) = landing.unwrap();
    let alpha: f64 = 0.1;
    let (s, p) = if swing == Foot::Left { (0, 1) } else { (1, 0) };
    assert!(feet[p].translation.x.abs() < 1e-12);
    let expected_x = -params.radius * alpha.sin();
    assert!(
        (feet[s].translation.x - expected_x).abs() < 1e-9,
        "{}",
        feet[s].translation
    );
}

#[test]
fn a_landing_foot_descends_from_the_unload_height_instead_of_being_driven_into_the_cylinder() {
    // Under position control the loaded support leg sags about `unload_height`, so a swing that
    // lands on the surface drives S into the cylinder (450 N within 0.1 s of the touchdown on
    // CylinderWalk-v0, tipping the robot over P). S lifts from the height the shift raised it to,
    // lands that high and descends onto the surface over `shift_time`; no foot target jumps.
    let robot = humanoid(Feet::Flat);
    let params = WalkParams {
        unload_height: 0.03,
        ..WalkParams::default()
    };
    let mut w = walk(&robot, params).unwrap();
    let height = |r: &WalkReference, f: usize| {
        let p = r.feet[f].translation;
        Vector2::new(p.x, p.z - params.axis_height).norm() - params.radius
    };
    let mut prev = w.reference().clone();
    let mut landed_heights = vec![];
    let mut ends = vec![];
    for _ in 0..20_000 {
        let sensors = w.ideal_sensors();
        let r = w.tick(&sensors).unwrap().clone();
        for f in 0..2 {
            let jump = (height(&r, f) - height(&prev, f)).abs();
            assert!(
                jump < 3e-3,
                "foot {f} target jumped {jump} m in {:?} of step {}",
                r.phase,
                r.steps
            );
        }
        // The first tick of the touchdown with the swing plan landed.
        if r.phase == FootPhase::TouchDown && landed_heights.len() == ends.len() {
            let s = index_of(r.swing);
            if w.swing_polar().2 {
                landed_heights.push(height(&r, s));
            }
        }
        if r.steps > prev.steps {
            ends.push(r.roll);
            // S carries load only once its target is on the surface.
            assert!(height(&r, index_of(prev.swing)) < 1e-9);
        }
        prev = r;
        if ends.len() == 3 {
            break;
        }
    }
    assert_eq!(ends.len(), 3, "{ends:?}");
    for h in &landed_heights {
        assert!((h - 0.03).abs() < 1e-9, "landed at {h}");
    }
    // The ideal sensors unload S as soon as its target leaves the surface, so b ends at once and
    // S lifts when the roll is within roll_tol of α.
    for pair in ends.windows(2) {
        let roll = pair[1] - pair[0];
        assert!((roll - 0.1).abs() <= params.thresholds.roll_tol, "{ends:?}");
    }
}

fn index_of(f: Foot) -> usize {
    match f {
        Foot::Left => 0,
        Foot::Right => 1,
    }
}
