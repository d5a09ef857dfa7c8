//! `geta/FrontalBalance-v0`: the frontal cart-pendulum (spec §3), its base the COP between the feet,
//! pushed sideways at the pendulum mass.

use super::draw;
use super::planar::PlanarSim;
use super::push::PushConfig;
use super::reward::{RewardTerms, RewardWeights};
use super::sagittal_cylinder::{self, Observe};
use crate::env::{
    require_non_negative, require_positive, validate_action, ConfigValue, Configure, Env, EnvError,
    EnvSpec, Episode, StepOutcome,
};
use crate::render::{Scene, View};
use crate::rng::Rng;
use crate::sim::models::{Frontal, FrontalParams};
use nalgebra::{Point3, Vector3};

#[derive(Clone, Debug, PartialEq)]
pub struct FrontalConfig {
    pub params: FrontalParams,
    pub dt: f64,
    pub substeps: usize,
    /// Base force (N) that an action of ±1 stands for.
    pub max_force: f64,
    pub push: PushConfig,
    pub obs_noise: f64,
    /// `State`: [y, θ, ẏ, θ̇]; `Measured`: [y_COP, y_COM], what the foot sensors and kinematics give.
    pub observe: Observe,
    pub reset_noise_scale: f64,
    pub fall_angle: f64,
    /// Half-width of the support between the feet (m): the COP cannot leave it.
    pub max_cop: f64,
    pub rewards: RewardWeights,
}

impl Default for FrontalConfig {
    fn default() -> Self {
        FrontalConfig {
            params: FrontalParams::default(),
            dt: 0.002,
            substeps: 1,
            max_force: 300.0,
            push: PushConfig::default(),
            obs_noise: 0.0,
            observe: Observe::State,
            reset_noise_scale: 0.005,
            fall_angle: 0.5,
            max_cop: 0.15,
            rewards: RewardWeights::default(),
        }
    }
}

impl Configure for FrontalConfig {
    const KEYS: &'static [&'static str] = &[
        "m_b",
        "m_p",
        "I_p",
        "l0",
        "g",
        "dt",
        "substeps",
        "max_force",
        "push_force",
        "push_duration",
        "push_time",
        "push_time_low",
        "push_time_high",
        "obs_noise",
        "observe",
        "reset_noise_scale",
        "fall_angle",
        "max_cop",
        "healthy_reward",
        "upright_weight",
        "rest_weight",
        "effort_weight",
    ];

    fn set(&mut self, key: &str, value: &ConfigValue) -> Result<(), EnvError> {
        if self.push.set(key, value)? || self.rewards.set(key, value)? {
            return Ok(());
        }
        if let Some(field) = self.params.field_mut(key) {
            *field = value.as_f64(key)?;
            return Ok(());
        }
        match key {
            "dt" => self.dt = value.as_f64(key)?,
            "substeps" => self.substeps = super::positive_count(key, value)?,
            "max_force" => self.max_force = value.as_f64(key)?,
            "obs_noise" => self.obs_noise = value.as_f64(key)?,
            "observe" => self.observe = Observe::parse(key, value)?,
            "reset_noise_scale" => self.reset_noise_scale = value.as_f64(key)?,
            "fall_angle" => self.fall_angle = value.as_f64(key)?,
            "max_cop" => self.max_cop = value.as_f64(key)?,
            _ => return Err(Self::unknown(key)),
        }
        Ok(())
    }

    fn validate(&self) -> Result<(), EnvError> {
        self.params.validate()?;
        self.push.validate()?;
        self.rewards.validate()?;
        require_positive("dt", self.dt)?;
        require_positive("max_force", self.max_force)?;
        require_non_negative("obs_noise", self.obs_noise)?;
        require_non_negative("reset_noise_scale", self.reset_noise_scale)?;
        require_positive("fall_angle", self.fall_angle)?;
        require_positive("max_cop", self.max_cop)
    }
}

pub struct FrontalBalance {
    config: FrontalConfig,
    spec: EnvSpec,
    sim: PlanarSim<2, Frontal>,
    rng: Rng,
    time: f64,
    push_start: f64,
    push_now: f64,
    terms: RewardTerms,
    noise: [f64; 4],
    episode: Episode,
}

pub const INFO_KEYS: [&str; 9] = [
    "reward_alive",
    "reward_upright",
    "reward_rest",
    "reward_effort",
    "cop",
    "com",
    "push_force",
    "time",
    "diverged",
];

impl FrontalBalance {
    pub const ID: &'static str = "geta/FrontalBalance-v0";

