//! `FullBodyBalance` on geta/CylinderBalance-v0 (geta feet; GD_KW="feet=flat" for flat), seed by seed: how each episode ends
//! (time, cause), its max tilt and cylinder travel, the cylinder's mean |roll rate| per 5 s and
//! when it was last >= 0.01 rad/s. The same loop as evals/eval_full_body_push.py's `run`, without
//! Python, for bisecting falls (issue 4). Settings by environment variable:
//! GD_SEEDS=a..b GD_SECS=20 GD_FORCE=40 GD_CONTROL=torque GD_THREADS=2, env kwargs
//! GD_KW="mass_scale=1.1,sensor_noise=1", controller config GD_CFG="geta_torque_r=1e-3";
//! GD_TRACE=seed (or -2 for all) prints a trace every 50 ms and per-second statistics of the roll
//! rate (its std, and the rate from the centre's travel over 0.1 s); GD_VT=t prints the fastest
//! joint every step after t.
//!
//!     cargo run --release -p baselines --example geta_torque_seeds
use baselines::balance::full_body::{Control, FullBodyBalance, FullBodyConfig, ObserveMode};
use env_core::env::{ConfigValue, Env};
use env_core::envs::CylinderBalance;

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
    let mut acc = [(0.0, 0usize); 4];
    let mut hist: Vec<(f64, f64, f64, f64)> = vec![];
    for step in 0..n {
        env.observe(&mut obs32);
        for (d, s) in obs.iter_mut().zip(&obs32) {
            *d = f64::from(*s);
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
                "s{seed} t {t:.2} tilt {:.3} pz {:.3} cx {:.3} rate {:+.4} | θ0 {:+.4} θ2 {:+.4} | cop {:+.3} des {:+.3} | N {:.0} l{} r{} | est ω {:+.4}",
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
