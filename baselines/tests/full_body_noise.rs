//! `FullBodyBalance` on `geta/CylinderBalance-v0` with the env's default sensor noise
//! (`sensor_noise=1`): the estimator's IMU fusion, pitch-bias state and roll-bias low pass must
//! hold seeds that fell without them (evals/reports/full_body_push.md, branches `noise` and
//! session 15's notes).

use baselines::balance::full_body::{Control, FullBodyBalance, FullBodyConfig, ObserveMode};
use env_core::env::{ConfigValue, Env};
use env_core::envs::CylinderBalance;
use env_core::model::humanoid::Feet;

/// Seconds the torque loop stays up (seed `seed`, no push, the env's `sensor_noise` = `noise`), up
/// to `seconds`; `each_step` sees the controller and the env after each action, before the step.
fn episode(
    feet: Feet,
    seed: u64,
    seconds: f64,
    noise: f64,
    config: FullBodyConfig,
    mut each_step: impl FnMut(usize, &FullBodyBalance, &CylinderBalance),
) -> f64 {
    let name = match feet {
        Feet::Flat => "flat",
        Feet::Geta => "geta",
    };
    let kwargs: Vec<(String, ConfigValue)> = vec![
        ("feet".into(), ConfigValue::Str(name.into())),
        ("push_force".into(), ConfigValue::Float(0.0)),
        ("sensor_noise".into(), ConfigValue::Float(noise)),
    ];
    let mut env = CylinderBalance::from_kwargs(&kwargs).unwrap();
    let mut c = FullBodyBalance::for_env(
        feet,
        0.254,
        157.0,
        Control::Torque,
        ObserveMode::Sensors,
        1,
        config,
    )
    .unwrap();
    env.reset(Some(seed)).unwrap();
    let (od, nj, dt) = (env.spec().obs_dim(), env.spec().action_dim, env.spec().dt);
    let (mut obs32, mut obs, mut a) = (vec![0f32; od], vec![0.0; od], vec![0.0; nj]);
    let n = (seconds / dt).round() as usize;
    for step in 0..n {
        env.observe(&mut obs32);
        for (d, s) in obs.iter_mut().zip(&obs32) {
            *d = f64::from(*s);
        }
        c.act(&obs, &[step == 0], &mut a).unwrap();
        each_step(step, &c, &env);
        let out = env.step(&a).unwrap();
        if out.terminated || out.truncated {
            return (step + 1) as f64 * dt;
        }
    }
    seconds
}

/// Seconds the torque loop stays up on the noisy env (seed `seed`, no push), up to `seconds`.
fn survival(feet: Feet, seed: u64, seconds: f64, config: FullBodyConfig) -> f64 {
    episode(feet, seed, seconds, 1.0, config, |_, _, _| {})
}

/// Seed 6: with the orientation taken as sampled (`sensor_noise = 0` in the controller's config,
/// the default) the robot fell at 2.90 s (diverged, the cylinder rolled 0.17 m by the IMU's pitch
/// bias; 3.31 s since the vendored rapier's contact rows changed rounding); with the fusion alone
/// at 2.93 s; with the bias state it holds 20 s (max tilt 0.063 rad, 0.038 before).
#[test]
fn default_sensor_noise_is_tolerated_where_the_raw_orientation_fell() {
    let config = FullBodyConfig {
        sensor_noise: 1.0,
        ..FullBodyConfig::default()
    };
    let t = survival(Feet::Geta, 6, 3.5, config);
    assert_eq!(t, 3.5, "fell at {t} s");
}

/// The same seed with the estimator assuming noise-free sensors, so the test above can fail.
#[test]
#[ignore = "6 s of simulation; shows the fall the estimator removes"]
fn the_raw_orientation_falls_on_the_same_seed() {
    let t = survival(Feet::Geta, 6, 3.5, FullBodyConfig::default());
    assert!(t < 3.5, "held {t} s");
}

/// Flat feet, seed 20: without the roll-bias low pass (`roll_bias_time` = 1e9 s) the episode's
/// roll bias walks the frontal loop's COP out until the world diverges at 3.89 s (3.41 s before
/// the vendored rapier's contact rows changed rounding); with it the robot holds (8 s measured).
/// (Seeds 3 and 22, which fell at 3.12 s and 2.95 s before the flat roll-rate fix and the frontal
/// COP weight, hold either way now.)
#[test]
fn flat_feet_hold_where_the_roll_bias_walked_the_frontal_cop_out() {
    let config = FullBodyConfig {
        sensor_noise: 1.0,
        ..FullBodyConfig::default()
    };
    let seconds = 4.5;
    let t = survival(Feet::Flat, 20, seconds, config.clone());
    assert_eq!(t, seconds, "fell at {t} s");
    let without = FullBodyConfig {
        roll_bias_time: 1e9,
        ..config
    };
    let t = survival(Feet::Flat, 20, seconds, without);
    assert!(t < seconds, "held {t} s without the roll low pass");
}

/// Flat feet, noise-free sensors, no push: the estimate's cylinder roll rate against the world's
/// over 0.5-2.5 s. The soles' pitch rate, which also carries the sole rocking on the cylinder, missed
/// it by 0.065 rad/s RMS here; the sagittal loop's observer rate misses it by ~0.003.
#[test]
fn flat_cylinder_roll_rate_is_the_loops_not_the_rocking_soles() {
    let (mut err2, mut n) = (0.0, 0.0);
    let mut info = Vec::new();
    let t = episode(
        Feet::Flat,
        7,
        2.5,
        0.0,
        FullBodyConfig::default(),
        |step, c, env| {
            let spec = env.spec();
            info.resize(spec.info_keys.len(), 0.0);
            env.info(&mut info);
            let speed = spec.info_keys.iter().position(|k| *k == "cylinder_speed");
            if step as f64 * spec.dt > 0.5 {
                err2 += (c.estimate(0).cylinder.omega - info[speed.unwrap()]).powi(2);
                n += 1.0;
            }
        },
    );
    assert_eq!(t, 2.5, "fell at {t} s");
    let rms = (err2 / n).sqrt();
    assert!(rms < 0.01, "roll rate error {rms} rad/s RMS");
}
