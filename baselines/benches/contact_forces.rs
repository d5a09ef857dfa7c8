//! Step 1 solvers on the same problems: Algorithm 1 (projection, and with minimum forces) against
//! clarabel's SOCP, the anchor. Prints the per-solve ratio of each to clarabel.

use std::hint::black_box;
use std::time::Instant;

use baselines::tracking::problems::{mixed, Problem};
use baselines::tracking::{
    socp, Algorithm1, ContactForces, ForceNorm, MinForceStrategy, Total, WrenchSet,
};
use criterion::{criterion_group, criterion_main, Criterion};
use env_core::rng::Rng;

fn problems(kind: &str) -> Vec<(WrenchSet, Problem)> {
    let mut rng = Rng::new(99);
    (0..400)
        .map(|i| mixed(&mut rng, i))
        .filter(|p| match kind {
            "feet" => p.g.ncols() % 12 == 0,
            _ => true,
        })
        .take(96)
        .map(|p| {
            let set = WrenchSet::new(&p.g, &[p.mu], ForceNorm::Normal, Total::Sum).unwrap();
            (set, p)
        })
        .collect()
}

fn per_solve(f: &mut dyn FnMut(), n: usize, reps: usize) -> f64 {
    let start = Instant::now();
    for _ in 0..reps {
        f();
    }
    start.elapsed().as_secs_f64() / (reps * n) as f64
}

fn bench(c: &mut Criterion) {
    for kind in ["feet", "mixed"] {
        let set = problems(kind);
        let n = set.len();
        let mut alg = Algorithm1::new();
        let mut out = ContactForces::zeros(8);
        let mut group = c.benchmark_group(format!("step1_{kind}"));
        group.bench_function("clarabel", |b| {
            b.iter(|| {
                for (s, p) in &set {
                    black_box(socp::project(s, &p.w).unwrap());
                }
            })
        });
        group.bench_function("algorithm1", |b| {
            b.iter(|| {
                for (s, p) in &set {
                    alg.solve(s, &p.w, &mut out).unwrap();
                    black_box(&out);
                }
            })
        });
        group.bench_function("algorithm1_min_force", |b| {
            b.iter(|| {
                for (s, p) in &set {
                    alg.solve_min_force(s, &p.w, MinForceStrategy::Hybrid, &mut out)
                        .unwrap();
                    black_box(&out);
                }
            })
        });
        group.bench_function("algorithm1_min_force_shift", |b| {
            b.iter(|| {
                for (s, p) in &set {
                    alg.solve_min_force(s, &p.w, MinForceStrategy::Shift, &mut out)
                        .unwrap();
                    black_box(&out);
                }
            })
        });
        group.finish();
        // The ratio against the anchor, measured back to back in this run.
        let t_ref = per_solve(
            &mut || {
                for (s, p) in &set {
                    black_box(socp::project(s, &p.w).unwrap());
                }
            },
            n,
            5,
        );
        let t_alg = per_solve(
            &mut || {
                for (s, p) in &set {
                    alg.solve(s, &p.w, &mut out).unwrap();
                }
            },
            n,
            50,
        );
        let t_min = per_solve(
            &mut || {
                for (s, p) in &set {
                    alg.solve_min_force(s, &p.w, MinForceStrategy::Hybrid, &mut out)
                        .unwrap();
                }
            },
            n,
            20,
        );
        println!(
            "{kind}: clarabel {:.1} us, Algorithm 1 {:.2} us ({:.1}x faster), with minimum force {:.2} us ({:.1}x faster)",
            t_ref * 1e6,
            t_alg * 1e6,
            t_ref / t_alg,
            t_min * 1e6,
            t_ref / t_min
        );
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
