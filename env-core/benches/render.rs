//! Frame time of the CPU renderer at the envs' default 480×480.
//!
//! Anchor (same run): filling the 480×480×3 frame with a constant color, the least any renderer
//! must do per frame. Printed after the criterion groups: ms/frame of each scene (wall clock, and
//! on-CPU from Linux's schedstat, which a loaded shared machine does not inflate) and its ratio to
//! the anchor. Scenes: the planar model (4 primitives), and a humanoid-sized one: a striped
//! cylinder, a figure of 14 capsule limbs and 2 box feet, and a translucent ghost of the same
//! figure (33 primitives) over the checkered floor. Then the envs' own scenes, drawn by
//! `env_core::envs::render` from each env's default camera after 100 zero-action steps: the
//! full-body humanoid of `CylinderBalance-v0` (its rapier collision primitives) is the frame the
//! 5 ms goal is about.

use criterion::{criterion_group, criterion_main, Criterion};
use env_core::env::Env;
use env_core::envs::{make, render, ENV_IDS};
use env_core::render::{Camera, Material, Renderer, Scene, WorldFrame};
use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use std::f64::consts::FRAC_PI_2;
use std::hint::black_box;
use std::time::{Duration, Instant};

const SIZE: usize = 480;

fn cylinder_pose(radius: f64, roll: f64) -> Isometry3<f64> {
    let axis_z = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), FRAC_PI_2);
    let spin = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), roll);
    Isometry3::from_parts(Vector3::new(0.0, radius, 0.0).into(), spin * axis_z)
}

/// (a) The simplified planar model: cylinder, foot box, telescopic link, lump mass, ground.
fn planar_scene() -> Scene {
    let mut s = Scene::new(Vector3::y());
    let r = 0.25;
    s.cylinder(
        cylinder_pose(r, 0.3),
        r,
        0.3,
        8,
        Material::opaque([0.85, 0.55, 0.2]),
    );
    s.cuboid(
        Isometry3::translation(0.0, 2.0 * r + 0.03, 0.0),
        Vector3::new(0.12, 0.03, 0.06),
        Material::opaque([0.3, 0.3, 0.35]),
    );
    s.capsule(
        Point3::new(0.0, 2.0 * r + 0.06, 0.0),
        Point3::new(0.05, 1.4, 0.0),
        0.03,
        Material::opaque([0.6, 0.6, 0.65]),
    );
    s.sphere(
        Point3::new(0.05, 1.4, 0.0),
        0.1,
        Material::opaque([0.2, 0.4, 0.85]),
    );
    s
}

/// A humanoid-like figure (14 capsules, 2 box feet) standing at `x` on top of a cylinder.
fn figure(s: &mut Scene, x: f64, base: f64, lean: f64, m: Material) {
    let p = |dx: f64, y: f64, z: f64| Point3::new(x + dx + lean * y, base + y, z);
    for side in [-1.0, 1.0] {
        let foot = p(0.0, 0.025, 0.09 * side);
        s.cuboid(
            Isometry3::translation(foot.x, foot.y, foot.z),
            Vector3::new(0.12, 0.025, 0.05),
            m,
        );
    }
    let mut c = |a: Point3<f64>, b: Point3<f64>, radius: f64| s.capsule(a, b, radius, m);
    for side in [-1.0, 1.0] {
        let z = 0.09 * side;
        c(p(0.0, 0.05, z), p(0.0, 0.45, z), 0.05); // shin
        c(p(0.0, 0.47, z), p(0.0, 0.88, z), 0.065); // thigh
        c(p(0.0, 1.36, 0.19 * side), p(0.02, 1.08, 0.21 * side), 0.04); // upper arm
        c(p(0.02, 1.05, 0.21 * side), p(0.12, 0.84, 0.2 * side), 0.035); // forearm
        c(p(0.12, 0.82, 0.2 * side), p(0.16, 0.76, 0.2 * side), 0.03); // hand
    }
    c(p(0.0, 0.92, -0.08), p(0.0, 0.92, 0.08), 0.1); // pelvis
    c(p(0.0, 1.0, 0.0), p(0.0, 1.22, 0.0), 0.11); // abdomen
    c(p(0.0, 1.3, -0.1), p(0.0, 1.3, 0.1), 0.12); // chest
    c(p(0.0, 1.5, 0.0), p(0.0, 1.62, 0.0), 0.1); // neck + head
}

/// (b) The humanoid on its cylinder with a translucent ghost of the reference pose.
fn humanoid_scene() -> Scene {
    let mut s = Scene::new(Vector3::y());
    let r = 0.25;
    s.cylinder(
        cylinder_pose(r, 0.7),
        r,
        0.4,
        8,
        Material::opaque([0.85, 0.55, 0.2]),
    );
    figure(
        &mut s,
        0.0,
        2.0 * r,
        0.0,
        Material::opaque([0.75, 0.72, 0.68]),
    );
    figure(
        &mut s,
        0.04,
        2.0 * r,
        0.06,
        Material::translucent([0.3, 0.9, 0.4], 0.35),
    );
    s
}

/// Nanoseconds this thread has spent on a CPU (Linux's schedstat), if the kernel tells. On a
/// shared machine wall-clock time also counts the time other processes held the core.
fn thread_cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

/// Mean wall-clock and (if known) on-CPU time per call of `f` over about `budget`.
fn time_per_call(budget: Duration, mut f: impl FnMut()) -> (Duration, Option<Duration>) {
    f();
    let cpu0 = thread_cpu_ns();
    let start = Instant::now();
    let mut n = 0u32;
    while start.elapsed() < budget {
        f();
        n += 1;
    }
    let wall = start.elapsed() / n;
    let cpu = cpu0
        .zip(thread_cpu_ns())
        .map(|(a, b)| Duration::from_nanos((b - a) / n as u64));
    (wall, cpu)
}

