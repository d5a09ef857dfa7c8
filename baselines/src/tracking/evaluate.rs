//! One clip tracked from its first frame to its end (or a fall) on `geta/MocapTrack-v0`, with
//! what the evaluation reports: the env's tracking errors, and per foot the optimized contact
//! wrench (step 1's w*) against the simulated one (rapier's floor contact impulses), both as
//! [force; moment about the ankle] in world axes.

use env_core::env::Configure as _;
use env_core::env::{ConfigValue, Env};
use env_core::envs::{MocapTrack, MocapTrackConfig, TrackStart};
use env_core::model::humanoid::FEET_LINKS;

use super::policy::{TrackerPolicy, TrackerPolicyError};
use super::{ContactError, FallGuard, TrackerConfig};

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
    /// The fall guard's blend weight w (0: the clip's reference, 1: the safe pose).
    pub guard_weight: Vec<f64>,
    /// The episode terminated (fall or pose error) before the clip ended.
    pub fell: bool,
    pub clip_duration: f64,
    /// m g of the robot (N).
    pub weight: f64,
}

/// The fall guard of [`track_clip`] (§4.6.4, spec §8.5): full blend below t_b = 0.3 s, none
/// above 3 s, reached in at least 0.1 s and released over 5 s (a quick release let the weight
/// chatter; these held CMU 02_05 up 5-9 s instead of 1.7 s in a sweep of a few settings).
pub const GUARD_T_LO: f64 = 0.3;
pub const GUARD_T_HI: f64 = 3.0;
pub const GUARD_RISE: f64 = 0.1;
pub const GUARD_RELEASE: f64 = 5.0;

/// The fall guard above for `policy`, toward its clip's first frame, on envs of `frame_skip`
/// physics steps of 2 ms per env step (one control step each).
pub fn clip_fall_guard(
    policy: &TrackerPolicy,
    frame_skip: usize,
) -> Result<FallGuard, ContactError> {
    let control_dt = 0.002 * frame_skip as f64;
    FallGuard::new(policy.first_frame().to_vec(), GUARD_T_LO, GUARD_T_HI)?.with_rates(
        GUARD_RISE,
        GUARD_RELEASE,
        control_dt,
    )
}

/// Tracks the clip of env kwargs `kwargs` (start forced to the beginning) with the tracker;
/// with `fall_guard`, blended toward the clip's first frame (a standing pose for the in-place
/// clips) when the centre of mass heads out of the support polygon.
pub fn track_clip(
    kwargs: &[(String, ConfigValue)],
    config: TrackerConfig,
    fall_guard: bool,
) -> Result<TrackingRun, TrackerPolicyError> {
    let mut env_config = MocapTrackConfig::from_kwargs(kwargs)?;
    env_config.start = TrackStart::Beginning;
    let mut env = MocapTrack::new(env_config)?;
    let mut policy = TrackerPolicy::new(&env, 1, config)?;
    if fall_guard {
        let guard = clip_fall_guard(&policy, env.config().frame_skip)?;
        policy.set_fall_guard(Some(guard))?;
    }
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
        run.guard_weight.push(report.guard_weight());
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
