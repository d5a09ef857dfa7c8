//! Per-step diagnosis of the SOCP tracker on one shipped clip of `geta/MocapTrack-v0` (issue 5):
//! RMS joint error, root position and angle errors, the reference's and the simulation's foot
//! contacts, optimized vs simulated normal force per foot (/ m g), step 1's residual (/ m g), the
//! number of saturated joints and the fall guard's weight; or, with `ref`, the retargeted
//! reference itself (contact states, sole corner heights, the fastest joint, |v|, |a|); or, with
//! `cop`, the centre of pressure the reference demands against its support; `--raw` for the
//! reference without the balance filter. `--friction F` sets the floor friction, `--set
//! kp=100,moment_weight=0.2,...` overrides `TrackerConfig` fields, and `--wrench` adds step 1's
//! desired and achieved base wrench (/ m g) to each line. With `STOPS=1` in the environment each
//! printed step also lists (on stderr) the joints within 0.01 rad of a stop, with the reference's
//! angle; `FOOTZ=1` the lowest sole corner of each foot, simulated and in the reference.
//!
//! ```text
//! cargo run --release -p baselines --example track_diag -- CLIP [EVERY|ref|cop] [--guard] [--raw]
//!     [--friction F] [--set KEY=VALUE,...] [--wrench]
//! ```

use baselines::tracking::evaluate::{GUARD_RELEASE, GUARD_RISE, GUARD_T_HI, GUARD_T_LO};
use baselines::tracking::policy::TrackerPolicy;
use baselines::tracking::{FallGuard, TrackerConfig};
use env_core::dynamics::{forward_kinematics, link_pose, Data};
use env_core::env::{ConfigValue, Configure, Env};
use env_core::envs::{MocapTrack, MocapTrackConfig, TrackStart};
use env_core::mocap::Reference;
use env_core::model::humanoid::FEET_LINKS;
use env_core::model::{Robot, BASE_NQ};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let clip = args.get(1).cloned().unwrap_or_else(|| "cmu_05_12".into());
    let mode = args.get(2).cloned().unwrap_or_else(|| "25".into());
    let guard = args.iter().any(|a| a == "--guard");
    let mut config = MocapTrackConfig::from_kwargs(&[
        ("clip".into(), ConfigValue::Str(clip)),
        (
            "balance_reference".into(),
            ConfigValue::Bool(!args.iter().any(|a| a == "--raw")),
        ),
    ])?;
    config.start = TrackStart::Beginning;
    let value_of = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
    };
    if let Some(f) = value_of("--friction") {
        config.friction = f.parse()?;
    }
    let mut env = MocapTrack::new(config)?;
    let mut tracker = TrackerConfig::default();
    for kv in value_of("--set")
        .map_or("", |s| s.as_str())
        .split_terminator(',')
    {
        set_field(&mut tracker, kv)?;
    }
    let show_wrench = args.iter().any(|a| a == "--wrench");
    let mut policy = TrackerPolicy::new(&env, 1, tracker)?;
    if guard {
        let g = FallGuard::new(policy.first_frame().to_vec(), GUARD_T_LO, GUARD_T_HI)?.with_rates(
            GUARD_RISE,
            GUARD_RELEASE,
            0.002,
        )?;
        policy.set_fall_guard(Some(g))?;
    }
    let robot = env.robot().clone();
    let feet = FEET_LINKS.map(|n| robot.link_index(n).expect("the humanoid has feet"));
    let r = env.reference().clone();
    let nj = robot.joints.len();
    let max_abs = |x: &[f64]| x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if mode == "cop" {
        return reference_cop(&robot, &r);
    }
    if mode == "ref" {
        let mut data = Data::new(&robot);
        for k in 0..r.num_frames() {
            let (q, v, a) = r.frame(k);
            forward_kinematics(&robot, &mut data, q);
            let t = k as f64 * r.frame_time();
            let c = r.contacts(t);
            let mut line = format!("{t:6.3} {:?} {:?}", c[0], c[1]);
            for &f in &feet {
                let pose = link_pose(&robot, &data, f);
                let sole = robot.sole(f).expect("box soles");
                let z = sole.corners.map(|p| pose.act_point(&p).z);
                line += &format!(" [{:+.3} {:+.3} {:+.3} {:+.3}]", z[0], z[1], z[2], z[3]);
            }
            let fastest = (0..nj).max_by(|&i, &j| v[6 + i].abs().total_cmp(&v[6 + j].abs()));
            let name = fastest.map_or("", |j| robot.joints[j].name.as_str());
            println!(
                "{line} z {:.3} fastest {name} |v| {:.1} |a| {:.1}",
                q[2],
                max_abs(&v[6..]),
                max_abs(&a[6..])
            );
        }
        return Ok(());
    }
    let every: usize = mode.parse()?;
    let limits = env.ground().humanoid.torque_limits().to_vec();
    let mg = robot.total_mass() * 9.81;
    env.reset(Some(0))?;
    let (mut tau, mut action) = (vec![0.0; nj], vec![0.0; nj]);
    println!(
        "     t  jrms  root  rang | ref L R | sim L R | opt fz L R | sim fz L R | res  sat guard"
    );
    for step in 0usize.. {
        let t = env.reference_time();
        let (q, v) = env.robot_state();
        let (q, v) = (q.to_vec(), v.to_vec());
        policy.torques(0, &q, &v, t, &mut tau)?;
        let mut saturated = 0;
        for ((a, tj), l) in action.iter_mut().zip(&tau).zip(&limits) {
            saturated += usize::from((tj / l).abs() > 1.0);
            *a = (tj / l).clamp(-1.0, 1.0);
        }
        let out = env.step(&action)?;
        let done = out.terminated || out.truncated;
        if step % every == 0 || done {
            let report = policy.tracker(0).last();
            if std::env::var("FOOTZ").is_ok() {
                let mut d = Data::new(&robot);
                let low = |d: &mut Data, q: &[f64], f: usize| {
                    forward_kinematics(&robot, d, q);
                    let p = link_pose(&robot, d, f);
                    robot
                        .sole(f)
                        .unwrap()
                        .corners
                        .iter()
                        .map(|c| p.act_point(c).z)
                        .fold(f64::INFINITY, f64::min)
                };
                let (qr, _, _) = env.reference().sample(t);
                eprintln!(
                    "Z {t:.3} sim L {:.4} R {:.4} ref L {:.4} R {:.4}",
                    low(&mut d, &q, feet[0]),
                    low(&mut d, &q, feet[1]),
                    low(&mut d, &qr, feet[0]),
                    low(&mut d, &qr, feet[1])
                );
            }
            if std::env::var("STOPS").is_ok() {
                let (qr, _, _) = env.reference().sample(t);
                let mut line = format!("S {t:.3}");
                for (j, joint) in robot.joints.iter().enumerate() {
                    let (lo, hi) = (joint.limits.lower, joint.limits.upper);
                    let x = q[BASE_NQ + j];
                    if x < lo + 0.01 || x > hi - 0.01 {
                        line += &format!(" {}={:+.3}(ref {:+.3})", joint.name, x, qr[BASE_NQ + j]);
                    }
                }
                eprintln!("{line}");
            }
            if show_wrench {
                let (d, a) = (report.desired_wrench() / mg, report.forces().wrench / mg);
                let row = |w: &nalgebra::Vector6<f64>| {
                    w.iter()
                        .map(|x| format!("{x:+.3}"))
                        .collect::<Vec<_>>()
                        .join(" ")
                };
                println!(
                    "{t:6.3} wrench desired [{}] achieved [{}]",
                    row(&d),
                    row(&a)
                );
            }
            let e = env.errors();
            let c = env.reference().contacts(t);
            let ground = env.ground();
            let sim = feet.map(|f| ground.floor_wrench(f).force.z / mg);
            let touch = feet.map(|f| u8::from(ground.touches_floor(f)));
            println!(
                "{t:6.3} {:.3} {:.3} {:.3} | {:?} {:?} | {} {} | {:6.3} {:6.3} | {:6.3} {:6.3} | {:.3} {:2} {:.2}",
                (e.pose_sq / nj as f64).sqrt(),
                e.root_position,
                e.root_angle,
                c[0],
                c[1],
                touch[0],
                touch[1],
                report.link_wrench(0)[2] / mg,
                report.link_wrench(1)[2] / mg,
                sim[0],
                sim[1],
                report.forces().residual / mg,
                saturated,
                report.guard_weight()
            );
        }
        if done {
            println!(
                "END t={t:.3} terminated={} truncated={}",
                out.terminated, out.truncated
            );
            break;
        }
    }
    Ok(())
}

