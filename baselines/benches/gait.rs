//! Cost of the cyclic-gait pieces against an anchor measured in the same run: one 8×8 matrix
//! exponential (expm, the flow (3.7) over one step). Measured: one evaluation of E (3.32) (the
//! collision model's 26×26 LU and the impulse QP), one maintenance plan (3.43), and one start of
//! the optimizer (3.35) with the SQP and with the penalty method. The ratios to the anchor are what
//! to compare across machines.

use baselines::control::expm;
use baselines::gait::{
    evaluate, optimize, ClosedLoop, GaitConfig, Maintenance, Method, OptimizeOptions,
};
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::DMatrix;
use std::hint::black_box;
use std::time::Instant;

fn bench(c: &mut Criterion) {
    let config = GaitConfig::default();
    let cl = ClosedLoop::new(&config).unwrap();
    let a_cl = DMatrix::from_iterator(8, 8, cl.a_cl.iter().map(|v| v * config.period));
    let found = optimize(
        &config,
        &OptimizeOptions {
            n_starts: 4,
            ..OptimizeOptions::default()
        },
    )
    .unwrap();
    let x = found.least_energy().expect("a cyclic gait").x;
    let maintenance = Maintenance::new(&config, &x, 0.2, 0.2).unwrap();
    let roll = maintenance.step_roll();
    let mut x_sf = cl.final_state(&x);
    x_sf[4] += 0.01;

    let mut group = c.benchmark_group("cyclic_gait");
    group.sample_size(20);
    group.bench_function("anchor_expm_8x8", |b| {
        b.iter(|| black_box(expm(black_box(&a_cl)).unwrap()))
    });
    group.bench_function("evaluate_cost", |b| {
        b.iter(|| black_box(evaluate(&cl, &config, black_box(&x)).unwrap().cost))
    });
    group.bench_function("maintenance_plan", |b| {
        b.iter(|| black_box(maintenance.plan(black_box(&x_sf), &x, roll).unwrap().cost))
    });
    group.finish();

    let time = |n: usize, f: &mut dyn FnMut()| {
        (0..3)
            .map(|_| {
                let t = Instant::now();
                for _ in 0..n {
                    f();
                }
                t.elapsed().as_secs_f64() / n as f64
            })
            .fold(f64::INFINITY, f64::min)
    };
    let anchor = time(2000, &mut || {
        black_box(expm(black_box(&a_cl)).unwrap());
    });
    let eval = time(2000, &mut || {
        black_box(evaluate(&cl, &config, &x).unwrap().cost);
    });
    let plan = time(50, &mut || {
        black_box(maintenance.plan(&x_sf, &x, roll).unwrap().cost);
    });
    println!(
        "anchor expm {:.1} us; evaluate E {:.1} us (ratio {:.2}); maintenance plan {:.1} us (ratio {:.1})",
        anchor * 1e6,
        eval * 1e6,
        eval / anchor,
        plan * 1e6,
        plan / anchor
    );
    for method in [Method::Sqp, Method::Penalty] {
        let out = optimize(
            &config,
            &OptimizeOptions {
                n_starts: 40,
                seed: 7,
                method,
                ..OptimizeOptions::default()
            },
        )
        .unwrap();
        let n = out.states.len() + out.failed_starts;
        let ok = out.successes().count();
        let per_start = out.seconds / n as f64;
        println!(
            "{method:?}: {ok}/{n} starts reach E < 1e-8, {:.1} ms per start (ratio {:.0})",
            per_start * 1e3,
            per_start / anchor
        );
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
