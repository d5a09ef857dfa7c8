//! `FullBodyBalance::act` must not allocate: counted with a wrapping global allocator, per thread
//! (the test harness's own threads allocate meanwhile).

mod alloc_count;

mod full_body_support;

use alloc_count::allocations;
use baselines::balance::full_body::{Control, FullBodyBalance, FullBodyConfig, ObserveMode};
use env_core::model::humanoid::Feet;
use full_body_support::static_observation;

#[test]
fn act_does_not_allocate() {
    for feet in [Feet::Flat, Feet::Geta] {
        for control in [Control::Torque, Control::Position] {
            let mut c = FullBodyBalance::for_env(
                feet,
                0.254,
                157.0,
                control,
                ObserveMode::Sensors,
                1,
                FullBodyConfig::default(),
            )
            .unwrap();
            let g = c.geometry().clone();
            let (_, row) = static_observation(&g, c.models(), false);
            let mut a = vec![0.0; g.num_joints()];
            c.act(&row, &[true], &mut a).unwrap();
            let before = allocations();
            for _ in 0..10 {
                c.act(&row, &[false], &mut a).unwrap();
            }
            let n = allocations() - before;
            assert_eq!(n, 0, "{feet:?} {control:?}: {n} allocations in 10 steps");
        }
    }
}
