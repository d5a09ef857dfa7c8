//! `FullBodyBalance` on geta/CylinderBalance-v0 (geta feet; GD_KW="feet=flat" for flat), seed by seed: how each episode ends
//! (time, cause), its max tilt and cylinder travel, the cylinder's mean |roll rate| per 5 s and
//! when it was last >= 0.01 rad/s. The same loop as evals/eval_full_body_push.py's `run`, without
//! Python, for bisecting falls (issue 4). Settings by environment variable:
//! GD_SEEDS=a..b GD_SECS=20 GD_FORCE=40 GD_CONTROL=torque GD_THREADS=2, env kwargs
//! GD_KW="mass_scale=1.1,sensor_noise=1", controller config GD_CFG="geta_torque_r=1e-3";
//! GD_TRACE=seed (or -2 for all) prints a trace every 50 ms and per-second statistics of the roll
//! rate (its std, and the rate from the centre's travel over 0.1 s); GD_VT=t prints the fastest
//! joint every step after t, and each foot's measured and planned (mapping) normal force and
//! roll moment over it (its lateral COP offset from the ankle);
//! GD_NOISE_ONLY="orientation,gyro,accel,angle,rate,force,moment" (with the env noise-free) adds
//! `SensorNoise::typical()` times GD_NOISE_SCALE (default 1) on the listed channels only, the env's noise model applied to the float32 row, to find which channel
//! the controller does not tolerate (GD_NOISE_PART=std or bias: only that part); GD_ORIENT_BIAS="x,y,z"
//! adds a fixed orientation error (rad, pelvis frame).
//!
//!     cargo run --release -p baselines --example geta_torque_seeds
use baselines::balance::full_body::{Control, FullBodyBalance, FullBodyConfig, ObserveMode};
use env_core::env::{ConfigValue, Env};
use env_core::envs::CylinderBalance;
use env_core::rng::Rng;
use env_core::sensors::{Channel, NoiseSpec, SensorNoise};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

fn var(k: &str, d: &str) -> String {
    std::env::var(k).unwrap_or_else(|_| d.to_string())
}

fn kwargs() -> Vec<(String, ConfigValue)> {
    let mut kw: Vec<(String, ConfigValue)> = vec![
        ("feet".into(), ConfigValue::Str("geta".into())),
        (
            "control".into(),
            ConfigValue::Str(var("GD_CONTROL", "torque")),
        ),
        (
            "push_force".into(),
            ConfigValue::Float(var("GD_FORCE", "40").parse().unwrap()),
        ),
    ];
    for p in var("GD_KW", "").split(',').filter(|s| !s.is_empty()) {
        let (k, v) = p.split_once('=').unwrap();
        let val = match v.parse::<f64>() {
            Ok(x) => ConfigValue::Float(x),
            Err(_) => ConfigValue::Str(v.into()),
        };
        kw.push((k.into(), val));
    }
    kw
}

fn config() -> FullBodyConfig {
    let mut c = FullBodyConfig::default();
    for p in var("GD_CFG", "").split(',').filter(|s| !s.is_empty()) {
        let (k, v) = p.split_once('=').unwrap();
        c.set(k, v.parse().unwrap()).unwrap();
    }
    c
}

/// The env's sensor noise on a subset of channels (GD_NOISE_ONLY), applied to an observation row.
struct ChannelNoise {
    rng: Rng,
    orientation: Channel<3>,
    gyro: Channel<3>,
    accel: Channel<3>,
    angle: Vec<Channel<1>>,
    rate: Vec<Channel<1>>,
    force: [Channel<3>; 2],
    moment: [Channel<3>; 2],
    /// A fixed orientation error (GD_ORIENT_BIAS="x,y,z" in rad, pelvis frame).
    orientation_bias: Vector3<f64>,
}

