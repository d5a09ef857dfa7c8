//! `LqrBalance::act` must not allocate: counted with a wrapping global allocator.

mod common;

use baselines::balance::{BalanceConfig, BalancePlane, LqrBalance};
use common::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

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
    let before = ALLOCS.load(Ordering::SeqCst);
    for _ in 0..100 {
        ctl.act(&y, &mut u).unwrap();
    }
    assert_eq!(ALLOCS.load(Ordering::SeqCst), before);
}
