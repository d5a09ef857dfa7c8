//! A digest of geta/CylinderBalance-v0's float32 observations over a balanced episode, for checking
//! that a change to the physics code (the vendored rapier, `env-core/src/sim/rapier`) is
//! bit-identical: run it before and after, the digests must match. `FullBodyBalance` balances the
//! robot through a 40 N x 100 ms push at 0.2 s, in torque and in position control, geta and flat
//! feet. It also prints the mean wall time of `env.step` (the controller's time excluded), to
//! compare a physics change's cost on the same episodes. Settings: GD_STEPS (default 2500, 5 s),
//! GD_SEED (default 0).
//!
//!     cargo run --release -p baselines --example step_digest
use baselines::balance::full_body::{Control, FullBodyBalance, FullBodyConfig, ObserveMode};
use env_core::env::{ConfigValue, Env};
use env_core::envs::CylinderBalance;

fn var(k: &str, d: &str) -> String {
    std::env::var(k).unwrap_or_else(|_| d.to_string())
}

/// FNV-1a over the observations' bits, step by step, the step the episode ended at, its first
/// observation entry and the mean time of an env step (s).
fn digest(feet: &str, control: &str, steps: usize, seed: u64) -> (u64, usize, f32, f64) {
    let kw: Vec<(String, ConfigValue)> = vec![
        ("feet".into(), ConfigValue::Str(feet.into())),
        ("control".into(), ConfigValue::Str(control.into())),
        ("push_force".into(), ConfigValue::Float(40.0)),
        ("push_time".into(), ConfigValue::Float(0.2)),
    ];
    let mut env = CylinderBalance::from_kwargs(&kw).unwrap();
    let ctrl = if control == "torque" {
        Control::Torque
    } else {
        Control::Position
    };
    let mut c = FullBodyBalance::for_env(
        env.config().feet,
        0.254,
        157.0,
        ctrl,
        ObserveMode::Sensors,
        1,
        FullBodyConfig::default(),
    )
    .unwrap();
    env.reset(Some(seed)).unwrap();
    let (od, nj) = (env.spec().obs_dim(), env.spec().action_dim);
    let (mut obs32, mut obs, mut a) = (vec![0f32; od], vec![0.0; od], vec![0.0; nj]);
    let mut h: u64 = 0xcbf29ce484222325;
    let mut stepping = std::time::Duration::ZERO;
    for step in 0..steps {
        env.observe(&mut obs32);
        for x in &obs32 {
            for b in x.to_bits().to_le_bytes() {
                h = (h ^ u64::from(b)).wrapping_mul(0x100000001b3);
            }
        }
        for (d, s) in obs.iter_mut().zip(&obs32) {
            *d = f64::from(*s);
        }
        c.act(&obs, &[step == 0], &mut a).unwrap();
        let t0 = std::time::Instant::now();
        let out = env.step(&a).unwrap();
        stepping += t0.elapsed();
        if out.terminated || out.truncated {
            return (
                h,
                step + 1,
                obs32[0],
                stepping.as_secs_f64() / (step + 1) as f64,
            );
        }
    }
    (h, steps, obs32[0], stepping.as_secs_f64() / steps as f64)
}

fn main() {
    let steps: usize = var("GD_STEPS", "2500").parse().unwrap();
    let seed: u64 = var("GD_SEED", "0").parse().unwrap();
    for (feet, control) in [("geta", "torque"), ("geta", "position"), ("flat", "torque")] {
        let (h, n, o0, step_time) = digest(feet, control, steps, seed);
        println!(
            "{feet:4} {control:8} steps {n:5} digest {h:016x} obs[0] {o0:+.6e} ({:.1} us per env step)",
            step_time * 1e6
        );
    }
}
