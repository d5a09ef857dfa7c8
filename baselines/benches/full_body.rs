//! Cost of one `FullBodyBalance::act` control step (parse, measure and estimate, both LQR loops, the
//! desired COP and the torque-mapping QP or the PID position mapping) for one env, against an anchor
//! measured in the same run: one CRBA of the humanoid (`env_core::dynamics::crba`). The printed ratio
//! act/anchor is what to compare across machines; the goal is ≤ 50 µs per step. Only the ratio:
//! `cargo bench -p baselines --bench full_body -- --warm-up-time 1 --measurement-time 1 anchor`.

#[path = "../tests/full_body_support/mod.rs"]
mod support;

use baselines::balance::full_body::{Control, FullBodyBalance, FullBodyConfig, ObserveMode};
use criterion::{criterion_group, criterion_main, Criterion};
use env_core::dynamics::{crba, Data};
use env_core::model::humanoid::Feet;
use std::hint::black_box;
use std::time::Instant;

fn controller(feet: Feet, control: Control) -> (FullBodyBalance, Vec<f64>) {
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
    let (_, row) = support::static_observation(&g, c.models(), false);
    let mut a = vec![0.0; g.num_joints()];
    c.act(&row, &[true], &mut a).unwrap();
    (c, row)
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("full_body");
    let (robot_ctl, _) = controller(Feet::Geta, Control::Torque);
    let robot = robot_ctl.geometry().robot.clone();
    let mut data = Data::new(&robot);
    let q = robot.neutral();
    group.bench_function("anchor_crba", |b| {
        b.iter(|| {
            black_box(crba(&robot, &mut data, black_box(&q)));
        })
    });
    let cases = [
        ("act_geta_torque", Feet::Geta, Control::Torque),
        ("act_flat_torque", Feet::Flat, Control::Torque),
        ("act_geta_position", Feet::Geta, Control::Position),
    ];
    for (name, feet, control) in cases {
        let (mut ctl, row) = controller(feet, control);
        let mut a = vec![0.0; ctl.action_dim()];
        group.bench_function(name, |b| {
            b.iter(|| {
                ctl.act(black_box(&row), &[false], &mut a).unwrap();
                black_box(&a);
            })
        });
    }
    group.finish();

    // The ratio in this run: act and the anchor timed in alternating batches of ~0.2 ms each (a
    // batch that outlasts a time slice of a loaded machine is preempted: its best is not the cost),
    // the best of 400 batches each.
    let batch = |calls: usize, f: &mut dyn FnMut()| {
        let t = Instant::now();
        for _ in 0..calls {
            f();
        }
        t.elapsed().as_secs_f64() / calls as f64
    };
    let mut crba_call = || {
        black_box(crba(&robot, &mut data, black_box(&q)));
    };
    let calls = |per_call: f64| ((2e-4 / per_call) as usize).max(1);
    let anchor_calls = calls(batch(1000, &mut crba_call));
    for (name, feet, control) in cases {
        let (mut ctl, row) = controller(feet, control);
        let mut a = vec![0.0; ctl.action_dim()];
        let mut act_call = || {
            ctl.act(black_box(&row), &[false], &mut a).unwrap();
            black_box(&a);
        };
        let act_calls = calls(batch(100, &mut act_call));
        let (mut act, mut anchor) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..400 {
            anchor = anchor.min(batch(anchor_calls, &mut crba_call));
            act = act.min(batch(act_calls, &mut act_call));
        }
        println!(
            "{name} {:.2} us, anchor CRBA {:.2} us, ratio act/anchor = {:.2} (goal act <= 50 us)",
            act * 1e6,
            anchor * 1e6,
            act / anchor
        );
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