    pub fn new(config: FrontalConfig) -> Result<Self, EnvError> {
        config.validate()?;
        let obs_dim = match config.observe {
            Observe::State => 4,
            Observe::Measured => 2,
        };
        let spec = EnvSpec {
            id: Self::ID,
            obs_low: vec![f32::NEG_INFINITY; obs_dim],
            obs_high: vec![f32::INFINITY; obs_dim],
            action_dim: 1,
            dt: config.dt,
            info_keys: INFO_KEYS.to_vec(),
            view: View::Front,
            camera_distance: 3.0,
        };
        Ok(FrontalBalance {
            sim: PlanarSim::new(Frontal::new(config.params), config.substeps),
            config,
            spec,
            rng: Rng::new(0),
            time: 0.0,
            push_start: f64::INFINITY,
            push_now: 0.0,
            terms: RewardTerms::default(),
            noise: [0.0; 4],
            episode: Episode::NotStarted,
        })
    }

    pub fn config(&self) -> &FrontalConfig {
        &self.config
    }

    pub fn state(&self) -> Vec<f64> {
        self.sim
            .q
            .iter()
            .chain(self.sim.qd.iter())
            .copied()
            .collect()
    }

    fn draw_noise(&mut self) {
        sagittal_cylinder::draw_noise(&mut self.rng, self.config.obs_noise, &mut self.noise);
    }
}

impl Env for FrontalBalance {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self, seed: Option<u64>) -> Result<(), EnvError> {
        if let Some(s) = seed {
            self.rng = Rng::new(s);
        }
        self.sim.reset(&mut self.rng, self.config.reset_noise_scale);
        self.time = 0.0;
        self.push_start = self.config.push.draw_start(&mut self.rng);
        self.push_now = 0.0;
        self.terms = RewardTerms::default();
        self.draw_noise();
        self.episode = Episode::Running;
        Ok(())
    }

    fn step(&mut self, action: &[f64]) -> Result<StepOutcome, EnvError> {
        self.episode.ensure_running()?;
        let mut a = [0.0; 1];
        validate_action(action, &mut a)?;
        let u = [a[0] * self.config.max_force];
        let (push, start, t0, dt) = (self.config.push, self.push_start, self.time, self.config.dt);
        let push_at = move |t: f64| push.force_at(t, start);
        let ok = self.sim.advance(&u, &push_at, t0, dt);
        self.time += dt;
        self.push_now = push_at(self.time);
        self.draw_noise();
        if !ok {
            self.episode = Episode::Diverged;
            self.terms = RewardTerms::default();
            return Ok(StepOutcome {
                reward: 0.0,
                terminated: false,
                truncated: true,
            });
        }
        let (y, theta) = (self.sim.q[0], self.sim.q[1]);
        let terminated = theta.abs() > self.config.fall_angle || y.abs() > self.config.max_cop;
        self.terms = self.config.rewards.terms(theta, self.sim.qd[0], &a);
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
        match self.config.observe {
            Observe::State => self.sim.write_obs(out, true, &self.noise),
            Observe::Measured => {
                out[0] = (self.sim.q[0] + self.noise[0]) as f32;
                out[1] = (self.sim.model.com_y(&self.sim.q) + self.noise[1]) as f32;
            }
        }
    }

    fn info(&self, out: &mut [f64]) {
        let values = [
            self.terms.alive,
            self.terms.upright,
            self.terms.rest,
            self.terms.effort,
            self.sim.q[0],
            self.sim.model.com_y(&self.sim.q),
            self.push_now,
            self.time,
            f64::from(u8::from(self.episode == Episode::Diverged)),
        ];
        out.copy_from_slice(&values);
    }

    /// The frontal plane is world y–z: the feet as a plate at the COP, the body as a pendulum.
    fn draw(&self, scene: &mut Scene) -> Point3<f64> {
        let (y, theta) = (self.sim.q[0], self.sim.q[1]);
        let l0 = self.config.params.l0;
        let base = Point3::new(0.0, y, 0.04);
        let mass = Point3::new(0.0, y + l0 * theta.sin(), 0.04 + l0 * theta.cos());
        draw::plate(
            scene,
            Point3::new(0.0, 0.0, 0.02),
            Vector3::new(0.12, self.config.max_cop, 0.02),
        );
        draw::body(scene, base, mass);
        draw::push(scene, mass, self.push_now, Vector3::y());
        Point3::new(0.0, 0.0, 0.5 * l0)
    }
}