impl ChannelNoise {
    fn new(seed: u64, nj: usize) -> Option<Self> {
        let only = var("GD_NOISE_ONLY", "");
        let fixed = var("GD_ORIENT_BIAS", "0,0,0");
        let b: Vec<f64> = fixed.split(',').map(|x| x.parse().unwrap()).collect();
        let orientation_bias = Vector3::new(b[0], b[1], b[2]);
        if only.is_empty() && orientation_bias == Vector3::zeros() {
            return None;
        }
        let scale: f64 = var("GD_NOISE_SCALE", "1").parse().unwrap();
        let t = SensorNoise::typical().scaled(scale);
        let part = var("GD_NOISE_PART", "both");
        let pick = |name: &str, spec: NoiseSpec| {
            if only.split(',').any(|c| c == name) {
                NoiseSpec {
                    std: if part == "bias" { 0.0 } else { spec.std },
                    bias: if part == "std" { 0.0 } else { spec.bias },
                }
            } else {
                NoiseSpec::NONE
            }
        };
        let mut n = ChannelNoise {
            rng: Rng::new(seed ^ 0x5EED_0F5E),
            orientation: Channel::new(pick("orientation", t.orientation)),
            gyro: Channel::new(pick("gyro", t.angular_velocity)),
            accel: Channel::new(pick("accel", t.specific_force)),
            angle: vec![Channel::new(pick("angle", t.joint_angle)); nj],
            rate: vec![Channel::new(pick("rate", t.joint_rate)); nj],
            force: [Channel::new(pick("force", t.force)); 2],
            moment: [Channel::new(pick("moment", t.moment)); 2],
            orientation_bias,
        };
        let rng = &mut n.rng;
        for c in [&mut n.orientation, &mut n.gyro, &mut n.accel]
            .into_iter()
            .chain(n.force.iter_mut())
            .chain(n.moment.iter_mut())
        {
            c.reset(rng);
        }
        for c in n.angle.iter_mut().chain(n.rate.iter_mut()) {
            c.reset(rng);
        }
        Some(n)
    }

    /// Corrupts one sensor row (the layout of `SensorReadings::write`).
    fn apply(&mut self, row: &mut [f64]) {
        let nj = self.angle.len();
        let rng = &mut self.rng;
        let mut d = [0.0; 3];
        self.orientation.corrupt(&mut d, rng);
        let q = UnitQuaternion::from_quaternion(Quaternion::new(row[3], row[0], row[1], row[2]))
            * UnitQuaternion::from_scaled_axis(Vector3::from(d) + self.orientation_bias);
        row[..4].copy_from_slice(&[q.i, q.j, q.k, q.w]);
        let mut three = |c: &Channel<3>, at: usize, rng: &mut Rng| {
            let mut v = [row[at], row[at + 1], row[at + 2]];
            c.corrupt(&mut v, rng);
            row[at..at + 3].copy_from_slice(&v);
        };
        three(&self.gyro, 4, rng);
        three(&self.accel, 7, rng);
        let ft = 10 + 2 * nj;
        for side in 0..2 {
            three(&self.force[side], ft + 6 * side, rng);
            three(&self.moment[side], ft + 6 * side + 3, rng);
        }
        for j in 0..nj {
            for (c, at) in [(&self.angle[j], 10 + j), (&self.rate[j], 10 + nj + j)] {
                let mut v = [row[at]];
                c.corrupt(&mut v, rng);
                row[at] = v[0];
            }
        }
    }
}

struct Out {
    seed: u64,
    survived: bool,
    t_end: f64,
    reason: String,
    max_tilt: f64,
    push_t: f64,
    last_fast: f64,
    mean_rate: [f64; 4],
    max_x: f64,
    lines: Vec<String>,
}

