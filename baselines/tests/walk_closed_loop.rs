//! `StaticWalk` closing the loop on `geta/CylinderWalk-v0` (rapier): the env's own step counter and
//! cylinder roll, not the controller's, judge the walk. `GETA_DEBUG=1` prints every phase change;
//! `GETA_WALK_SETTINGS` (key=value, comma-separated) overrides `WalkSettings` in the measurement.

use baselines::balance::full_body::FullBodyConfig;
use baselines::walk::{FootPhase, StaticWalk, WalkSettings, WalkTrace};
use env_core::env::{ConfigValue, Env};
use env_core::envs::CylinderWalk;
use env_core::model::humanoid::Feet;

/// Per completed env step: (time, roll of the step); whether the robot is still up at the end; and
/// the traces of every control step.
fn walk(seconds: f64, seed: u64) -> (Vec<(f64, f64)>, bool, Vec<WalkTrace>) {
    let kwargs: Vec<(String, ConfigValue)> = vec![];
    let mut env = CylinderWalk::from_kwargs(&kwargs).unwrap();
    // GETA_WALK_SETTINGS="shift_ratio=0.9,unload_height=0.03" overrides the settings.
    let mut settings = WalkSettings::default();
    for kv in std::env::var("GETA_WALK_SETTINGS")
        .unwrap_or_default()
        .split(',')
    {
        if let Some((k, v)) = kv.split_once('=') {
            settings.set(k, v.parse().unwrap()).unwrap();
        }
    }
    let mut c = StaticWalk::new(
        Feet::Geta,
        0.254,
        157.0,
        0.1,
        1,
        FullBodyConfig::default(),
        settings,
    )
    .unwrap();
    env.reset(Some(seed)).unwrap();
    let (od, nj, dt) = (env.spec().obs_dim(), env.spec().action_dim, env.spec().dt);
    let keys = env.spec().info_keys.clone();
    let key = |k: &str| keys.iter().position(|x| *x == k).unwrap();
    let (mut obs32, mut obs, mut a) = (vec![0f32; od], vec![0.0; od], vec![0.0; nj]);
    let mut info = vec![0.0; keys.len()];
    // GETA_DEBUG=n prints every n-th control step too (100 if not a number).
    let debug_every = std::env::var("GETA_DEBUG")
        .ok()
        .map(|s| s.parse().unwrap_or(100));
    let debug = debug_every.is_some();
    let mut steps = vec![];
    let mut phase = None;
    let mut traces = vec![];
    for step in 0..(seconds / dt).round() as usize {
        env.observe(&mut obs32);
        for (d, s) in obs.iter_mut().zip(&obs32) {
            *d = f64::from(*s);
        }
        c.act(&obs, od, &[step == 0], &mut a).unwrap();
        let out = env.step(&a).unwrap();
        env.info(&mut info);
        let t = c.trace(0);
        traces.push(*t);
        if debug && (t.phase != phase || step % debug_every.unwrap_or(100) == 0) {
            eprintln!(
                "t {:.3} {:?} ref steps {} roll {:.3} | env steps {} roll {:.4} cyl {:.4} tilt {:.3} F {:.0} {:.0} | COM y {:.3} ref {:.3} COP y {:.3} ref {:.3} | COP x {:.3} des {:.3} COM x {:.3} FT {:.0} {:.0}",
                info[key("time")],
                t.phase,
                t.steps,
                t.roll,
                info[key("steps")],
                info[key("roll_per_step")],
                info[key("cylinder_roll")],
                info[key("tilt")],
                info[key("left_force")],
                info[key("right_force")],
                t.com.y,
                t.reference_com.y,
                t.cop.y,
                t.reference_cop.y,
                t.cop.x,
                t.desired_cop.x,
                t.com.x,
                obs[62],
                obs[68],
            );
            phase = t.phase;
        }
        if info[key("steps")] as usize > steps.len() {
            steps.push((info[key("time")], info[key("roll_per_step")]));
        }
        if out.terminated || out.truncated {
            return (steps, false, traces);
        }
    }
    (steps, true, traces)
}

#[test]
#[ignore = "measurement: 40 s of walking; run with --release --ignored --nocapture"]
fn static_walk_measurement() {
    let seconds = std::env::var("GETA_WALK_SECONDS").map_or(40.0, |s| s.parse().unwrap());
    let seed = std::env::var("GETA_WALK_SEED").map_or(0, |s| s.parse().unwrap());
    let (steps, up, _) = walk(seconds, seed);
    eprintln!("up {up}, steps {steps:?}");
}

#[test]
fn the_walk_starts_by_shifting_the_com_over_the_support_foot() {
    // State b of the half step: the planned COM moves toward P (the right foot, y < 0); the
    // measured COM must follow it while the robot stays up and both feet keep the cylinder.
    let (steps, up, traces) = walk(1.6, 0);
    assert!(up && steps.is_empty(), "{steps:?}");
    let last = traces.last().unwrap();
    assert_eq!(last.phase, Some(FootPhase::Shift));
    let (planned, measured) = (last.reference_com.y, last.com.y);
    assert!(
        planned < -0.04,
        "the plan should be most of the way over P: {planned}"
    );
    assert!(
        (measured - planned).abs() < 0.3 * planned.abs(),
        "measured COM y {measured} vs planned {planned}"
    );
}

#[test]
fn bad_input_is_a_clear_error() {
    let e = StaticWalk::new(
        Feet::Geta,
        0.254,
        157.0,
        0.1,
        0,
        FullBodyConfig::default(),
        WalkSettings::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("num_envs"), "{e}");
    let e = StaticWalk::new(
        Feet::Geta,
        0.254,
        157.0,
        -0.1,
        1,
        FullBodyConfig::default(),
        WalkSettings::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("alpha"), "{e}");
    let mut c = StaticWalk::new(
        Feet::Geta,
        0.254,
        157.0,
        0.1,
        1,
        FullBodyConfig::default(),
        WalkSettings::default(),
    )
    .unwrap();
    let mut a = vec![0.0; 25];
    let e = c
        .act(&[0.0; 10], 72, &[true], &mut a)
        .unwrap_err()
        .to_string();
    assert!(e.contains("obs"), "{e}");
}
