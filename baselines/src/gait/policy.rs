//! `CyclicGaitPolicy`: the optimized gait plus maintenance, acting on `CyclicGait-v0`.
//!
//! The env runs the LQR loop itself, so between landings the policy's residual is zero. When the
//! observation's phase is 1 (the swing foot lands at the next step), it plans the landing with
//! [`Maintenance`] on the nominal model and sends the swing velocity as its offset from the plan's
//! (clamped to the env's `max_swing_rate`).

use super::plan::{design_plan, gait_config};
use super::{GaitError, Maintenance};
use env_core::envs::{CyclicGaitConfig, GaitPlan};
use env_core::sim::models::impact::FlatState;
use nalgebra::Vector3;

/// Observation layout of `CyclicGait-v0`: [x (8), x_s0 (8), phase].
pub const OBS_DIM: usize = 17;
pub const ACTION_DIM: usize = 5;

pub struct CyclicGaitPolicy {
    maintenance: Maintenance,
    plan: GaitPlan,
    max_swing_rate: f64,
    steps_per_period: usize,
    num_envs: usize,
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
        let maintenance = Maintenance::new(
            &gait_config(env),
            &plan.initial_state,
            k_p,
            k_s,
            roll_feedback,
        )?;
        Ok(CyclicGaitPolicy {
            maintenance,
            plan,
            max_swing_rate: env.max_swing_rate,
            steps_per_period: env.steps_per_period(),
            num_envs,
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

    /// The action for the state `x`, the state `x_s0` at the start of its gait step, and the phase.
    pub fn act_state(&mut self, x: &FlatState, x_s0: &FlatState, phase: f64) -> [f64; ACTION_DIM] {
        let mut out = [0.0; ACTION_DIM];
        let pending = phase >= 1.0 - 0.5 / self.steps_per_period as f64;
        if pending {
            match self.maintenance.plan(x, x_s0) {
                Ok(step) => {
                    let offset: Vector3<f64> = (step.swing - self.plan.swing) / self.max_swing_rate;
                    for k in 0..3 {
                        out[2 + k] = offset[k].clamp(-1.0, 1.0);
                    }
                }
                Err(_) => self.fallbacks += 1,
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
            let a = self.act_state(&x, &x_s0, f64::from(row[16]));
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
