//! `FullBodyBalance` closing the loop on `geta/CylinderBalance-v0` (rapier): the simulated robot is
//! the independent reference. It must hold the robot on the free cylinder and recover from the
//! dissertation's hip pushes (20 N flat, 40 N geta, 100 ms).
//!
//! The position-mapping PID (2.30) holds geta feet through the push from the sensors alone, and
//! the torque mapping (2.21)-(2.29) does from privileged observations on the torque-control world
//! (6 solver substeps, 150 Hz contacts: with rapier's default 30 Hz the loaded front geta tooth
//! sank 19 mm in 0.15 s and the geta model read the tipping as cylinder roll). Flat feet hold the
//! 20 N push under torque control from either observation (the 100-seed figures are
//! evals/eval_full_body_push.py's).
//! Run with `GETA_DEBUG=1 cargo test -p baselines --test full_body_closed_loop -- --ignored
//! --nocapture` for a trace every 20 ms: the loop's measured configuration beside rapier's true foot
//! pitch, cylinder roll and the gaps between the left foot's tooth edges and the cylinder surface.

use baselines::balance::full_body::{Control, FullBodyBalance, FullBodyConfig, ObserveMode};
use env_core::env::{ConfigValue, Env};
use env_core::envs::CylinderBalance;
use env_core::model::humanoid::Feet;

/// Index of the cylinder's orientation quaternion (x, y, z, w) in the privileged observation.
const CYLINDER_QUAT: usize = 81;
/// The flat sole's largest roll on the cylinder the fixed loop may show: before the fix it passed
/// 0.25 rad at 0.08 s and kept rocking until the fall; after it, seed 1 rocked to 0.16 rad in the
/// first 0.15 s (the unseated start from reset noise) and settled; on the seated start it reaches
/// 0.166 rad in 3 s, through its push at 1 s.
const MAX_FLAT_SOLE_PITCH: f64 = 0.25;
/// The same in the first 0.5 s of a seated start, before any push: seed 11 rocks to 0.037 rad
/// seated, and passed 0.15 rad within 0.15 s unseated (see
/// `flat_feet_start_seated_and_hold_where_the_unloaded_start_fell`).
const MAX_SEATED_SOLE_PITCH: f64 = 0.06;

/// Runs one seeded episode of `seconds` with a push at 1 s; returns (survived, seconds run, the
/// largest |roll| of the left sole relative to the cylinder, the sole pitch minus the cylinder roll,
/// in rad).
fn run(
    feet: Feet,
    control: Control,
    observe: ObserveMode,
    push: f64,
    seconds: f64,
    seed: u64,
    config: FullBodyConfig,
) -> (bool, f64, f64) {
    run_pushed_at(
        feet,
        control,
        observe,
        push,
        Some(1.0),
        seconds,
        seed,
        config,
        &[],
    )
}

