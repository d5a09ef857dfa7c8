//! `WholeBodyIk::solve` must not allocate after construction: counted with a wrapping global
//! allocator.

mod alloc_count;

use alloc_count::allocations;
use baselines::walk::{IkSettings, IkTargets, WholeBodyIk};
use env_core::dynamics::{forward_kinematics, Data};
use env_core::model::humanoid::{humanoid, Feet};
use env_core::model::BASE_NQ;

#[test]
fn solve_does_not_allocate() {
    let robot = humanoid(Feet::Flat);
    let mut nominal = robot.neutral();
    nominal[2] = 0.9;
    for (j, joint) in robot.joints.iter().enumerate() {
        nominal[BASE_NQ + j] = match joint.name.as_str() {
            "l_knee_pitch" | "r_knee_pitch" => 0.8,
            n if n.ends_with("hip_pitch") || n.ends_with("ankle_pitch") => -0.4,
            _ => 0.0,
        };
    }
    let mut ik = WholeBodyIk::new(&robot, &nominal, IkSettings::default()).unwrap();
    // Targets of the nominal pose with the hips and ankles rolled 0.1 rad.
    let mut goal = nominal.clone();
    for (j, joint) in robot.joints.iter().enumerate() {
        if joint.name.ends_with("hip_roll") || joint.name.ends_with("ankle_roll") {
            goal[BASE_NQ + j] = 0.1;
        }
    }
    let feet = [ik.sole_pose(&goal, 0), ik.sole_pose(&goal, 1)];
    let mut data = Data::new(&robot);
    forward_kinematics(&robot, &mut data, &goal);
    let targets = IkTargets {
        feet,
        com: ik.com(&goal),
        com_height: true,
        pelvis: data.world_from_body[0].rotation,
    };
    ik.solve(&nominal, &targets).unwrap();
    let before = allocations();
    let mut iterations = 0;
    for _ in 0..10 {
        iterations += ik.solve(&nominal, &targets).unwrap().iterations;
    }
    assert_eq!(allocations(), before);
    // The solves did iterate (the start is not the solution).
    assert!(iterations >= 10, "{iterations}");
}
