//! Cost of one physics step of the rapier world: the cylinder alone (rolling), and the cylinder
//! with a 60 kg box resting on top, against an anchor measured in the same run: one free ball
//! resting on the floor. Each sample is a fresh world, settled, then stepped `STEPS` times (the box
//! falls off the cylinder within seconds, so a sample must stay short).
//!
//! Besides criterion's report, prints per-step medians and the ratio to the anchor.

use std::hint::black_box;
use std::time::Instant;

use criterion::{criterion_group, BatchSize, Criterion};
use env_core::sim::rapier::{CylinderConfig, World, WorldConfig};
use rapier3d_f64::prelude::*;

const STEPS: usize = 500;

fn ball_world() -> World {
    let mut world = World::new(&WorldConfig {
        cylinder: None,
        ..WorldConfig::default()
    })
    .unwrap();
    world.physics.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(0.0, 0.0, 0.1))
            .can_sleep(false),
        ColliderBuilder::ball(0.1).mass(1.0),
    );
    settle(world)
}

fn cylinder_world() -> World {
    let mut world = World::new(&WorldConfig::default()).unwrap();
    let body = world.cylinder().unwrap().body;
    let r = world.cylinder().unwrap().radius;
    world.physics.bodies[body].set_linvel(Vector::new(0.5, 0.0, 0.0), true);
    world.physics.bodies[body].set_angvel(Vector::new(0.0, 0.5 / r, 0.0), true);
    settle(world)
}

fn cylinder_box_world() -> World {
    let mut world = World::new(&WorldConfig::default()).unwrap();
    let top = 2.0 * CylinderConfig::default().radius;
    world
        .add_box(
            Vector::new(0.2, 0.2, 0.05),
            60.0,
            Pose::from_translation(Vector::new(0.0, 0.0, top + 0.05)),
            1.0,
        )
        .unwrap();
    settle(world)
}

fn settle(mut world: World) -> World {
    for _ in 0..100 {
        world.step();
    }
    world
}

fn run(mut world: World) -> World {
    for _ in 0..STEPS {
        world.step();
    }
    world
}

type Scene = (&'static str, fn() -> World);
const SCENES: [Scene; 3] = [
    ("anchor_ball_on_floor", ball_world),
    ("cylinder_alone", cylinder_world),
    ("cylinder_with_box", cylinder_box_world),
];

fn bench_steps(c: &mut Criterion) {
    let mut group = c.benchmark_group(format!("rapier_world_{STEPS}_steps"));
    group.sample_size(20);
    for (name, make) in SCENES {
        group.bench_function(name, |b| {
            b.iter_batched(make, |w| black_box(run(w)), BatchSize::PerIteration)
        });
    }
    group.finish();
}

/// Median microseconds per step over `samples` fresh worlds.
fn median_step_us(make: fn() -> World, samples: usize) -> f64 {
    let mut t: Vec<f64> = (0..samples)
        .map(|_| {
            let w = make();
            let start = Instant::now();
            black_box(run(w));
            start.elapsed().as_secs_f64() * 1e6 / STEPS as f64
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[samples / 2]
}

fn ratios() {
    // Interleave the scenes so machine load affects them alike.
    let mut per_scene = vec![Vec::new(); SCENES.len()];
    for _ in 0..5 {
        for (i, (_, make)) in SCENES.iter().enumerate() {
            per_scene[i].push(median_step_us(*make, 5));
        }
    }
    let med = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let anchor = med(&mut per_scene[0]);
    for (i, (name, _)) in SCENES.iter().enumerate() {
        let us = med(&mut per_scene[i]);
        println!(
            "rapier_world {name}: {us:.2} us/step, {:.2}x the anchor ({anchor:.2} us/step)",
            us / anchor
        );
    }
}

criterion_group!(benches, bench_steps);

fn main() {
    benches();
    ratios();
    Criterion::default().configure_from_args().final_summary();
}
