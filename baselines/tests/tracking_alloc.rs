//! `Tracker::step` does not allocate once each number of links in contact has been seen: counted
//! with a wrapping global allocator, with Algorithm 1 (with and without minimum forces) and the
//! fall guard on.

mod alloc_count;

use alloc_count::allocations;
use baselines::tracking::{FallGuard, Minimize, Reference, Tracker, TrackerConfig};
use env_core::envs::cylinder_balance_pose::standing_pose;
use env_core::mocap::ContactState;
use env_core::model::humanoid::{humanoid, Feet, FEET_LINKS};

#[test]
fn step_does_not_allocate() {
    use ContactState::*;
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
            let before = allocations();
            for _ in 0..10 {
                step(&mut t, contacts);
            }
            let n = allocations() - before;
            assert_eq!(
                n, 0,
                "{minimize:?} {contacts:?}: {n} allocations in 10 steps"
            );
        }
    }
}