/// Sets one `TrackerConfig` field from `key=value`.
fn set_field(c: &mut TrackerConfig, kv: &str) -> Result<(), Box<dyn std::error::Error>> {
    let (key, value) = kv
        .split_once('=')
        .ok_or_else(|| format!("--set takes key=value pairs, got {kv:?}"))?;
    let v: f64 = value.parse()?;
    let field = match key {
        "kp" => &mut c.kp,
        "kd" => &mut c.kd,
        "kp_c" => &mut c.kp_c,
        "kd_c" => &mut c.kd_c,
        "kd_face" => &mut c.kd_face,
        "stop_horizon" => &mut c.stop_horizon,
        "moment_weight" => &mut c.moment_weight,
        "mu" => &mut c.mu,
        "w_q" => &mut c.w_q,
        "torque_weight" => &mut c.torque_weight,
        "sole_margin" => &mut c.sole_margin,
        "min_link_load" => &mut c.min_link_load,
        "contact_gate" => &mut c.contact_gate,
        _ => return Err(format!("--set: no float field {key:?} in TrackerConfig").into()),
    };
    *field = v;
    Ok(())
}

/// The centre of pressure the reference demands ([`env_core::mocap::balance`]) and its signed
/// distance to the support of the sole corners within 5 mm of the floor (positive outside),
/// printed every 25 frames with a summary: where a clip asks the robot for a wrench no contact can
/// give.
fn reference_cop(robot: &Robot, r: &Reference) -> Result<(), Box<dyn std::error::Error>> {
    let demands = r.demands(robot, 0.005)?;
    let (mut worst, mut outside) = (f64::NEG_INFINITY, 0usize);
    println!("     t  COP x, y (m)    COM x, y (m)    COP distance (m)  f_z / m g");
    for (k, d) in demands.iter().enumerate() {
        worst = worst.max(d.distance);
        outside += usize::from(d.distance > 0.0);
        if k % 25 == 0 {
            let cop = d.cop.unwrap_or_default();
            println!(
                "{:6.3} {:+.3} {:+.3}    {:+.3} {:+.3}    {:+.3}   {:.2}",
                k as f64 * r.frame_time(),
                cop.x,
                cop.y,
                d.com.x,
                d.com.y,
                d.distance,
                d.normal_force
            );
        }
    }
    println!(
        "frames {}: the COP outside the support in {outside} (worst {worst:+.3} m)",
        demands.len()
    );
    Ok(())
}
