//! The SOCP tracker as a policy for `geta/MocapTrack-v0` (torque control, `observe="state"`): it
//! builds the env's own robot and retargeted reference from the env's kwargs, reads the robot
//! state and the reference time from each observation row, and returns the scaled joint torques.
//!
//! The observation omits the root's x and y (the env is translation invariant for learning); the
//! first future reference frame holds the reference root relative to the robot's, so the robot's
//! x, y are q_ref(t + future_dt)[0..2] minus those entries.

use env_core::env::{ConfigValue, Configure, Env, EnvError};
use env_core::envs::{Control, MocapTrack, MocapTrackConfig, TrackObserve};
use env_core::mocap::Reference as Clip;
use env_core::model::humanoid::FEET_LINKS;
use env_core::model::Robot;

use super::{ContactError, FallGuard, Reference, Tracker, TrackerConfig};

/// A bad env, bad observation or a failed step.
#[derive(Clone, Debug, PartialEq)]
pub enum TrackerPolicyError {
    Env(EnvError),
    Tracker(ContactError),
}

impl std::fmt::Display for TrackerPolicyError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TrackerPolicyError::Env(e) => e.fmt(f),
            TrackerPolicyError::Tracker(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for TrackerPolicyError {}

impl From<EnvError> for TrackerPolicyError {
    fn from(e: EnvError) -> Self {
        TrackerPolicyError::Env(e)
    }
}

impl From<ContactError> for TrackerPolicyError {
    fn from(e: ContactError) -> Self {
        TrackerPolicyError::Tracker(e)
    }
}

/// One tracker per env of a batch, all on the env's robot and reference.
pub struct TrackerPolicy {
    robot: Robot,
    clip: Clip,
    limits: Vec<f64>,
    future_dt: f64,
    obs_dim: usize,
    trackers: Vec<Tracker>,
    q: Vec<f64>,
    v: Vec<f64>,
    q_ref: Vec<f64>,
    v_ref: Vec<f64>,
    a_ref: Vec<f64>,
    tau: Vec<f64>,
}

impl TrackerPolicy {
    /// The policy for `num_envs` envs built from `kwargs` (the env's own, so the clip, robot and
    /// retargeting are the env's).
    pub fn for_env(
        kwargs: &[(String, ConfigValue)],
        num_envs: usize,
        config: TrackerConfig,
    ) -> Result<Self, TrackerPolicyError> {
        if num_envs == 0 {
            return Err(EnvError::config("num_envs", "must be >= 1, got 0").into());
        }
        let env_config = MocapTrackConfig::from_kwargs(kwargs)?;
        if env_config.control != Control::Torque {
            return Err(EnvError::config(
                "control",
                "SOCPTracker drives joint torques: the env needs control=\"torque\"",
            )
            .into());
        }
        if env_config.observe != TrackObserve::State {
            return Err(EnvError::config(
                "observe",
                "SOCPTracker reads the robot state: the env needs observe=\"state\"",
            )
            .into());
        }
        if env_config.future_frames == 0 {
            return Err(EnvError::config(
                "future_frames",
                "SOCPTracker needs future_frames >= 1 (its first frame locates the root in x, y)",
            )
            .into());
        }
        let env = MocapTrack::new(env_config.clone())?;
        Self::new(&env, num_envs, config)
    }

    /// The policy for envs like `env`.
    pub fn new(
        env: &MocapTrack,
        num_envs: usize,
        config: TrackerConfig,
    ) -> Result<Self, TrackerPolicyError> {
        let robot = env.robot().clone();
        let tracker = Tracker::new(&robot, &FEET_LINKS, config)?;
        let (nq, nv, nj) = (robot.nq, robot.nv, robot.joints.len());
        Ok(TrackerPolicy {
            clip: env.reference().clone(),
            limits: env.ground().humanoid.torque_limits().to_vec(),
            future_dt: env.config().future_dt,
            obs_dim: env.spec().obs_dim(),
            trackers: vec![tracker; num_envs],
            q: vec![0.0; nq],
            v: vec![0.0; nv],
            q_ref: vec![0.0; nq],
            v_ref: vec![0.0; nv],
            a_ref: vec![0.0; nv],
            tau: vec![0.0; nj],
            robot,
        })
    }

    pub fn num_envs(&self) -> usize {
        self.trackers.len()
    }

    pub fn action_dim(&self) -> usize {
        self.tau.len()
    }

    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// Fall prevention (§4.6.4) for every env's tracker; see [`Tracker::set_fall_guard`].
    pub fn set_fall_guard(&mut self, guard: Option<FallGuard>) -> Result<(), ContactError> {
        for t in &mut self.trackers {
            t.set_fall_guard(guard.clone())?;
        }
        Ok(())
    }

    /// The first frame of the env's reference: a standing pose for the in-place clips, the
    /// safe reference of their fall guard.
    pub fn first_frame(&self) -> &[f64] {
        self.clip.frame(0).0
    }

    /// The tracker of env `i` (its last step's report).
    pub fn tracker(&self, i: usize) -> &Tracker {
        &self.trackers[i]
    }

    /// Torques for the robot state (q, v) at reference time `t`, from env `i`'s tracker.
    pub fn torques(
        &mut self,
        i: usize,
        q: &[f64],
        v: &[f64],
        t: f64,
        tau: &mut [f64],
    ) -> Result<(), ContactError> {
        self.clip
            .sample_into(t, &mut self.q_ref, &mut self.v_ref, &mut self.a_ref);
        let reference = Reference {
            q: &self.q_ref,
            v: &self.v_ref,
            a: &self.a_ref,
            contacts: self.clip.contacts(t),
        };
        self.trackers[i].step(q, v, &reference, tau)
    }

    /// One action row (scaled torques, clipped to [-1, 1]) per observation row.
    pub fn act(&mut self, obs: &[f32], actions: &mut [f32]) -> Result<(), TrackerPolicyError> {
        let (n, nj) = (self.trackers.len(), self.tau.len());
        let (nq, nv) = (self.robot.nq, self.robot.nv);
        if obs.len() != n * self.obs_dim || actions.len() != n * nj {
            return Err(EnvError::config(
                "observation",
                format!(
                    "expected {n} rows of {} values (and {n} x {nj} actions), got {} values",
                    self.obs_dim,
                    obs.len()
                ),
            )
            .into());
        }
        let duration = self.clip.duration();
        for i in 0..n {
            let row = &obs[i * self.obs_dim..(i + 1) * self.obs_dim];
            let (state, rest) = row.split_at(nq - 2 + nv);
            let t = f64::from(rest[0]) * duration;
            let future = &rest[1..1 + nq];
            self.clip.sample_into(
                t + self.future_dt,
                &mut self.q_ref,
                &mut self.v_ref,
                &mut self.a_ref,
            );
            for k in 0..2 {
                self.q[k] = self.q_ref[k] - f64::from(future[k]);
            }
            for (x, o) in self.q[2..].iter_mut().zip(&state[..nq - 2]) {
                *x = f64::from(*o);
            }
            for (x, o) in self.v.iter_mut().zip(&state[nq - 2..]) {
                *x = f64::from(*o);
            }
            self.robot.normalize(&mut self.q);
            let (q, v) = (std::mem::take(&mut self.q), std::mem::take(&mut self.v));
            let mut tau = std::mem::take(&mut self.tau);
            let result = self.torques(i, &q, &v, t, &mut tau);
            (self.q, self.v) = (q, v);
            for ((a, t), l) in actions[i * nj..(i + 1) * nj]
                .iter_mut()
                .zip(&tau)
                .zip(&self.limits)
            {
                *a = (t / l).clamp(-1.0, 1.0) as f32;
            }
            self.tau = tau;
            result?;
        }
        Ok(())
    }
}
