//! `LqrBalance::act` must not allocate: counted with a wrapping global allocator.

mod alloc_count;
mod common;

use alloc_count::allocations;
use baselines::balance::{BalanceConfig, BalancePlane, LqrBalance};
use common::*;

#[test]
fn act_does_not_allocate() {
    let (a, b) = flat_ab();
    let mut ctl = LqrBalance::new(
        BalancePlane::SagittalFlat,
        &a,
        &b,
        &BalanceConfig::sagittal_flat_default(),
        0.0,
    )
    .unwrap();
    let y = [0.01, -0.01, 0.02, 0.0];
    let mut u = [0.0; 2];
    ctl.act(&y, &mut u).unwrap();
    let before = allocations();
    for _ in 0..100 {
        ctl.act(&y, &mut u).unwrap();
    }
    assert_eq!(allocations(), before);
}
