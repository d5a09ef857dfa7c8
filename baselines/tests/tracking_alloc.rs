//! `Tracker::step` does not allocate once each number of links in contact has been seen: counted
//! with a wrapping global allocator, with Algorithm 1 (with and without minimum forces) and the
//! fall guard on.

use baselines::tracking::{FallGuard, Minimize, Reference, Tracker, TrackerConfig};
use env_core::envs::cylinder_balance_pose::standing_pose;
use env_core::mocap::ContactState;
use env_core::model::humanoid::{humanoid, Feet, FEET_LINKS};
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
fn step_does_not_allocate() {
    use ContactState::*;
    COUNTED.with(|c| c.set(true));
    let robot = humanoid(Feet::Flat);
    let mut q = standing_pose(&robot, Feet::Flat, 0.254).unwrap();
    q[2] -= 0.508;
    let mut q_ref = q.clone();
    for (k, x) in q_ref[7..].iter_mut().enumerate() {
        *x += 0.01 * (k as f64).sin();
    }
    let v: Vec<f64> = (0..robot.nv).map(|k| 0.05 * (k as f64).cos()).collect();
    let a = vec![0.1; robot.nv];
    let patterns = [
        [Face, Face],
        [Face, None],
        [Edge, Point],
        [None, None],
        [Point, Edge],
    ];
    for minimize in [Minimize::None, Minimize::Sum] {
        let config = TrackerConfig {
            minimize,
            ..TrackerConfig::default()
        };
        let mut t = Tracker::new(&robot, &FEET_LINKS, config).unwrap();
        t.set_fall_guard(Some(FallGuard::new(q.clone(), 0.1, 0.5).unwrap()))
            .unwrap();
        let mut tau = vec![0.0; 25];
        let mut step = |t: &mut Tracker, contacts: &[ContactState; 2]| {
            let r = Reference {
                q: &q_ref,
                v: &v,
                a: &a,
                contacts,
            };
            t.step(&q, &v, &r, &mut tau).unwrap();
        };
        for contacts in &patterns {
            step(&mut t, contacts);
        }
        for contacts in &patterns {
            let before = ALLOCS.load(Ordering::SeqCst);
            for _ in 0..10 {
                step(&mut t, contacts);
            }
            let n = ALLOCS.load(Ordering::SeqCst) - before;
            assert_eq!(
                n, 0,
                "{minimize:?} {contacts:?}: {n} allocations in 10 steps"
            );
        }
    }
}
