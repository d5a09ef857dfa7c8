//! The balance reward shared by the simplified-model envs: alive, upright, cylinder at rest, effort.

use crate::env::{require_non_negative, ConfigValue, EnvError};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RewardWeights {
    pub healthy_reward: f64,
    pub upright_weight: f64,
    pub rest_weight: f64,
    pub effort_weight: f64,
}

impl Default for RewardWeights {
    fn default() -> Self {
        RewardWeights {
            healthy_reward: 1.0,
            upright_weight: 1.0,
            rest_weight: 0.1,
            effort_weight: 1e-3,
        }
    }
}

/// One step's reward terms; the reward is their sum.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RewardTerms {
    pub alive: f64,
    pub upright: f64,
    pub rest: f64,
    pub effort: f64,
}

impl RewardTerms {
    pub fn total(&self) -> f64 {
        self.alive + self.upright + self.rest + self.effort
    }
}

impl RewardWeights {
    pub fn set(&mut self, key: &str, value: &ConfigValue) -> Result<bool, EnvError> {
        let field = match key {
            "healthy_reward" => &mut self.healthy_reward,
            "upright_weight" => &mut self.upright_weight,
            "rest_weight" => &mut self.rest_weight,
            "effort_weight" => &mut self.effort_weight,
            _ => return Ok(false),
        };
        *field = value.as_f64(key)?;
        Ok(true)
    }

    pub fn validate(&self) -> Result<(), EnvError> {
        require_non_negative("healthy_reward", self.healthy_reward)?;
        require_non_negative("upright_weight", self.upright_weight)?;
        require_non_negative("rest_weight", self.rest_weight)?;
        require_non_negative("effort_weight", self.effort_weight)
    }

    /// Terms for a body tilt `lean` (rad), a cylinder (or base) rate `rate` and the scaled action.
    pub fn terms(&self, lean: f64, rate: f64, action: &[f64]) -> RewardTerms {
        RewardTerms {
            alive: self.healthy_reward,
            upright: -self.upright_weight * lean * lean,
            rest: -self.rest_weight * rate * rate,
            effort: -self.effort_weight * action.iter().map(|a| a * a).sum::<f64>(),
        }
    }
}
