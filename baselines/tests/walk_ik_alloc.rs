//! `WholeBodyIk::solve` must not allocate after construction: counted with a wrapping global
//! allocator.

use baselines::walk::{IkSettings, IkTargets, WholeBodyIk};
use env_core::dynamics::{forward_kinematics, Data};
use env_core::model::humanoid::{humanoid, Feet};
use env_core::model::BASE_NQ;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    // Only this test's thread counts: the harness's threads allocate at any time.
    static COUNTED: Cell<bool> = const { Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTED.with(|c| c.get()) {
            ALLOCS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn solve_does_not_allocate() {
    COUNTED.with(|c| c.set(true));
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
    let before = ALLOCS.load(Ordering::SeqCst);
    let mut iterations = 0;
    for _ in 0..10 {
        iterations += ik.solve(&nominal, &targets).unwrap().iterations;
    }
    assert_eq!(ALLOCS.load(Ordering::SeqCst), before);
    // The solves did iterate (the start is not the solution).
    assert!(iterations >= 10, "{iterations}");
}
