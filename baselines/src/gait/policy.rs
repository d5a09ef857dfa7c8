//! `CyclicGaitPolicy`: the optimized gait plus maintenance, acting on `CyclicGait-v0`.
//!
//! The env runs the LQR loop itself, so between landings the policy's residual is zero. When the
//! observation's phase is 1 (the swing foot lands at the next step), it plans the landing with
//! [`Maintenance`] on the nominal model and sends the swing velocity as its offset from the plan's
//! (clamped to the env's `max_swing_rate`).
//!
//! **Deviation: roll feedback** (`roll_feedback`, on by default). (3.38) asks the nominal model to
//! roll θ̇0^d T over every step. Under a model error each step's plant roll misses the planned one by
//! nearly the same amount, which biases the mean speed (−3.2 % at θ̇0^d = 0.2 rad/s with m2 = 70 kg,
//! I2 = 15 kg m²; −3.4 % at 0.4 rad/s with m2 = 80 kg, I2 = 20 kg m²; evals/reports/cyclic_gait.md). With the feedback the next step is
//! planned to roll θ̇0^d T − e, where e is the step just walked's measured roll (θ0_sf − θ0_s0) minus
//! the roll it was planned to make (the nominal flow's prediction from x_s0 for an episode's first
//! step). A constant miss is then cancelled from the second step on; |e| is capped at
//! [`MAX_ROLL_CORRECTION`] of θ̇0^d T so that a plant that cannot follow does not wind it up.

use super::plan::{design_plan, gait_config};
use super::{GaitError, Maintenance};
use env_core::envs::{CyclicGaitConfig, GaitPlan};
use env_core::sim::models::impact::FlatState;
use nalgebra::Vector3;

/// Observation layout of `CyclicGait-v0`: [x (8), x_s0 (8), phase].
pub const OBS_DIM: usize = 17;
pub const ACTION_DIM: usize = 5;

/// Largest roll correction, as a fraction of θ̇0^d T.
pub const MAX_ROLL_CORRECTION: f64 = 0.5;

pub struct CyclicGaitPolicy {
    maintenance: Maintenance,
    plan: GaitPlan,
    max_swing_rate: f64,
    steps_per_period: usize,
    num_envs: usize,
    roll_feedback: bool,
    /// Per env, the roll its current step was planned to make (None before its first landing).
    planned_roll: Vec<Option<f64>>,
    /// Landings where maintenance found no plan and the nominal swing was kept.
    pub fallbacks: usize,
}

impl CyclicGaitPolicy {
    pub fn new(
        env: &CyclicGaitConfig,
        num_envs: usize,
        k_p: f64,
        k_s: f64,
        roll_feedback: bool,
    ) -> Result<Self, GaitError> {
        if num_envs == 0 {
            return Err(env_core::env::EnvError::config("num_envs", "must be >= 1, got 0").into());
        }
        let plan = design_plan(env)?;
        let maintenance = Maintenance::new(&gait_config(env), &plan.initial_state, k_p, k_s)?;
        Ok(CyclicGaitPolicy {
            maintenance,
            plan,
            max_swing_rate: env.max_swing_rate,
            steps_per_period: env.steps_per_period(),
            num_envs,
            roll_feedback,
            planned_roll: vec![None; num_envs],
            fallbacks: 0,
        })
    }

    pub fn num_envs(&self) -> usize {
        self.num_envs
    }

    pub fn plan(&self) -> &GaitPlan {
        &self.plan
    }

    pub fn maintenance(&self) -> &Maintenance {
        &self.maintenance
    }

    /// The action for env `env` at the state `x`, the state `x_s0` at the start of its gait step, and
    /// the phase (0 at an episode's start).
    pub fn act_state(
        &mut self,
        env: usize,
        x: &FlatState,
        x_s0: &FlatState,
        phase: f64,
    ) -> [f64; ACTION_DIM] {
        let mut out = [0.0; ACTION_DIM];
        if phase <= 0.0 {
            self.planned_roll[env] = None;
        }
        let pending = phase >= 1.0 - 0.5 / self.steps_per_period as f64;
        if pending {
            let nominal = self.maintenance.step_roll();
            let roll = if self.roll_feedback {
                let planned =
                    self.planned_roll[env].unwrap_or_else(|| self.maintenance.nominal_roll(x_s0));
                let cap = MAX_ROLL_CORRECTION * nominal.abs();
                nominal - ((x[0] - x_s0[0]) - planned).clamp(-cap, cap)
            } else {
                nominal
            };
            match self.maintenance.plan(x, x_s0, roll) {
                Ok(step) => {
                    self.planned_roll[env] = Some(roll);
                    let offset: Vector3<f64> = (step.swing - self.plan.swing) / self.max_swing_rate;
                    for k in 0..3 {
                        out[2 + k] = offset[k].clamp(-1.0, 1.0);
                    }
                }
                Err(_) => {
                    self.planned_roll[env] = None;
                    self.fallbacks += 1;
                }
            }
        }
        out
    }

    /// One action row per env from its observation row.
    pub fn act(&mut self, obs: &[f32], actions: &mut [f32]) -> Result<(), GaitError> {
        let n = self.num_envs;
        for (name, len, per) in [
            ("obs", obs.len(), OBS_DIM),
            ("actions", actions.len(), ACTION_DIM),
        ] {
            if len != n * per {
                return Err(env_core::env::EnvError::config(
                    name,
                    format!("must have {n} × {per} values, got {len}"),
                )
                .into());
            }
        }
        for i in 0..n {
            let row = &obs[i * OBS_DIM..(i + 1) * OBS_DIM];
            let x = FlatState::from_fn(|k, _| f64::from(row[k]));
            let x_s0 = FlatState::from_fn(|k, _| f64::from(row[8 + k]));
            let a = self.act_state(i, &x, &x_s0, f64::from(row[16]));
            for (o, v) in actions[i * ACTION_DIM..(i + 1) * ACTION_DIM]
                .iter_mut()
                .zip(a)
            {
                *o = v as f32;
            }
        }
        Ok(())
    }
}
