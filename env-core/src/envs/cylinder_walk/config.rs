//! Configuration of `geta/CylinderWalk-v0`: the walk's own kwargs and the `CylinderBalance-v0` ones
//! that make sense for a walk (world, robot, control, sensors, fall limits).

use super::super::cylinder_balance::{Control, CylinderBalanceConfig};
use crate::env::{require_non_negative, require_positive, ConfigValue, Configure, EnvError};
use crate::model::humanoid::Feet;

/// What the walk is asked to do: a cylinder roll per completed step, or a mean rolling speed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Command {
    /// rad per step (the dissertation's static gait: α = 0.1, spec §6).
    RollPerStep(f64),
    /// rad/s, forward positive.
    Speed(f64),
}

impl Command {
    /// The commanded roll per step, if that is the command.
    pub fn roll_per_step(&self) -> Option<f64> {
        match *self {
            Command::RollPerStep(a) => Some(a),
            Command::Speed(_) => None,
        }
    }
}

/// The kwargs of `CylinderBalance-v0` this env passes through: `KEYS` after the two commands, up to
/// the walk's own foot-off rule and reward weights.
const BALANCE_KEYS: &[&str] = <CylinderWalkConfig as Configure>::KEYS
    .split_at(2)
    .1
    .split_at(22)
    .0;

#[derive(Clone, Debug, PartialEq)]
pub struct CylinderWalkConfig {
    /// World, robot, control and fall limits; its foot-off rule and rewards are not used (the walk
    /// judges the feet itself, see [`super::CylinderWalk`]).
    pub balance: CylinderBalanceConfig,
    pub command: Command,
    /// Time both feet may be off the cylinder at once (s).
    pub foot_off_time: f64,
    /// A foot counts as lifted once it has been off the cylinder this long (s); its next landing
    /// completes a step once it holds (`min_stance_time`, `min_stance_force`).
    pub min_swing_time: f64,
    pub healthy_reward: f64,
    /// Roll-per-step command: the bonus at each completed step; speed command: the weight of the
    /// squared speed error.
    pub tracking_weight: f64,
    pub upright_weight: f64,
    pub feet_weight: f64,
    pub effort_weight: f64,
    /// A landing is a foot placement (a step) once the foot has stayed on the cylinder this long
    /// (s) and then carries at least `min_stance_force` (N): the static walk's swing foot taps the
    /// cylinder for a few ms while it hangs low in its lift, which is no step. 0.1 s is the static
    /// gait's touchdown settle time; 100 N is ~15% of the robot's weight.
    pub min_stance_time: f64,
    pub min_stance_force: f64,
    /// Set by the `roll_per_step` / `speed` kwargs (exactly one), checked in `validate`.
    given: [bool; 2],
}

impl Default for CylinderWalkConfig {
    fn default() -> Self {
        let balance = CylinderBalanceConfig {
            // The combination that balances best (97/100 through a 40 N push, README).
            feet: Feet::Geta,
            control: Control::Position,
            push: crate::envs::PushConfig {
                force: 0.0,
                ..Default::default()
            },
            // Ten steps of 0.1 rad roll the cylinder 0.25 m; the walk may go on for much longer.
            max_cylinder_travel: 20.0,
            ..CylinderBalanceConfig::default()
        };
        CylinderWalkConfig {
            balance,
            command: Command::RollPerStep(0.1),
            foot_off_time: 0.05,
            min_swing_time: 0.05,
            healthy_reward: 1.0,
            tracking_weight: 100.0,
            upright_weight: 1.0,
            feet_weight: 0.5,
            effort_weight: 1e-3,
            min_stance_time: 0.1,
            min_stance_force: 100.0,
            given: [false; 2],
        }
    }
}

