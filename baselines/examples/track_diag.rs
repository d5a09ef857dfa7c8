//! Per-step diagnosis of the SOCP tracker on one shipped clip of `geta/MocapTrack-v0` (issue 5):
//! RMS joint error, root position and angle errors, the reference's and the simulation's foot
//! contacts, optimized vs simulated normal force per foot (/ m g), step 1's residual (/ m g), the
//! number of saturated joints and the fall guard's weight; or, with `ref`, the retargeted
//! reference itself (contact states, sole corner heights, the fastest joint, |v|, |a|); or, with
//! `cop HALF`, the centre of pressure the reference demands against its support.
//!
//! ```text
//! cargo run --release -p baselines --example track_diag -- CLIP [EVERY|ref|cop HALF] [--guard]
//! ```

use baselines::tracking::evaluate::{GUARD_RELEASE, GUARD_RISE, GUARD_T_HI, GUARD_T_LO};
use baselines::tracking::policy::TrackerPolicy;
use baselines::tracking::{FallGuard, TrackerConfig};
use env_core::dynamics::{
    center_of_mass, centroidal_momentum_matrix, forward_kinematics, link_pose, Data,
};
use env_core::env::{ConfigValue, Configure, Env};
use env_core::envs::{MocapTrack, MocapTrackConfig, TrackStart};
use env_core::mocap::Reference;
use env_core::model::humanoid::FEET_LINKS;
use env_core::model::Robot;
use nalgebra::{DVector, Vector2, Vector3};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let clip = args.get(1).cloned().unwrap_or_else(|| "cmu_05_12".into());
    let mode = args.get(2).cloned().unwrap_or_else(|| "25".into());
    let guard = args.iter().any(|a| a == "--guard");
    let mut config = MocapTrackConfig::from_kwargs(&[("clip".into(), ConfigValue::Str(clip))])?;
    config.start = TrackStart::Beginning;
    let mut env = MocapTrack::new(config)?;
    let mut policy = TrackerPolicy::new(&env, 1, TrackerConfig::default())?;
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
        let half = args.get(3).map_or(Ok(5), |h| h.parse())?;
        return reference_cop(&robot, &r, &feet, half);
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

/// The centre of pressure the reference itself demands, from its centroidal momentum rate
/// (`f = ḣ_lin + m g e_z`, `k̇` about the COM, central differences over ±`half` frames): the COP
/// `p = c − (k̇_y + c_z f_x, −k̇_x + c_z f_y) / f_z`, and its signed distance to the support polygon
/// of the sole corners within 5 mm of the floor (positive outside), printed every 25 frames with
/// a summary: where a clip asks the robot for a wrench no contact can give.
fn reference_cop(
    robot: &Robot,
    r: &Reference,
    feet: &[usize; 2],
    half: usize,
) -> Result<(), Box<dyn std::error::Error>> {
    let mut data = Data::new(robot);
    let m = robot.total_mass();
    let n = r.num_frames();
    let dt = r.frame_time();
    let mut h = Vec::with_capacity(n);
    let mut com = Vec::with_capacity(n);
    for k in 0..n {
        let (q, v, _) = r.frame(k);
        let a_g = centroidal_momentum_matrix(robot, &mut data, q).clone();
        h.push(a_g * DVector::from_column_slice(v));
        com.push(center_of_mass(robot, &mut data, q));
    }
    let (mut worst, mut outside, mut com_outside) = (f64::NEG_INFINITY, 0usize, 0usize);
    println!("     t  COP x, y (m)    COM x, y (m)    COP, COM distance (m)  f_z / m g");
    for k in 1..n - 1 {
        let (lo, hi) = (k.saturating_sub(half.max(1)), (k + half.max(1)).min(n - 1));
        let hd = (&h[hi] - &h[lo]) / ((hi - lo) as f64 * dt);
        let f = Vector3::new(hd[0], hd[1], hd[2] + m * 9.81);
        let c = com[k];
        let cop = Vector2::new(
            c.x - (hd[4] + c.z * f.x) / f.z,
            c.y + (hd[3] - c.z * f.y) / f.z,
        );
        forward_kinematics(robot, &mut data, r.frame(k).0);
        let mut support = Vec::new();
        for &foot in feet {
            let pose = link_pose(robot, &data, foot);
            for p in robot.sole(foot).expect("box soles").corners {
                let w = pose.act_point(&p);
                if w.z < 0.005 {
                    support.push(Vector2::new(w.x, w.y));
                }
            }
        }
        let d = signed_distance(&support, cop);
        let d_com = signed_distance(&support, c.xy());
        worst = worst.max(d);
        outside += usize::from(d > 0.0);
        com_outside += usize::from(d_com > 0.0);
        if k % 25 == 0 {
            println!(
                "{:6.3} {:+.3} {:+.3}    {:+.3} {:+.3}    {d:+.3} {d_com:+.3}   {:.2}",
                k as f64 * dt,
                cop.x,
                cop.y,
                c.x,
                c.y,
                f.z / (m * 9.81)
            );
        }
    }
    println!(
        "frames {n}: the COP outside the support in {outside} (worst {worst:+.3} m), the COM in {com_outside}"
    );
    Ok(())
}

/// Signed distance of `p` to the convex hull of `pts` (positive outside; +inf with no support).
fn signed_distance(pts: &[Vector2<f64>], p: Vector2<f64>) -> f64 {
    if pts.is_empty() {
        return f64::INFINITY;
    }
    let mut s: Vec<Vector2<f64>> = pts.to_vec();
    s.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    let cross = |o: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>| (a - o).perp(&(b - o));
    let mut hull: Vec<Vector2<f64>> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &Vector2<f64>>> = if pass == 0 {
            Box::new(s.iter())
        } else {
            Box::new(s.iter().rev())
        };
        for q in iter {
            while hull.len() >= start + 2
                && cross(&hull[hull.len() - 2], &hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(*q);
        }
        hull.pop();
    }
    let seg = |a: &Vector2<f64>, b: &Vector2<f64>| {
        let ab = b - a;
        let t = if ab.norm_squared() > 0.0 {
            ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (a + ab * t - p).norm()
    };
    let nh = hull.len();
    let dist = (0..nh)
        .map(|i| seg(&hull[i], &hull[(i + 1) % nh]))
        .fold(f64::INFINITY, f64::min);
    let inside = nh >= 3 && (0..nh).all(|i| cross(&hull[i], &hull[(i + 1) % nh], &p) >= 0.0);
    if inside {
        -dist
    } else {
        dist
    }
}
