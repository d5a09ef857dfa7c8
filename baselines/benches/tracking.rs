//! The whole tracking control step for the 31-DOF humanoid (dissertation: 1.48-1.61 ms in C++),
//! split into dynamics (PD law, CRBA, RNEA, Jacobians, J̇q̇), step 1 and step 2; and step 1 inside
//! the tracker with Algorithm 1 against clarabel, the anchor, on the same states.

use std::hint::black_box;

use baselines::tracking::{Method, Minimize, Reference, StepTimes, Tracker, TrackerConfig};
use criterion::{criterion_group, criterion_main, Criterion};
use env_core::envs::cylinder_balance_pose::standing_pose;
use env_core::mocap::ContactState;
use env_core::model::humanoid::{humanoid, Feet, FEET_LINKS};
use env_core::rng::Rng;

struct State {
    q: Vec<f64>,
    v: Vec<f64>,
    q_ref: Vec<f64>,
    a_ref: Vec<f64>,
    contacts: [ContactState; 2],
}

/// Measured states near the stance, tracking perturbed references: both feet flat, and one foot
/// flat with the other in the air.
fn states() -> Vec<State> {
    let robot = humanoid(Feet::Flat);
    let mut q0 = standing_pose(&robot, Feet::Flat, 0.254).unwrap();
    q0[2] -= 0.508;
    let mut rng = Rng::new(7);
    (0..64)
        .map(|k| {
            let mut s = State {
                q: q0.clone(),
                v: vec![0.0; robot.nv],
                q_ref: q0.clone(),
                a_ref: vec![0.0; robot.nv],
                contacts: if k % 2 == 0 {
                    [ContactState::Face; 2]
                } else {
                    [ContactState::Face, ContactState::None]
                },
            };
            for j in 7..robot.nq {
                s.q[j] += 0.05 * rng.normal();
                s.q_ref[j] += 0.05 * rng.normal();
            }
            for j in 6..robot.nv {
                s.v[j] = 0.3 * rng.normal();
                s.a_ref[j] = 0.5 * rng.normal();
            }
            s
        })
        .collect()
}

fn step_all(t: &mut Tracker, states: &[State], zero: &[f64], tau: &mut [f64]) -> StepTimes {
    let mut sum = StepTimes::default();
    for s in states {
        let r = Reference {
            q: &s.q_ref,
            v: zero,
            a: &s.a_ref,
            contacts: &s.contacts,
        };
        t.step(&s.q, &s.v, &r, tau).unwrap();
        let times = t.last().times();
        sum.dynamics += times.dynamics;
        sum.step1 += times.step1;
        sum.step2 += times.step2;
    }
    sum
}

fn bench(c: &mut Criterion) {
    let robot = humanoid(Feet::Flat);
    let states = states();
    let zero = vec![0.0; robot.nv];
    let mut tau = vec![0.0; robot.joints.len()];
    let mut group = c.benchmark_group("tracker_step");
    let tracker = |method, minimize| {
        let config = TrackerConfig {
            method,
            minimize,
            ..TrackerConfig::default()
        };
        Tracker::new(&robot, &FEET_LINKS, config).unwrap()
    };
    let cases = [
        ("algorithm1", Method::Algorithm1, Minimize::None),
        ("algorithm1_min_force", Method::Algorithm1, Minimize::Sum),
        ("clarabel", Method::Clarabel, Minimize::None),
    ];
    for (name, method, minimize) in cases {
        let mut t = tracker(method, minimize);
        group.bench_function(name, |b| {
            b.iter(|| black_box(step_all(&mut t, &states, &zero, &mut tau)))
        });
    }
    group.finish();
    // The split, averaged over repeated passes in this run; clarabel's step 1 is the anchor.
    let n = states.len() as f64;
    let mut split = |method, minimize, reps: usize| {
        let mut t = tracker(method, minimize);
        step_all(&mut t, &states, &zero, &mut tau);
        let mut sum = StepTimes::default();
        for _ in 0..reps {
            let s = step_all(&mut t, &states, &zero, &mut tau);
            sum.dynamics += s.dynamics;
            sum.step1 += s.step1;
            sum.step2 += s.step2;
        }
        let k = 1e6 / (n * reps as f64);
        (sum.dynamics * k, sum.step1 * k, sum.step2 * k)
    };
    let (_, ref_step1, _) = split(Method::Clarabel, Minimize::None, 20);
    for (name, method, minimize) in cases {
        let (d, s1, s2) = split(method, minimize, 200);
        println!(
            "{name}: whole step {:.1} us = dynamics {d:.1} + step 1 {s1:.1} + step 2 {s2:.1} us; \
             step 1 {:.1}x faster than clarabel's {ref_step1:.1} us",
            d + s1 + s2,
            ref_step1 / s1
        );
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