fn run(seed: u64, secs: f64, trace: bool) -> Out {
    let kw = kwargs();
    let mut env = CylinderBalance::from_kwargs(&kw).unwrap();
    let control = if var("GD_CONTROL", "torque") == "torque" {
        Control::Torque
    } else {
        Control::Position
    };
    let observe = match env.config().observe {
        env_core::envs::CylinderObserve::Sensors => ObserveMode::Sensors,
        _ => ObserveMode::Privileged,
    };
    let feet = env.config().feet;
    let mut c =
        FullBodyBalance::for_env(feet, 0.254, 157.0, control, observe, 1, config()).unwrap();
    env.reset(Some(seed)).unwrap();
    let (od, nj, dt) = (env.spec().obs_dim(), env.spec().action_dim, env.spec().dt);
    let keys = env.spec().info_keys.clone();
    let key = |k: &str| keys.iter().position(|x| *x == k).unwrap();
    let (mut obs32, mut obs, mut a) = (vec![0f32; od], vec![0.0; od], vec![0.0; nj]);
    let mut info = vec![0.0; keys.len()];
    let n = (secs / dt).round() as usize;
    let mut o = Out {
        seed,
        survived: true,
        t_end: secs,
        reason: String::new(),
        max_tilt: 0.0,
        push_t: env.push_start(),
        last_fast: 0.0,
        mean_rate: [0.0; 4],
        max_x: 0.0,
        lines: vec![],
    };
    let mut channel_noise = ChannelNoise::new(seed, nj);
    let mut acc = [(0.0, 0usize); 4];
    let mut hist: Vec<(f64, f64, f64, f64)> = vec![];
    for step in 0..n {
        env.observe(&mut obs32);
        for (d, s) in obs.iter_mut().zip(&obs32) {
            *d = f64::from(*s);
        }
        if let Some(n) = channel_noise.as_mut() {
            n.apply(&mut obs);
        }
        c.act(&obs, &[step == 0], &mut a).unwrap();
        let out = env.step(&a).unwrap();
        env.info(&mut info);
        let t = info[key("time")];
        let rate = info[key("cylinder_speed")];
        o.max_tilt = o.max_tilt.max(info[key("tilt")]);
        o.max_x = o.max_x.max(info[key("cylinder_x")].abs());
        if rate.abs() >= 0.01 {
            o.last_fast = t;
        }
        let w = ((t - 0.001) / 5.0) as usize;
        if w < 4 {
            acc[w].0 += rate.abs();
            acc[w].1 += 1;
        }
        if trace {
            let cx = info[key("cylinder_x")];
            hist.push((t, rate, cx, info[key("normal_force")]));
        }
        if trace && step % 25 == 0 {
            let e = c.estimate(0);
            o.lines.push(format!(
                "s{seed} t {t:.2} tilt {:.3} pz {:.3} cx {:.3} rate {:+.4} | θ0 {:+.4} θ2 {:+.4} | cop {:+.3} des {:+.3} | N {:.0} l{} r{} | est ω {:+.4} | bias p {:+.4} r {:+.4}",
                info[key("tilt")],
                info[key("pelvis_height")],
                info[key("cylinder_x")],
                rate,
                e.config.theta0,
                e.config.theta2,
                e.cop.x,
                c.desired_cop(0).x,
                info[key("normal_force")],
                info[key("left_contact")],
                info[key("right_contact")],
                e.cylinder.omega,
                e.pitch_bias(),
                e.roll_bias(),
            ));
        }
        if trace || t > var("GD_VT", "1e9").parse::<f64>().unwrap() {
            let (_, v) = env.robot_state();
            let (mut k, mut m) = (0, 0.0);
            for (i, x) in v.iter().enumerate() {
                if x.abs() > m {
                    m = x.abs();
                    k = i;
                }
            }
            if k >= 6 && t > var("GD_VT", "1e9").parse::<f64>().unwrap() {
                let (q, _) = env.robot_state();
                let jt = &env.robot().joints[k - 6];
                let e = c.estimate(0);
                let nj = env.robot().joints.len();
                let sol = c.mapping().solution();
                let mut ws = String::new();
                for side in 0..2 {
                    let w = &e.wrenches[side];
                    let p = &sol[nj + 6 * side..nj + 6 * side + 6];
                    ws += &format!(
                        " | {} Fz {:.0} mx/Fz {:+.3} plan Fz {:.0} mx/Fz {:+.3}",
                        ["L", "R"][side],
                        w.force.z,
                        w.moment.x / w.force.z.max(1.0),
                        p[2],
                        p[3] / p[2].max(1.0)
                    );
                }
                ws += &format!(" | copy {:+.3} des {:+.3}", e.cop.y, c.desired_cop(0).y);
                let fx = c.loops(0).1.applied_estimate();
                let mid = 0.5 * (e.plane_points[0].y + e.plane_points[1].y);
                ws += &format!(
                    " | frontal x̂ {:+.4} {:+.4} {:+.4} {:+.4} comy {:+.4} mid {:+.4}",
                    fx[0], fx[1], fx[2], fx[3], e.com.y, mid
                );
                o.lines.push(ws);
                o.lines.push(format!(
                    "  t {t:.3} max|v| dof {k} {} q {:.4} lim {:.3} {:.3} v {:+.2} action {:+.3} tilt {:.3}",
                    jt.name, q[k + 1], jt.limits.lower, jt.limits.upper,
                    v[k],
                    a[k - 6],
                    info[key("tilt")]
                ));
            }
        }
        if out.terminated || out.truncated {
            o.t_end = t;
            o.survived = false;
            o.reason = if info[key("diverged")] > 0.0 {
                "diverged".into()
            } else if info[key("tilt")] > 0.8 {
                "tilt".into()
            } else if info[key("left_contact")] == 0.0 || info[key("right_contact")] == 0.0 {
                format!(
                    "foot_off l{} r{}",
                    info[key("left_contact")],
                    info[key("right_contact")]
                )
            } else if info[key("cylinder_x")].abs() > 1.5 {
                "travel".into()
            } else {
                "height".into()
            };
            if out.truncated && info[key("diverged")] == 0.0 {
                o.survived = true;
            }
            break;
        }
    }
    // Chatter: per 1 s window, the raw rate's std, the rate from the centre's travel over 0.1 s.
    for win in hist.chunks(500) {
        let n = win.len() as f64;
        let m = win.iter().map(|h| h.1).sum::<f64>() / n;
        let sd = (win.iter().map(|h| (h.1 - m).powi(2)).sum::<f64>() / n).sqrt();
        let mx = win.iter().map(|h| h.1.abs()).fold(0.0, f64::max);
        let smooth: Vec<f64> = win
            .windows(51)
            .step_by(10)
            .map(|w| (w[50].2 - w[0].2) / (0.254 * (w[50].0 - w[0].0)))
            .collect();
        let smx = smooth.iter().map(|x| x.abs()).fold(0.0, f64::max);
        let nm = win.iter().map(|h| h.3).sum::<f64>() / n;
        let nsd = (win.iter().map(|h| (h.3 - nm).powi(2)).sum::<f64>() / n).sqrt();
        o.lines.push(format!(
            "win t {:.1}: rate mean {m:+.4} sd {sd:.4} max|.| {mx:.4} | from travel over 0.1 s max|.| {smx:.4} | N {nm:.0} sd {nsd:.0}",
            win[0].0
        ));
    }
    for w in 0..4 {
        o.mean_rate[w] = acc[w].0 / acc[w].1.max(1) as f64;
    }
    eprintln!(
        "seed {seed} done: survived {} at {:.2} s",
        o.survived, o.t_end
    );
    o
}

