//! Cost of one balance-loop step (`LqrBalance::act`: clipped state feedback, observer rate and the
//! discrete observer update) against an anchor measured in the same run: one plain 8×8 mat-vec.
//! The report's ratio act/anchor is what to compare across machines.

use baselines::balance::{BalanceConfig, LqrBalance};
use criterion::{criterion_group, criterion_main, Criterion};
use env_core::sim::models::{FlatFoot, GetaFoot, GetaGeometry, SagittalParams};
use nalgebra::{DMatrix, DVector};
use std::hint::black_box;
use std::time::Instant;

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("lqr_balance");
    let m = DMatrix::<f64>::from_fn(8, 8, |i, j| (i * 8 + j) as f64 * 1e-3);
    let x = DVector::<f64>::from_fn(8, |i, _| i as f64 * 0.1);
    let mut y = DVector::<f64>::zeros(8);
    group.bench_function("anchor_matvec_8x8", |b| {
        b.iter(|| {
            y.gemv(1.0, black_box(&m), black_box(&x), 0.0);
            black_box(&y);
        })
    });

    let flat = FlatFoot::new(SagittalParams::default());
    let mut ctl = LqrBalance::flat(&flat, &BalanceConfig::sagittal_flat_default()).unwrap();
    let q = [0.01, -0.005, 0.02, 0.001];
    let mut u = [0.0; 2];
    group.bench_function("act_flat", |b| {
        b.iter(|| {
            ctl.act(black_box(&q), &mut u).unwrap();
            black_box(&u);
        })
    });

    let geta = GetaFoot::new(SagittalParams::default(), GetaGeometry::default());
    let mut ctl = LqrBalance::geta(&geta, &BalanceConfig::sagittal_geta_default()).unwrap();
    let q = [0.01, -0.005, 0.001];
    group.bench_function("act_geta", |b| {
        b.iter(|| {
            ctl.act(black_box(&q), &mut u).unwrap();
            black_box(&u);
        })
    });
    group.finish();

    // The ratio in this run: best-of-5 mean times over 100k calls each.
    let time = |f: &mut dyn FnMut()| {
        (0..5)
            .map(|_| {
                let t = Instant::now();
                for _ in 0..100_000 {
                    f();
                }
                t.elapsed().as_secs_f64() / 1e5
            })
            .fold(f64::INFINITY, f64::min)
    };
    let anchor = time(&mut || {
        y.gemv(1.0, black_box(&m), black_box(&x), 0.0);
        black_box(&y);
    });
    let mut ctl = LqrBalance::flat(&flat, &BalanceConfig::sagittal_flat_default()).unwrap();
    let q = [0.01, -0.005, 0.02, 0.001];
    let act = time(&mut || {
        ctl.act(black_box(&q), &mut u).unwrap();
        black_box(&u);
    });
    println!(
        "act_flat {:.1} ns, anchor 8x8 mat-vec {:.1} ns, ratio act/anchor = {:.2}",
        act * 1e9,
        anchor * 1e9,
        act / anchor
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