/// As [`run`], with the push at `push_time` s or, for `None`, at the env's default random time.
fn run_pushed_at(
    feet: Feet,
    control: Control,
    observe: ObserveMode,
    push: f64,
    push_time: Option<f64>,
    seconds: f64,
    seed: u64,
    config: FullBodyConfig,
    env_kwargs: &[(&str, ConfigValue)],
) -> (bool, f64, f64) {
    let (feet_name, control_name) = (
        if feet == Feet::Flat { "flat" } else { "geta" },
        if control == Control::Torque {
            "torque"
        } else {
            "position"
        },
    );
    let kwargs: Vec<(String, ConfigValue)> = vec![
        ("feet".into(), ConfigValue::Str(feet_name.into())),
        ("control".into(), ConfigValue::Str(control_name.into())),
        // The env always observes the cylinder (for the checks); the controller reads the first
        // `obs_dim` values, its own observation.
        ("observe".into(), ConfigValue::Str("privileged".into())),
        ("push_force".into(), ConfigValue::Float(push)),
    ];
    let mut kwargs = kwargs;
    if let Some(t) = push_time {
        kwargs.push(("push_time".into(), ConfigValue::Float(t)));
    }
    kwargs.extend(env_kwargs.iter().map(|(k, v)| (k.to_string(), v.clone())));
    let mut env = CylinderBalance::from_kwargs(&kwargs).unwrap();
    let mut c = FullBodyBalance::for_env(feet, 0.254, 157.0, control, observe, 1, config).unwrap();
    env.reset(Some(seed)).unwrap();
    let (od, nj, dt) = (env.spec().obs_dim(), env.spec().action_dim, env.spec().dt);
    let keys = env.spec().info_keys.clone();
    let key = |k: &str| keys.iter().position(|x| *x == k).unwrap();
    let (mut obs32, mut obs, mut a) = (vec![0f32; od], vec![0.0; od], vec![0.0; nj]);
    let mut info = vec![0.0; keys.len()];
    let debug = std::env::var("GETA_DEBUG").is_ok();
    let n = (seconds / dt).round() as usize;
    let foot = c.geometry().foot_links[0];
    let mut max_pitch: f64 = 0.0;
    for step in 0..n {
        env.observe(&mut obs32);
        for (d, s) in obs.iter_mut().zip(&obs32) {
            *d = f64::from(*s);
        }
        c.act(&obs[..c.obs_dim()], &[step == 0], &mut a).unwrap();
        let out = env.step(&a).unwrap();
        env.info(&mut info);
        let r = env.humanoid().link_pose(env.world(), foot).rotation;
        let sole_pitch =
            (-2.0 * (r.x * r.z - r.w * r.y)).atan2(1.0 - 2.0 * (r.y * r.y + r.z * r.z));
        let cylinder_roll = 2.0 * obs[CYLINDER_QUAT + 1].atan2(obs[CYLINDER_QUAT + 3]);
        max_pitch = max_pitch.max((sole_pitch - cylinder_roll).abs());
        if debug && step % 10 == 0 {
            let e = c.estimate(0);
            let g = c.geometry();
            let r = env
                .humanoid()
                .link_pose(env.world(), g.foot_links[0])
                .rotation;
            let foot_pitch =
                (-2.0 * (r.x * r.z - r.w * r.y)).atan2(1.0 - 2.0 * (r.y * r.y + r.z * r.z));
            let p = CYLINDER_QUAT - 9;
            let ap = g.ankle_pitch;
            {
                let pose = env.humanoid().link_pose(env.world(), g.foot_links[0]);
                let c = [obs[p + 6], obs[p + 8]];
                let r = pose.rotation;
                let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                    r.w, r.x, r.y, r.z,
                ));
                let t = pose.translation;
                let gap = |x: f64| {
                    let w = q * nalgebra::Vector3::new(x, 0.0, -0.105)
                        + nalgebra::Vector3::new(t.x, t.y, t.z);
                    ((w.x - c[0]).powi(2) + (w.z - c[1]).powi(2)).sqrt() - 0.254
                };
                eprintln!(
                    "   left tooth gaps (mm): back {:.2} front {:.2}",
                    1e3 * gap(-0.03),
                    1e3 * gap(0.16)
                );
            }
            eprintln!(
                "t {:.2} tilt {:.3} | loop θ0 {:.4} θ2 {:.4} | true foot pitch {foot_pitch:.4} cylinder roll \
                 {cylinder_roll:.4} | COP {:.3} desired {:.3} | ankle pitch τ {:.1} {:.1} | N {:.0}",
                info[key("time")],
                info[key("tilt")],
                e.config.theta0,
                e.config.theta2,
                e.cop.x,
                c.desired_cop(0).x,
                a[ap[0]] * g.effort[ap[0]],
                a[ap[1]] * g.effort[ap[1]],
                info[key("normal_force")],
            );
        }
        if out.terminated || out.truncated {
            let t = (step + 1) as f64 * dt;
            return (
                !out.terminated && info[key("diverged")] == 0.0,
                t,
                max_pitch,
            );
        }
    }
    (true, seconds, max_pitch)
}

fn check(feet: Feet, control: Control, observe: ObserveMode, push: f64) {
    let (survived, t, _) = run(
        feet,
        control,
        observe,
        push,
        3.0,
        1,
        FullBodyConfig::default(),
    );
    eprintln!("{feet:?} {control:?} {push} N: survived {survived}, {t:.2} s");
    assert!(
        survived,
        "{feet:?} {control:?} {push} N: fell after {t:.2} s"
    );
}