fn main() {
    let seeds = var("GD_SEEDS", "0..20");
    let (a, b) = seeds.split_once("..").unwrap();
    let (a, b): (u64, u64) = (a.parse().unwrap(), b.parse().unwrap());
    let secs: f64 = var("GD_SECS", "20").parse().unwrap();
    let trace: i64 = var("GD_TRACE", "-1").parse().unwrap();
    let threads: u64 = var("GD_THREADS", "2").parse().unwrap();
    let all: Vec<u64> = (a..b).collect();
    let t0 = std::time::Instant::now();
    let mut outs: Vec<Out> = std::thread::scope(|s| {
        let hs: Vec<_> = (0..threads)
            .map(|k| {
                let mine: Vec<u64> = all
                    .iter()
                    .copied()
                    .filter(|x| (x - a) % threads == k)
                    .collect();
                s.spawn(move || {
                    mine.into_iter()
                        .map(|sd| run(sd, secs, trace == -2 || sd as i64 == trace))
                        .collect::<Vec<_>>()
                })
            })
            .flat_map(|h| vec![h])
            .collect();
        hs.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    outs.sort_by_key(|o| o.seed);
    let mut ok = 0;
    let mut settled = 0;
    for o in &outs {
        for l in &o.lines {
            println!("{l}");
        }
        ok += o.survived as usize;
        let s = o.survived && o.last_fast - o.push_t <= 10.0;
        settled += s as usize;
        println!(
            "seed {:3} {} t_end {:6.2} {:12} push {:.2} tilt {:.3} max|x| {:.3} last_fast {:5.2} rate/5s {:.4} {:.4} {:.4} {:.4}",
            o.seed,
            if o.survived { "OK  " } else { "FALL" },
            o.t_end,
            o.reason,
            o.push_t,
            o.max_tilt,
            o.max_x,
            o.last_fast,
            o.mean_rate[0],
            o.mean_rate[1],
            o.mean_rate[2],
            o.mean_rate[3]
        );
    }
    println!(
        "survived {ok}/{} settled {settled}/{} wall {:.0} s",
        outs.len(),
        outs.len(),
        t0.elapsed().as_secs_f64()
    );
}