/// Every env env-core can build on its own, after 100 zero-action steps from seed 0 (or until its
/// episode ends). `CyclicGait-v0` needs the baselines crate's gait designer and is left out here.
fn env_scenes() -> Vec<(&'static str, Box<dyn Env>)> {
    let mut envs = Vec::new();
    for id in ENV_IDS {
        let Ok(mut env) = make(id, &[]) else {
            println!("{id}: not built on its own (needs a registered designer), skipped");
            continue;
        };
        env.reset(Some(0)).unwrap();
        let zero = vec![0.0; env.spec().action_dim];
        for _ in 0..100 {
            let out = env.step(&zero).unwrap();
            if out.terminated || out.truncated {
                break;
            }
        }
        envs.push((id, env));
    }
    envs
}

fn cpu_note(cpu: Option<Duration>) -> String {
    cpu.map(|c| format!(" ({:.3} ms on-CPU)", c.as_secs_f64() * 1e3))
        .unwrap_or_default()
}

fn bench(c: &mut Criterion) {
    let frame = WorldFrame::y_up();
    let planar = planar_scene();
    let humanoid = humanoid_scene();
    let side = Camera::side(Point3::new(0.0, 0.8, 0.0), 2.6, &frame).unwrap();
    let three_quarter = Camera::three_quarter(Point3::new(0.0, 1.2, 0.0), 3.2, &frame).unwrap();
    let mut renderer = Renderer::new(SIZE, SIZE).unwrap();
    let mut fill = vec![0u8; SIZE * SIZE * 3];

    let mut g = c.benchmark_group("render_480x480");
    g.bench_function("anchor_fill_constant", |b| {
        b.iter(|| {
            for px in fill.chunks_exact_mut(3) {
                px.copy_from_slice(black_box(&[120, 160, 200]));
            }
            black_box(&fill);
        })
    });
    g.bench_function("planar_side", |b| {
        b.iter(|| black_box(renderer.render(&planar, &side).unwrap()[0]))
    });
    g.bench_function("humanoid_ghost_three_quarter", |b| {
        b.iter(|| black_box(renderer.render(&humanoid, &three_quarter).unwrap()[0]))
    });
    renderer.set_parallel(true);
    g.bench_function("humanoid_ghost_three_quarter_parallel", |b| {
        b.iter(|| black_box(renderer.render(&humanoid, &three_quarter).unwrap()[0]))
    });
    renderer.set_parallel(false);
    let envs = env_scenes();
    let mut scene = Scene::new(Vector3::z());
    for (id, env) in &envs {
        g.bench_function(format!("env_{}", id.trim_start_matches("geta/")), |b| {
            b.iter(|| black_box(render(env.as_ref(), &mut renderer, &mut scene, None).unwrap()[0]))
        });
    }
    g.finish();

    // The summary: the same measurements interleaved, as ratios to the anchor of this run.
    let budget = Duration::from_millis(1500);
    let (anchor, anchor_cpu) = time_per_call(budget, || {
        for px in fill.chunks_exact_mut(3) {
            px.copy_from_slice(black_box(&[120, 160, 200]));
        }
        black_box(&fill);
    });
    println!(
        "anchor (fill 480x480x3): {:.3} ms/frame{}",
        anchor.as_secs_f64() * 1e3,
        cpu_note(anchor_cpu)
    );
    for (name, scene, cam, parallel) in [
        ("planar_side", &planar, &side, false),
        (
            "humanoid_ghost_three_quarter",
            &humanoid,
            &three_quarter,
            false,
        ),
        (
            "humanoid_ghost_three_quarter_parallel",
            &humanoid,
            &three_quarter,
            true,
        ),
    ] {
        renderer.set_parallel(parallel);
        let (t, cpu) = time_per_call(budget, || {
            black_box(renderer.render(scene, cam).unwrap()[0]);
        });
        // A parallel frame runs on other threads too: only its wall-clock time means anything.
        // Serial frames compare on-CPU times where known, which other processes do not inflate.
        let (ratio, of) = match (cpu, anchor_cpu) {
            (Some(c), Some(a)) if !parallel => (c.as_secs_f64() / a.as_secs_f64(), "on-CPU"),
            _ => (t.as_secs_f64() / anchor.as_secs_f64(), "wall-clock"),
        };
        let cpu = if parallel { None } else { cpu };
        println!(
            "{name}: {:.3} ms/frame{}, {ratio:.1}x the anchor ({of})",
            t.as_secs_f64() * 1e3,
            cpu_note(cpu),
        );
    }
    renderer.set_parallel(false);
    for (id, env) in &envs {
        let (t, cpu) = time_per_call(budget, || {
            black_box(render(env.as_ref(), &mut renderer, &mut scene, None).unwrap()[0]);
        });
        let (ratio, of) = match (cpu, anchor_cpu) {
            (Some(c), Some(a)) => (c.as_secs_f64() / a.as_secs_f64(), "on-CPU"),
            _ => (t.as_secs_f64() / anchor.as_secs_f64(), "wall-clock"),
        };
        println!(
            "{id} ({} primitives, default camera): {:.3} ms/frame{}, {ratio:.1}x the anchor ({of})",
            scene.primitives.len(),
            t.as_secs_f64() * 1e3,
            cpu_note(cpu),
        );
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