/// The flat-foot defect: the sagittal loop ran the flat model, whose 107 rad/s foot-roll mode the
/// 2 ms observer could not resolve, so θ̂1 rang undamped and (2.11)'s desired COP with it; the sole
/// rolled back 0.25 rad on the cylinder within 0.08 s and the robot fell after 0.75 s. The loop now
/// runs the flat model's I1 → 0 limit (`baselines::balance::full_body::FLAT_HINGE`).
#[test]
fn flat_feet_survive_a_20_newton_push_without_the_foot_roll_mode_in_the_loop() {
    for observe in [ObserveMode::Privileged, ObserveMode::Sensors] {
        let (survived, t, pitch) = run(
            Feet::Flat,
            Control::Torque,
            observe,
            20.0,
            3.0,
            1,
            FullBodyConfig::default(),
        );
        eprintln!("flat torque {observe:?} 20 N: survived {survived}, {t:.2} s, max sole pitch {pitch:.3} rad");
        assert!(survived, "{observe:?}: fell after {t:.2} s");
        assert!(
            pitch < MAX_FLAT_SOLE_PITCH,
            "{observe:?}: the sole rocked to {pitch:.3} rad"
        );
    }
}

#[test]
fn geta_feet_recover_from_a_40_newton_push() {
    check(Feet::Geta, Control::Torque, ObserveMode::Privileged, 40.0);
}

#[test]
fn geta_feet_recover_from_a_40_newton_push_under_position_control() {
    check(Feet::Geta, Control::Position, ObserveMode::Sensors, 40.0);
}

/// The position loop's slow mode: with the sagittal PID's K_i = 20 (tuned before the rapier root
/// frame fix, 688e9ab) the cylinder and the pelvis rock with a ~5 s period and growing amplitude;
/// on seeds 4 and 5 the robot fell after 6.7 s and 7.5 s. K_i = 40 damps it (`FullBodyConfig`).
#[test]
fn geta_feet_stay_up_8_s_under_position_control() {
    for seed in [4, 5] {
        let (survived, t, _) = run(
            Feet::Geta,
            Control::Position,
            ObserveMode::Sensors,
            40.0,
            8.0,
            seed,
            FullBodyConfig::default(),
        );
        assert!(survived, "seed {seed}: fell after {t:.2} s");
    }
}

/// Each seed's episode survives under the defaults and falls under `other` (`what` names it).
fn assert_defaults_hold_where(
    other: &FullBodyConfig,
    what: &str,
    seeds: &[u64],
    episode: impl Fn(u64, FullBodyConfig) -> (bool, f64, f64),
) {
    for &seed in seeds {
        let (survived, t, _) = episode(seed, FullBodyConfig::default());
        assert!(survived, "seed {seed}: fell after {t:.2} s");
        let (survived, t, _) = episode(seed, other.clone());
        assert!(!survived, "seed {seed}, {what}: survived {t:.2} s");
    }
}

/// Flat feet's own position PID (`FullBodyConfig::pid_sagittal_flat`): at the geta gains (R =
/// 0.64, K_p = 0.5, K_i = 40) a ~1.5 Hz sway of the body and the cylinder grew from the start and
/// every flat episode fell at 3-7 s, pushed or not; the flat gains hold through the 20 N push.
#[test]
fn flat_feet_stay_up_under_position_control_where_the_geta_gains_fell() {
    let episode = |seed, config| {
        run(
            Feet::Flat,
            Control::Position,
            ObserveMode::Sensors,
            20.0,
            8.0,
            seed,
            config,
        )
    };
    let defaults = FullBodyConfig::default();
    let geta_gains = FullBodyConfig {
        pid_sagittal_flat: defaults.pid_sagittal,
        ..defaults
    };
    assert_defaults_hold_where(&geta_gains, "geta gains", &[0, 1], episode);
}

/// The position loop's start transient (`FullBodyConfig::pid_feedforward_ramp`): the reset noise
/// put the first desired COP 2 cm off the measured one, the full feedforward turned it into ~0.03
/// rad of ankle pitch at once, and the cylinder rocking it started made seeds 33 and 42 fall
/// 2.7 s and 2.6 s in, after their 40 N push (12 and 19 at the former `cop_margin` 0.8). The
/// feedforward ramped in over 2 s holds both. Since `frontal_q_cop` = 1e4 only seed 33 still falls
/// without the ramp (3.5 s; seeds 0-79 over 5 s, 79/80).
#[test]
fn geta_position_start_transient_ramped_in_where_the_full_feedforward_fell() {
    let episode = |seed, config| {
        run_pushed_at(
            Feet::Geta,
            Control::Position,
            ObserveMode::Sensors,
            40.0,
            None,
            5.0,
            seed,
            config,
            &[],
        )
    };
    let at_once = FullBodyConfig {
        pid_feedforward_ramp: 0.0,
        ..FullBodyConfig::default()
    };
    assert_defaults_hold_where(&at_once, "no ramp", &[33], episode);
}

