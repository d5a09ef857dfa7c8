//! `geta/CylinderWalk-v0`: the full-body humanoid of `CylinderBalance-v0` walking on top of the
//! free-rolling cylinder, rolling it forward step by step (dissertation §3.3, spec §7.1, issue 6).
//!
//! The world, robot, sensors, control modes and fall rules are `CylinderBalance-v0`'s (this env
//! holds one and steps it); the defaults differ where a walk needs it: geta feet and position
//! control (the combination that balances best), no push, and a cylinder free to travel 20 m.
//! What the walk adds:
//! - **feet:** a walking robot lifts one foot, so a foot off the cylinder ends the episode only
//!   when both are off for more than `foot_off_time`;
//! - **steps:** a step is a completed foot placement: a foot that has been off the cylinder for at
//!   least `min_swing_time` lands and then stays on it for `min_stance_time` while carrying at
//!   least `min_stance_force`. A swing foot that only taps the cylinder (hanging low in its lift)
//!   leaves again before that and counts nothing. `steps` counts the placements and
//!   `roll_per_step` is the cylinder roll between the last two landings (the first: since the
//!   episode start);
//! - **reward:** tracking the command (a bonus per completed step for a roll per step, or the
//!   squared rolling-speed error every env step), upright, feet on the cylinder and effort.

mod config;
#[cfg(test)]
mod tests;

pub use config::{Command, CylinderWalkConfig};

use nalgebra::Point3;

use super::cylinder_balance::CylinderBalance;
use crate::env::{validate_action, Configure, Env, EnvError, EnvSpec, Episode, StepOutcome};
use crate::model::humanoid::Feet;
use crate::model::Robot;
use crate::render::Scene;

pub const INFO_KEYS: [&str; 20] = [
    "reward_alive",
    "reward_tracking",
    "reward_upright",
    "reward_feet",
    "reward_effort",
    "steps",
    "roll_per_step",
    "cylinder_roll",
    "cylinder_speed",
    "cylinder_x",
    "pelvis_height",
    "tilt",
    "left_contact",
    "right_contact",
    "left_force",
    "right_force",
    "push_force",
    "limit_violation",
    "time",
    "diverged",
];

#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Terms {
    alive: f64,
    tracking: f64,
    upright: f64,
    feet: f64,
    effort: f64,
}

impl Terms {
    fn total(&self) -> f64 {
        self.alive + self.tracking + self.upright + self.feet + self.effort
    }
}

/// Steps counted from the feet's contacts and the cylinder roll between their landings.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct StepCounter {
    /// Time each foot has been off the cylinder (s), and on it since it landed (s).
    off_time: [f64; 2],
    on_time: [f64; 2],
    /// The cylinder roll at the landing of a foot that was lifted and has not yet held its
    /// placement (none once it holds, or while the foot has not been lifted).
    landed_at: [Option<f64>; 2],
    steps: usize,
    /// Cylinder roll (unwrapped, rad) at the last counted landing, and the last step's roll.
    roll_at_step: f64,
    last_roll: f64,
}

/// What a landing must do to count as a foot placement.
#[derive(Clone, Copy, Debug, PartialEq)]
struct StepRule {
    /// Off the cylinder at least this long before the landing (s).
    min_swing: f64,
    /// On the cylinder at least this long after it (s), carrying at least `min_force` (N) then.
    min_stance: f64,
    min_force: f64,
}

impl StepCounter {
    /// Advances by `dt` with the feet's normal forces on the cylinder (N; a foot touches when its
    /// force is > 0) at cylinder roll `roll`; true when a step was completed.
    fn update(&mut self, forces: [f64; 2], roll: f64, dt: f64, rule: &StepRule) -> bool {
        let mut completed = None;
        for f in 0..2 {
            if forces[f] > 0.0 {
                if self.off_time[f] >= rule.min_swing {
                    self.landed_at[f] = Some(roll);
                    self.on_time[f] = 0.0;
                }
                self.off_time[f] = 0.0;
                self.on_time[f] += dt;
                // Within half a tick, so that a hold of whole ticks is not lost to rounding.
                let held = self.on_time[f] >= rule.min_stance - 0.5 * dt;
                if held && forces[f] >= rule.min_force {
                    if let Some(at) = self.landed_at[f].take() {
                        completed = Some(at);
                    }
                }
            } else {
                // A tap that leaves before its placement holds is no step.
                self.landed_at[f] = None;
                self.on_time[f] = 0.0;
                self.off_time[f] += dt;
            }
        }
        if let Some(at) = completed {
            self.steps += 1;
            self.last_roll = at - self.roll_at_step;
            self.roll_at_step = at;
        }
        completed.is_some()
    }
}

pub struct CylinderWalk {
    config: CylinderWalkConfig,
    spec: EnvSpec,
    balance: CylinderBalance,
    action: Vec<f64>,
    /// Unwrapped cylinder roll about +y (rad, forward positive) and its last wrapped reading.
    roll: f64,
    wrapped: f64,
    counter: StepCounter,
    terms: Terms,
    episode: Episode,
}

impl CylinderWalk {
    pub const ID: &'static str = "geta/CylinderWalk-v0";

    pub fn from_kwargs(kwargs: &[(String, crate::env::ConfigValue)]) -> Result<Self, EnvError> {
        Self::new(CylinderWalkConfig::from_kwargs(kwargs)?)
    }

