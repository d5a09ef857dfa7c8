//! One clip tracked from its first frame to its end (or a fall) on `geta/MocapTrack-v0`, with
//! what the evaluation reports: the env's tracking errors, and per foot the optimized contact
//! wrench (step 1's w*) against the simulated one (rapier's floor contact impulses), both as
//! [force; moment about the ankle] in world axes.

use env_core::env::Configure as _;
use env_core::env::{ConfigValue, Env};
use env_core::envs::{MocapTrack, MocapTrackConfig, TrackStart};
use env_core::model::humanoid::FEET_LINKS;

use super::policy::{TrackerPolicy, TrackerPolicyError};
use super::TrackerConfig;

/// A recorded run; the per-step arrays have one entry per env step.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TrackingRun {
    /// Reference time of each step (s).
    pub time: Vec<f64>,
    /// RMS joint-angle error (rad), root position error (m) and root orientation error (rad).
    pub joint_error: Vec<f64>,
    pub root_error: Vec<f64>,
    pub root_angle: Vec<f64>,
    /// Per step, left then right foot, 6 values each.
    pub optimized: Vec<[f64; 12]>,
    pub simulated: Vec<[f64; 12]>,
    /// Whether the reference had each foot in contact.
    pub planted: Vec<[bool; 2]>,
    /// The episode terminated (fall or pose error) before the clip ended.
    pub fell: bool,
    pub clip_duration: f64,
    /// m g of the robot (N).
    pub weight: f64,
}

/// Tracks the clip of env kwargs `kwargs` (start forced to the beginning) with the tracker.
pub fn track_clip(
    kwargs: &[(String, ConfigValue)],
    config: TrackerConfig,
) -> Result<TrackingRun, TrackerPolicyError> {
    let mut env_config = MocapTrackConfig::from_kwargs(kwargs)?;
    env_config.start = TrackStart::Beginning;
    let mut env = MocapTrack::new(env_config)?;
    let mut policy = TrackerPolicy::new(&env, 1, config)?;
    let feet = FEET_LINKS.map(|n| env.robot().link_index(n).expect("the humanoid has feet"));
    let mut run = TrackingRun {
        clip_duration: env.reference().duration(),
        weight: env.robot().total_mass() * 9.81,
        ..TrackingRun::default()
    };
    env.reset(Some(0))?;
    let mut obs = vec![0.0f32; env.spec().obs_dim()];
    let mut action = vec![0.0f32; policy.action_dim()];
    let mut action64 = vec![0.0; policy.action_dim()];
    loop {
        env.observe(&mut obs);
        let t = env.reference_time();
        policy.act(&obs, &mut action)?;
        for (a, b) in action64.iter_mut().zip(&action) {
            *a = f64::from(*b);
        }
        let out = env.step(&action64)?;
        let report = policy.tracker(0).last();
        let (mut opt, mut sim) = ([0.0; 12], [0.0; 12]);
        for (i, &link) in feet.iter().enumerate() {
            let w = report.link_wrench(i);
            opt[6 * i..6 * i + 6].copy_from_slice(w.as_slice());
            let s = env.ground().floor_wrench(link);
            sim[6 * i..6 * i + 6].copy_from_slice(&[
                s.force.x, s.force.y, s.force.z, s.torque.x, s.torque.y, s.torque.z,
            ]);
        }
        let contacts = env.reference().contacts(t);
        let e = env.errors();
        run.time.push(t);
        run.joint_error
            .push((e.pose_sq / env.robot().joints.len() as f64).sqrt());
        run.root_error.push(e.root_position);
        run.root_angle.push(e.root_angle);
        run.optimized.push(opt);
        run.simulated.push(sim);
        run.planted.push([
            contacts[0] != env_core::mocap::ContactState::None,
            contacts[1] != env_core::mocap::ContactState::None,
        ]);
        if out.terminated || out.truncated {
            run.fell = out.terminated;
            break;
        }
    }
    Ok(run)
}

impl TrackingRun {
    fn rms(x: &[f64]) -> f64 {
        (x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64).sqrt()
    }

    pub fn joint_rms(&self) -> f64 {
        Self::rms(&self.joint_error)
    }

    pub fn root_rms(&self) -> f64 {
        Self::rms(&self.root_error)
    }

    /// RMS over the steps of optimized − simulated wrench component `c` (0..6) of foot `f`,
    /// as a fraction of body weight (forces in N / (m g), moments in N m / (m g · 1 m)).
    pub fn wrench_rms(&self, f: usize, c: usize) -> f64 {
        let d: Vec<f64> = self
            .optimized
            .iter()
            .zip(&self.simulated)
            .map(|(o, s)| o[6 * f + c] - s[6 * f + c])
            .collect();
        Self::rms(&d) / self.weight
    }
}