impl Configure for CylinderWalkConfig {
    const KEYS: &'static [&'static str] = &[
        "roll_per_step",
        "speed",
        "feet",
        "cylinder_radius",
        "cylinder_mass",
        "friction",
        "push_force",
        "push_duration",
        "push_time",
        "push_time_low",
        "push_time_high",
        "push_direction",
        "sensor_noise",
        "mass_scale",
        "control",
        "frame_skip",
        "substeps",
        "contact_frequency",
        "contact_damping_ratio",
        "observe",
        "reset_noise_scale",
        "fall_angle",
        "fall_height",
        "max_cylinder_travel",
        "foot_off_time",
        "min_swing_time",
        "healthy_reward",
        "tracking_weight",
        "upright_weight",
        "feet_weight",
        "effort_weight",
        "min_stance_time",
        "min_stance_force",
    ];

    fn set(&mut self, key: &str, value: &ConfigValue) -> Result<(), EnvError> {
        if BALANCE_KEYS.contains(&key) {
            return self.balance.set(key, value);
        }
        match key {
            "roll_per_step" => {
                self.command = Command::RollPerStep(value.as_f64(key)?);
                self.given[0] = true;
            }
            "speed" => {
                self.command = Command::Speed(value.as_f64(key)?);
                self.given[1] = true;
            }
            "foot_off_time" => self.foot_off_time = value.as_f64(key)?,
            "min_swing_time" => self.min_swing_time = value.as_f64(key)?,
            "healthy_reward" => self.healthy_reward = value.as_f64(key)?,
            "tracking_weight" => self.tracking_weight = value.as_f64(key)?,
            "upright_weight" => self.upright_weight = value.as_f64(key)?,
            "feet_weight" => self.feet_weight = value.as_f64(key)?,
            "effort_weight" => self.effort_weight = value.as_f64(key)?,
            "min_stance_time" => self.min_stance_time = value.as_f64(key)?,
            "min_stance_force" => self.min_stance_force = value.as_f64(key)?,
            _ => return Err(Self::unknown(key)),
        }
        Ok(())
    }

    fn validate(&self) -> Result<(), EnvError> {
        if self.given == [true, true] {
            return Err(EnvError::config(
                "speed",
                "pass exactly one of roll_per_step (rad per step) and speed (rad/s), not both",
            ));
        }
        match self.command {
            Command::RollPerStep(a) => {
                if !(a.is_finite() && a > 0.0 && a <= 0.5) {
                    return Err(EnvError::config(
                        "roll_per_step",
                        format!("must be in (0, 0.5] rad (the feet must stay on top), got {a}"),
                    ));
                }
            }
            Command::Speed(v) => {
                if !(v.is_finite() && v > 0.0 && v <= 2.0) {
                    return Err(EnvError::config(
                        "speed",
                        format!("must be in (0, 2] rad/s (forward), got {v}"),
                    ));
                }
            }
        }
        self.balance.validate()?;
        require_non_negative("foot_off_time", self.foot_off_time)?;
        require_positive("min_swing_time", self.min_swing_time)?;
        require_non_negative("min_stance_time", self.min_stance_time)?;
        require_non_negative("min_stance_force", self.min_stance_force)?;
        for (name, v) in [
            ("healthy_reward", self.healthy_reward),
            ("tracking_weight", self.tracking_weight),
            ("upright_weight", self.upright_weight),
            ("feet_weight", self.feet_weight),
            ("effort_weight", self.effort_weight),
        ] {
            require_non_negative(name, v)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_passed_through_kwargs_are_exactly_the_balance_envs_among_the_walks() {
        let walk_own = [
            "roll_per_step",
            "speed",
            "foot_off_time",
            "min_swing_time",
            "min_stance_time",
            "min_stance_force",
        ];
        for key in <CylinderWalkConfig as Configure>::KEYS {
            let balance = <CylinderBalanceConfig as Configure>::KEYS.contains(key)
                && !walk_own.contains(key)
                && !key.ends_with("_reward")
                && !key.ends_with("_weight");
            assert_eq!(BALANCE_KEYS.contains(key), balance, "{key}");
        }
    }
}
