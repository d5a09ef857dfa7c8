//! Dynamics algorithms on the geta humanoid. `evals/bench_dynamics.py` runs this together with
//! Pinocchio's C++ on the same URDF and calls, and reports the ratio per algorithm (the anchor).

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion, SamplingMode};
use env_core::dynamics::{self, Data};
use env_core::model::humanoid::{humanoid, Feet};
use env_core::model::Robot;
use env_core::rng::Rng;
use nalgebra::Vector3;

const N_STATES: usize = 64;

struct States {
    q: Vec<Vec<f64>>,
    v: Vec<Vec<f64>>,
    a: Vec<Vec<f64>>,
    tau: Vec<Vec<f64>>,
}

fn states(robot: &Robot, data: &mut Data) -> States {
    let mut rng = Rng::new(7);
    let mut s = States {
        q: vec![],
        v: vec![],
        a: vec![],
        tau: vec![],
    };
    for _ in 0..N_STATES {
        let mut q = robot.neutral();
        for x in q.iter_mut().take(3) {
            *x = rng.uniform_in(-1.0, 1.0);
        }
        for x in q.iter_mut().take(7).skip(3) {
            *x = rng.normal();
        }
        robot.normalize(&mut q);
        for x in q.iter_mut().skip(7) {
            *x = rng.uniform_in(-1.5, 1.5);
        }
        let v: Vec<f64> = (0..robot.nv).map(|_| rng.uniform_in(-2.0, 2.0)).collect();
        let a: Vec<f64> = (0..robot.nv).map(|_| rng.uniform_in(-3.0, 3.0)).collect();
        s.tau
            .push(dynamics::rnea(robot, data, &q, &v, &a).as_slice().to_vec());
        s.q.push(q);
        s.v.push(v);
        s.a.push(a);
    }
    s
}

fn bench(c: &mut Criterion) {
    let robot = humanoid(Feet::Flat);
    let mut data = Data::new(&robot);
    let s = states(&robot, &mut data);
    let link = robot.link_index("l_foot").unwrap();
    let point = Vector3::new(0.1, 0.0, -0.075);
    let mut g = c.benchmark_group("dynamics");
    // 200 samples of about 1 ms each, as evals/pinocchio_bench times Pinocchio: samples this short
    // mostly fit in one scheduler slice, so on a loaded machine the medians of both compare.
    g.sampling_mode(SamplingMode::Flat)
        .sample_size(200)
        .measurement_time(Duration::from_millis(200));
    let mut k = 0usize;
    let mut next = || {
        k = (k + 1) % N_STATES;
        k
    };
    g.bench_function("rnea", |b| {
        b.iter(|| {
            let i = next();
            black_box(dynamics::rnea(&robot, &mut data, &s.q[i], &s.v[i], &s.a[i])[0])
        })
    });
    g.bench_function("nonlinear_effects", |b| {
        b.iter(|| {
            let i = next();
            black_box(dynamics::nonlinear_effects(&robot, &mut data, &s.q[i], &s.v[i])[0])
        })
    });
    g.bench_function("crba", |b| {
        b.iter(|| {
            let i = next();
            black_box(dynamics::crba(&robot, &mut data, &s.q[i])[(0, 0)])
        })
    });
    g.bench_function("aba", |b| {
        b.iter(|| {
            let i = next();
            black_box(dynamics::aba(&robot, &mut data, &s.q[i], &s.v[i], &s.tau[i])[0])
        })
    });
    g.bench_function("jacobian", |b| {
        b.iter(|| {
            let i = next();
            black_box(dynamics::jacobian(&robot, &mut data, &s.q[i], link, &point)[(0, 0)])
        })
    });
    g.bench_function("jdot_qdot", |b| {
        b.iter(|| {
            let i = next();
            black_box(dynamics::jdot_qdot(&robot, &mut data, &s.q[i], &s.v[i], link, &point)[0])
        })
    });
    g.bench_function("com", |b| {
        b.iter(|| {
            let i = next();
            black_box(dynamics::center_of_mass(&robot, &mut data, &s.q[i])[0])
        })
    });
    g.bench_function("com_jacobian", |b| {
        b.iter(|| {
            let i = next();
            black_box(dynamics::com_jacobian(&robot, &mut data, &s.q[i])[(0, 0)])
        })
    });
    g.bench_function("centroidal_momentum_matrix", |b| {
        b.iter(|| {
            let i = next();
            black_box(dynamics::centroidal_momentum_matrix(&robot, &mut data, &s.q[i])[(0, 0)])
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
