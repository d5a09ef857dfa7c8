//! Trace of `FullBodyBalance` on `geta/CylinderBalance-v0` (issue 4, flat feet): the measured
//! configuration and the sagittal loop's estimate x̂ = [θ0, θ2, l] (for flat feet θ2 is θ1 + θ2, see
//! `baselines::balance::full_body::FLAT_HINGE`) beside rapier's true left-sole pitch, cylinder roll
//! and sole roll on the cylinder (θ1 = contact offset / r0), the gap under the contact line, the COP
//! and desired COP along the sole, the LQR's τ and the applied ankle-pitch torques.
//!
//! ```text
//! cargo run --release -p baselines --example flat_diag -- [SECONDS] [SEED] [PUSH_N] [EVERY] \
//!     [flat|geta] [torque|position] [privileged|sensors] [config_key=value ...]
//! ```
//! The push starts at 1 s, or at `PUSH_TIME` (s, or `random`) from the environment.

use baselines::balance::full_body::{Control, FullBodyBalance, FullBodyConfig, ObserveMode};
use env_core::env::{ConfigValue, Env};
use env_core::envs::CylinderBalance;
use env_core::model::humanoid::Feet;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let arg = |i: usize, d: &str| args.get(i).cloned().unwrap_or_else(|| d.into());
    let seconds: f64 = arg(1, "1.0").parse()?;
    let seed: u64 = arg(2, "1").parse()?;
    let push: f64 = arg(3, "20").parse()?;
    let every: usize = arg(4, "10").parse()?;
    let feet_name = arg(5, "flat");
    let control_name = arg(6, "torque");
    let observe_name = arg(7, "privileged");
    let feet = if feet_name == "flat" {
        Feet::Flat
    } else {
        Feet::Geta
    };
    let control = Control::parse(&control_name)?;
    let observe = ObserveMode::parse(&observe_name)?;
    let mut config = FullBodyConfig::default();
    for kv in args.iter().skip(8) {
        let (k, v) = kv.split_once('=').ok_or("config as key=value")?;
        config.set(k, v.parse()?)?;
    }
    let kwargs: Vec<(String, ConfigValue)> = vec![
        ("feet".into(), ConfigValue::Str(feet_name)),
        ("control".into(), ConfigValue::Str(control_name)),
        ("observe".into(), ConfigValue::Str("privileged".into())),
        ("push_force".into(), ConfigValue::Float(push)),
        (
            "push_time".into(),
            match std::env::var("PUSH_TIME") {
                Ok(v) if v == "random" => ConfigValue::Str(v),
                Ok(v) => ConfigValue::Float(v.parse()?),
                Err(_) => ConfigValue::Float(1.0),
            },
        ),
    ];
    let mut env = CylinderBalance::from_kwargs(&kwargs)?;
    let mut c = FullBodyBalance::for_env(feet, 0.254, 157.0, control, observe, 1, config)?;
    env.reset(Some(seed))?;
    let (od, nj, dt) = (env.spec().obs_dim(), env.spec().action_dim, env.spec().dt);
    let keys = env.spec().info_keys.clone();
    let key = |k: &str| keys.iter().position(|x| *x == k).unwrap();
    let sensor_dim = c.obs_dim();
    let (mut obs32, mut obs, mut a) = (vec![0f32; od], vec![0.0; od], vec![0.0; nj]);
    let mut info = vec![0.0; keys.len()];
    let n = (seconds / dt).round() as usize;
    let g = c.geometry().clone();
    println!("sagittal model {:?}", c.models().sagittal);
    let h = -g.plane_point.z;
    let r0 = env.cylinder_radius();
    let mut max_pitch: f64 = 0.0;
    for step in 0..n {
        env.observe(&mut obs32);
        for (d, s) in obs.iter_mut().zip(&obs32) {
            *d = f64::from(*s);
        }
        c.act(&obs[..sensor_dim], &[step == 0], &mut a)?;
        let out = env.step(&a)?;
        env.info(&mut info);
        {
            let r = env
                .humanoid()
                .link_pose(env.world(), g.foot_links[0])
                .rotation;
            let q = UnitQuaternion::from_quaternion(Quaternion::new(r.w, r.x, r.y, r.z));
            let x = q * Vector3::x();
            max_pitch = max_pitch.max((-x.z).atan2(x.x).abs());
        }
        if step % every == 0 || out.terminated {
            let e = c.estimate(0);
            let p = 72;
            let centre = Vector3::new(obs[p + 6], obs[p + 7], obs[p + 8]);
            let roll = 2.0 * obs[p + 10].atan2(obs[p + 12]);
            let pose = env.humanoid().link_pose(env.world(), g.foot_links[0]);
            let r = pose.rotation;
            let q = UnitQuaternion::from_quaternion(Quaternion::new(r.w, r.x, r.y, r.z));
            let t = Vector3::new(pose.translation.x, pose.translation.y, pose.translation.z);
            let x = q * Vector3::x();
            let pitch = (-x.z).atan2(x.x);
            // True contact line: the sole point nearest the axis, as an offset from the model ankle.
            let cf = q.inverse() * (centre - t);
            let gap = (cf.z + h).abs() - r0;
            let d_true = cf.x;
            let (s, _) = c.loops(0);
            let xh = s.applied_estimate();
            let u = s.last_input();
            let ap = g.ankle_pitch;
            let tp = e.plane.tangent();
            let cop_s = (e.cop - e.plane.p0).dot(&tp);
            let des_s = (c.desired_cop(0) - e.plane.p0).dot(&tp);
            println!(
                "t {:.3} tilt {:.3} | true pitch {pitch:.4} roll {roll:.4} θ1 {:.4} gap {:.1}mm | meas θ0 {:.4} θ1 {:.4} θ2 {:.4} | x̂ θ0 {:.4} θ1 {:.4} θ2 {:.4} | d true {:.3} cop {:.3} des {:.3} | τ_lqr {:.1} τ_ank {:.1} {:.1} | N {:.0}",
                info[key("time")],
                info[key("tilt")],
                d_true / r0,
                gap * 1e3,
                e.config.theta0,
                e.config.theta1,
                e.config.theta2,
                xh[0],
                xh[1],
                xh[2],
                d_true,
                cop_s,
                des_s,
                u[0],
                a[ap[0]] * g.effort[ap[0]],
                a[ap[1]] * g.effort[ap[1]],
                info[key("normal_force")],
            );
        }
        if out.terminated || out.truncated {
            println!(
                "END t {:.3} terminated {} max foot pitch {max_pitch:.4}",
                (step + 1) as f64 * dt,
                out.terminated
            );
            return Ok(());
        }
    }
    println!("END survived {seconds} max foot pitch {max_pitch:.4}");
    Ok(())
}