    pub fn new(config: CylinderWalkConfig) -> Result<Self, EnvError> {
        config.validate()?;
        let mut inner = config.balance.clone();
        // The walk judges the feet itself (one may be lifted).
        inner.foot_off_time = f64::MAX;
        let balance = CylinderBalance::new(inner)?;
        let spec = EnvSpec {
            id: Self::ID,
            info_keys: INFO_KEYS.to_vec(),
            ..balance.spec().clone()
        };
        let n = spec.action_dim;
        Ok(CylinderWalk {
            config,
            spec,
            balance,
            action: vec![0.0; n],
            roll: 0.0,
            wrapped: 0.0,
            counter: StepCounter::default(),
            terms: Terms::default(),
            episode: Episode::NotStarted,
        })
    }

    pub fn config(&self) -> &CylinderWalkConfig {
        &self.config
    }

    /// The balance env this walk runs on (world, robot, sensors).
    pub fn balance(&self) -> &CylinderBalance {
        &self.balance
    }

    /// The robot a controller should model (see [`CylinderBalance::robot`]).
    pub fn robot(&self) -> &Robot {
        self.balance.robot()
    }

    pub fn cylinder_radius(&self) -> f64 {
        self.config.balance.cylinder_radius
    }

    pub fn feet(&self) -> Feet {
        self.config.balance.feet
    }

    /// Completed steps and the last step's cylinder roll (rad).
    pub fn steps(&self) -> (usize, f64) {
        (self.counter.steps, self.counter.last_roll)
    }

    /// The cylinder's unwrapped roll since reset (rad, forward positive).
    pub fn cylinder_roll(&self) -> f64 {
        self.roll
    }

    /// The cylinder's roll about +y in (−π, π]: it is built with identity orientation and only
    /// turns about its axis.
    fn wrapped_roll(&self) -> f64 {
        let r = self.balance.cylinder().rotation();
        2.0 * r.y.atan2(r.w)
    }

    fn track_roll(&mut self) {
        let w = self.wrapped_roll();
        let d = w - self.wrapped;
        self.roll += d - std::f64::consts::TAU * (d / std::f64::consts::TAU).round();
        self.wrapped = w;
    }
}

impl Env for CylinderWalk {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self, seed: Option<u64>) -> Result<(), EnvError> {
        self.balance.reset(seed)?;
        self.action.fill(0.0);
        self.wrapped = self.wrapped_roll();
        self.roll = self.wrapped;
        self.counter = StepCounter {
            roll_at_step: self.roll,
            ..StepCounter::default()
        };
        self.terms = Terms::default();
        self.episode = Episode::Running;
        Ok(())
    }

    fn step(&mut self, action: &[f64]) -> Result<StepOutcome, EnvError> {
        self.episode.ensure_running()?;
        validate_action(action, &mut self.action)?;
        let outcome = self.balance.step(&self.action)?;
        if outcome.truncated {
            // The balance env truncates only a diverged simulation.
            self.episode = Episode::Diverged;
            self.terms = Terms::default();
            return Ok(outcome);
        }
        self.track_roll();
        let forces = self.balance.contact_forces();
        let contact = forces.map(|f| f > 0.0);
        let c = &self.config;
        let rule = StepRule {
            min_swing: c.min_swing_time,
            min_stance: c.min_stance_time,
            min_force: c.min_stance_force,
        };
        let completed = self.counter.update(forces, self.roll, self.spec.dt, &rule);
        let both_off = self.counter.off_time.iter().all(|&t| t > c.foot_off_time);
        let terminated = outcome.terminated || both_off;
        let rate = self.balance.cylinder().angvel().y;
        let tilt = self.balance.pelvis_tilt();
        let tracking = match c.command {
            Command::RollPerStep(alpha) if completed => {
                let e = (self.counter.last_roll - alpha) / alpha;
                c.tracking_weight * (1.0 - e * e)
            }
            Command::RollPerStep(_) => 0.0,
            Command::Speed(v) => -c.tracking_weight * (rate - v) * (rate - v),
        };
        self.terms = Terms {
            alive: c.healthy_reward,
            tracking,
            upright: -c.upright_weight * tilt * tilt,
            feet: if contact.iter().any(|&x| x) {
                0.0
            } else {
                -c.feet_weight
            },
            effort: -c.effort_weight * self.action.iter().map(|a| a * a).sum::<f64>(),
        };
        if terminated {
            self.episode = Episode::Terminated;
        }
        Ok(StepOutcome {
            reward: self.terms.total(),
            terminated,
            truncated: false,
        })
    }

    fn observe(&self, out: &mut [f32]) {
        self.balance.observe(out);
    }

    fn info(&self, out: &mut [f64]) {
        let c = self.balance.cylinder();
        let forces = self.balance.contact_forces();
        let (q, _) = self.balance.robot_state();
        let flag = |b: bool| f64::from(u8::from(b));
        let values = [
            self.terms.alive,
            self.terms.tracking,
            self.terms.upright,
            self.terms.feet,
            self.terms.effort,
            self.counter.steps as f64,
            self.counter.last_roll,
            self.roll,
            c.angvel().y,
            c.translation().x,
            q[2],
            self.balance.pelvis_tilt(),
            flag(forces[0] > 0.0),
            flag(forces[1] > 0.0),
            forces[0],
            forces[1],
            self.balance.push_now(),
            self.balance
                .humanoid()
                .limit_violation(&q[crate::model::BASE_NQ..]),
            self.balance.time(),
            flag(self.episode == Episode::Diverged),
        ];
        out.copy_from_slice(&values);
    }

    fn draw(&self, scene: &mut Scene) -> Point3<f64> {
        self.balance.draw(scene)
    }
}