/// The support the COP may use (`FullBodyConfig::cop_margin`): its torque limit comes from the
/// controller's model mass, so with the simulated robot 10% heavier a margin of 0.8 withheld
/// support the push needed, and seeds 2 and 3 fell 2.9 s and 3.2 s in after their 40 N push
/// (8/20 over seeds 0-19); up to the edge (1, the default) they hold (20/20).
#[test]
fn a_heavier_robot_holds_the_geta_push_with_the_cop_up_to_the_support_edge() {
    let episode = |seed, config| {
        run_pushed_at(
            Feet::Geta,
            Control::Torque,
            ObserveMode::Sensors,
            40.0,
            None,
            4.0,
            seed,
            config,
            &[("mass_scale", ConfigValue::Float(1.1))],
        )
    };
    let tight = FullBodyConfig {
        cop_margin: 0.8,
        ..FullBodyConfig::default()
    };
    assert_defaults_hold_where(&tight, "margin 0.8", &[2, 3], episode);
}

/// The geta loop under torque control as it was first tuned: with the foundation's R = 1e-3 and
/// Q = I and the desired COP kept within 80% of the support (`cop_margin` 0.8), seed 31's 40 N
/// push at 0.92 s rolled the cylinder 0.24 m and both feet left it at 2.16 s; the defaults
/// (`FullBodyConfig::geta_torque_r`, `geta_torque_q_roll_rate`, `cop_margin` 1) hold it. At
/// `cop_margin` 1 the foundation weights hold it too (seeds 0-59 over 6 s: 60/60).
#[test]
fn geta_torque_defaults_hold_a_push_the_first_tuning_did_not() {
    let episode = |seed, config| {
        run_pushed_at(
            Feet::Geta,
            Control::Torque,
            ObserveMode::Sensors,
            40.0,
            None,
            3.0,
            seed,
            config,
            &[],
        )
    };
    let first_tuning = FullBodyConfig {
        geta_torque_r: 1e-3,
        geta_torque_q_roll_rate: 1.0,
        cop_margin: 0.8,
        ..FullBodyConfig::default()
    };
    assert_defaults_hold_where(&first_tuning, "first tuning", &[31], episode);
}

/// The unloaded start (issue 4): reset left the feet unseated and the first observation without
/// contact force, so the loop started from a COP of 0 N and the reset noise's ~16 N m ankle torque;
/// on seed 11 the sole rolled forward and back past 0.15 rad on the cylinder, the feet unloaded
/// and the robot fell 0.11 s in, 1.7 s before its push. Reset's hold phase (`settle_time`) seats the
/// robot first: seed 11 then stands, rocks its soles by less than `MAX_SEATED_SOLE_PITCH` before
/// the push and holds the 20 N push at 1.82 s. Since the flat loop reads the cylinder's roll rate
/// from its observer instead of the rocking soles, the unseated start no longer falls (it holds
/// the push too), but its sole still rocks past `MAX_SEATED_SOLE_PITCH` (0.27 rad within 0.5 s).
#[test]
fn flat_feet_start_seated_and_hold_where_the_unloaded_start_fell() {
    let episode = |seconds, kwargs: &[(&str, ConfigValue)]| {
        run_pushed_at(
            Feet::Flat,
            Control::Torque,
            ObserveMode::Sensors,
            20.0,
            None,
            seconds,
            11,
            FullBodyConfig::default(),
            kwargs,
        )
    };
    let (survived, t, pitch) = episode(0.5, &[("settle_time", ConfigValue::Float(0.0))]);
    eprintln!("unseated: survived {survived}, {t:.2} s, max sole pitch {pitch:.3} rad");
    assert!(
        pitch > MAX_SEATED_SOLE_PITCH,
        "the unseated start rocked its sole only {pitch:.3} rad"
    );
    let (_, _, start_pitch) = episode(0.5, &[]);
    let (survived, t, pitch) = episode(2.5, &[]);
    eprintln!(
        "seated: survived {survived}, {t:.2} s, max sole pitch {start_pitch:.3} rad in the \
         first 0.5 s, {pitch:.3} rad through the push"
    );
    assert!(survived, "seated: fell after {t:.2} s");
    assert!(
        start_pitch < MAX_SEATED_SOLE_PITCH,
        "seated: the sole rocked to {start_pitch:.3} rad before the push"
    );
    assert!(
        pitch < MAX_FLAT_SOLE_PITCH,
        "seated: the sole rocked to {pitch:.3} rad"
    );
}
