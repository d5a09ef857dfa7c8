//! `geta/SagittalCylinder-v0`: the sagittal simplified model (flat or geta feet, spec §1-2) balancing
//! on a rolling cylinder, pushed at the lump mass.

use super::draw;
use super::planar::PlanarSim;
use super::push::PushConfig;
use super::reward::{RewardTerms, RewardWeights};
use crate::env::{
    require_non_negative, require_positive, validate_action, ConfigValue, Configure, Env, EnvError,
    EnvSpec, Episode, StepOutcome,
};
use crate::render::{Scene, View};
use crate::rng::Rng;
use crate::sim::models::{FlatFoot, GetaFoot, GetaGeometry, SagittalParams};
use nalgebra::{Point3, Vector2, Vector3, Vector4};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Feet {
    Flat,
    Geta,
}

impl Feet {
    pub fn parse(s: &str) -> Result<Feet, EnvError> {
        match s {
            "flat" => Ok(Feet::Flat),
            "geta" => Ok(Feet::Geta),
            _ => Err(EnvError::config(
                "feet",
                format!("must be \"flat\" or \"geta\", got {s:?}"),
            )),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Observe {
    /// [q, q̇]: the full model state.
    State,
    /// q alone: the configuration the robot's sensors measure (spec §2.5.3).
    Measured,
}

impl Observe {
    pub fn parse(key: &str, value: &ConfigValue) -> Result<Observe, EnvError> {
        match value.as_str(key)? {
            "state" => Ok(Observe::State),
            "measured" => Ok(Observe::Measured),
            s => Err(EnvError::config(
                key,
                format!("must be \"state\" or \"measured\", got {s:?}"),
            )),
        }
    }
}

/// Fresh Gaussian observation noise of standard deviation `sigma` (no draws when it is 0).
pub(super) fn draw_noise(rng: &mut Rng, sigma: f64, noise: &mut [f64]) {
    for v in noise.iter_mut() {
        *v = if sigma > 0.0 {
            sigma * rng.normal()
        } else {
            0.0
        };
    }
}

/// Configuration of `SagittalCylinder-v0`; every field is a kwarg of the same name.
#[derive(Clone, Debug, PartialEq)]
pub struct SagittalConfig {
    pub feet: Feet,
    pub params: SagittalParams,
    /// Flat feet: ankle-to-heel and ankle-to-toe lengths along the sole (m).
    pub heel_length: f64,
    pub toe_length: f64,
    pub geta: GetaGeometry,
    pub dt: f64,
    pub substeps: usize,
    /// Physical input that an action of ±1 stands for: ankle torque (N m) and leg force (N).
    pub max_torque: f64,
    pub max_force: f64,
    pub push: PushConfig,
    pub obs_noise: f64,
    pub observe: Observe,
    pub reset_noise_scale: f64,
    pub fall_angle: f64,
    pub max_leg_travel: f64,
    pub rewards: RewardWeights,
}

impl Default for SagittalConfig {
    fn default() -> Self {
        SagittalConfig {
            feet: Feet::Flat,
            params: SagittalParams::default(),
            heel_length: 0.055,
            toe_length: 0.197,
            geta: GetaGeometry::default(),
            dt: 0.002,
            substeps: 1,
            max_torque: 400.0,
            max_force: 600.0,
            push: PushConfig::default(),
            obs_noise: 0.0,
            observe: Observe::State,
            reset_noise_scale: 0.005,
            fall_angle: 0.5,
            max_leg_travel: 0.2,
            rewards: RewardWeights::default(),
        }
    }
}

impl Configure for SagittalConfig {
    const KEYS: &'static [&'static str] = &[
        "feet",
        "m0",
        "I0",
        "m1",
        "I1",
        "m2",
        "I2",
        "radius",
        "l0",
        "g",
        "heel_length",
        "toe_length",
        "tooth_half_spacing",
        "ankle_height",
        "dt",
        "substeps",
        "max_torque",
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
        "max_leg_travel",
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
            "feet" => self.feet = Feet::parse(value.as_str(key)?)?,
            "heel_length" => self.heel_length = value.as_f64(key)?,
            "toe_length" => self.toe_length = value.as_f64(key)?,
            "tooth_half_spacing" => self.geta.a_t = value.as_f64(key)?,
            "ankle_height" => self.geta.h_t = value.as_f64(key)?,
            "dt" => self.dt = value.as_f64(key)?,
            "substeps" => self.substeps = super::positive_count(key, value)?,
            "max_torque" => self.max_torque = value.as_f64(key)?,
            "max_force" => self.max_force = value.as_f64(key)?,
            "obs_noise" => self.obs_noise = value.as_f64(key)?,
            "observe" => self.observe = Observe::parse(key, value)?,
            "reset_noise_scale" => self.reset_noise_scale = value.as_f64(key)?,
            "fall_angle" => self.fall_angle = value.as_f64(key)?,
            "max_leg_travel" => self.max_leg_travel = value.as_f64(key)?,
            _ => return Err(Self::unknown(key)),
        }
        Ok(())
    }

    fn validate(&self) -> Result<(), EnvError> {
        self.params.validate()?;
        self.push.validate()?;
        self.rewards.validate()?;
        require_positive("heel_length", self.heel_length)?;
        require_positive("toe_length", self.toe_length)?;
        if self.feet == Feet::Geta {
            self.geta.validate(self.params.r0)?;
        }
        require_positive("dt", self.dt)?;
        require_positive("max_torque", self.max_torque)?;
        require_positive("max_force", self.max_force)?;
        require_non_negative("obs_noise", self.obs_noise)?;
        require_non_negative("reset_noise_scale", self.reset_noise_scale)?;
        require_positive("fall_angle", self.fall_angle)?;
        require_positive("max_leg_travel", self.max_leg_travel)?;
        Ok(())
    }
}

impl SagittalConfig {
    pub fn nq(&self) -> usize {
        match self.feet {
            Feet::Flat => 4,
            Feet::Geta => 3,
        }
    }

    /// The physical input [τ, f] for an action in [-1, 1]².
    pub fn scale_action(&self, a: &[f64]) -> [f64; 2] {
        [a[0] * self.max_torque, a[1] * self.max_force]
    }
}

enum Plant {
    Flat(PlanarSim<4, FlatFoot>),
    Geta(PlanarSim<3, GetaFoot>),
}

pub struct SagittalCylinder {
    config: SagittalConfig,
    spec: EnvSpec,
    plant: Plant,
    rng: Rng,
    time: f64,
    push_start: f64,
    push_now: f64,
    /// Contact point along the sole from the ankle (m) and the contact's normal load (N).
    cop: f64,
    normal_force: f64,
    terms: RewardTerms,
    noise: [f64; 8],
    episode: Episode,
}

pub const INFO_KEYS: [&str; 10] = [
    "reward_alive",
    "reward_upright",
    "reward_rest",
    "reward_effort",
    "cop",
    "normal_force",
    "push_force",
    "cylinder_speed",
    "time",
    "diverged",
];

impl SagittalCylinder {
    pub const ID: &'static str = "geta/SagittalCylinder-v0";

    pub fn new(config: SagittalConfig) -> Result<Self, EnvError> {
        config.validate()?;
        let plant = match config.feet {
            Feet::Flat => Plant::Flat(PlanarSim::new(
                FlatFoot::new(config.params),
                config.substeps,
            )),
            Feet::Geta => Plant::Geta(PlanarSim::new(
                GetaFoot::new(config.params, config.geta),
                config.substeps,
            )),
        };
        let nq = config.nq();
        let obs_dim = match config.observe {
            Observe::State => 2 * nq,
            Observe::Measured => nq,
        };
        let spec = EnvSpec {
            id: Self::ID,
            obs_low: vec![f32::NEG_INFINITY; obs_dim],
            obs_high: vec![f32::INFINITY; obs_dim],
            action_dim: 2,
            dt: config.dt,
            info_keys: INFO_KEYS.to_vec(),
            view: View::Side,
            camera_distance: 4.5,
        };
        Ok(SagittalCylinder {
            config,
            spec,
            plant,
            rng: Rng::new(0),
            time: 0.0,
            push_start: f64::INFINITY,
            push_now: 0.0,
            cop: 0.0,
            normal_force: 0.0,
            terms: RewardTerms::default(),
            noise: [0.0; 8],
            episode: Episode::NotStarted,
        })
    }

    pub fn config(&self) -> &SagittalConfig {
        &self.config
    }

    /// The model state [q, q̇] (4 + 4 flat, 3 + 3 geta), whatever the observation mode.
    pub fn state(&self) -> Vec<f64> {
        match &self.plant {
            Plant::Flat(s) => s.q.iter().chain(s.qd.iter()).copied().collect(),
            Plant::Geta(s) => s.q.iter().chain(s.qd.iter()).copied().collect(),
        }
    }

    /// Sets the model state (for tests and for replaying a recorded state).
    pub fn set_state(&mut self, x: &[f64]) -> Result<(), EnvError> {
        let nq = self.config.nq();
        if x.len() != 2 * nq || x.iter().any(|v| !v.is_finite()) {
            return Err(EnvError::config(
                "state",
                format!("must be {} finite numbers", 2 * nq),
            ));
        }
        match &mut self.plant {
            Plant::Flat(s) => {
                s.q = Vector4::from_column_slice(&x[..4]);
                s.qd = Vector4::from_column_slice(&x[4..]);
            }
            Plant::Geta(s) => {
                s.q = Vector3::from_column_slice(&x[..3]);
                s.qd = Vector3::from_column_slice(&x[3..]);
            }
        }
        self.update_contact(&[0.0, 0.0]);
        Ok(())
    }

    /// Time at which this episode's push starts (s).
    pub fn push_start(&self) -> f64 {
        self.push_start
    }

    fn update_contact(&mut self, u: &[f64]) {
        let push = self.push_now;
        match &mut self.plant {
            Plant::Flat(s) => {
                self.normal_force = s.support_force(u, push).0;
                self.cop = s.model.params.r0 * s.q[1];
            }
            Plant::Geta(s) => {
                let (normal, tangential) = s.support_force(u, push);
                self.cop = s.model.cop(normal, tangential, u[0]);
                self.normal_force = normal;
            }
        }
    }

    /// (link angle from vertical ψ, leg extension l, cylinder roll rate θ̇0).
    fn posture(&self) -> (f64, f64, f64) {
        match &self.plant {
            Plant::Flat(s) => (s.q[0] + s.q[1] + s.q[2], s.q[3], s.qd[0]),
            Plant::Geta(s) => (s.q[0] + s.q[1], s.q[2], s.qd[0]),
        }
    }

    fn contact_valid(&self) -> bool {
        let on_sole = match self.config.feet {
            // The contact stays on the sole while −l_h/r0 ≤ θ1 ≤ l_t/r0 (spec §7.3).
            Feet::Flat => {
                self.cop >= -self.config.heel_length && self.cop <= self.config.toe_length
            }
            Feet::Geta => self.cop.abs() <= self.config.geta.a_t,
        };
        on_sole && self.normal_force > 0.0
    }

    fn draw_noise(&mut self) {
        draw_noise(&mut self.rng, self.config.obs_noise, &mut self.noise);
    }
}

impl Env for SagittalCylinder {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self, seed: Option<u64>) -> Result<(), EnvError> {
        if let Some(s) = seed {
            self.rng = Rng::new(s);
        }
        let scale = self.config.reset_noise_scale;
        match &mut self.plant {
            Plant::Flat(s) => s.reset(&mut self.rng, scale),
            Plant::Geta(s) => s.reset(&mut self.rng, scale),
        }
        self.time = 0.0;
        self.push_start = self.config.push.draw_start(&mut self.rng);
        self.push_now = 0.0;
        self.terms = RewardTerms::default();
        self.draw_noise();
        self.update_contact(&[0.0, 0.0]);
        self.episode = Episode::Running;
        Ok(())
    }

    fn step(&mut self, action: &[f64]) -> Result<StepOutcome, EnvError> {
        self.episode.ensure_running()?;
        let mut a = [0.0; 2];
        validate_action(action, &mut a)?;
        let u = self.config.scale_action(&a);
        let (push, start, t0, dt) = (self.config.push, self.push_start, self.time, self.config.dt);
        let push_at = move |t: f64| push.force_at(t, start);
        let ok = match &mut self.plant {
            Plant::Flat(s) => s.advance(&u, &push_at, t0, dt),
            Plant::Geta(s) => s.advance(&u, &push_at, t0, dt),
        };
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
        self.update_contact(&u);
        let (psi, l, th0d) = self.posture();
        let fallen = psi.abs() > self.config.fall_angle || l.abs() > self.config.max_leg_travel;
        let terminated = fallen || !self.contact_valid();
        self.terms = self.config.rewards.terms(psi, th0d, &a);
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
        let with_velocity = self.config.observe == Observe::State;
        match &self.plant {
            Plant::Flat(s) => s.write_obs(out, with_velocity, &self.noise),
            Plant::Geta(s) => s.write_obs(out, with_velocity, &self.noise),
        }
    }

    fn info(&self, out: &mut [f64]) {
        let (_, _, th0d) = self.posture();
        let diverged = self.episode == Episode::Diverged;
        let values = [
            self.terms.alive,
            self.terms.upright,
            self.terms.rest,
            self.terms.effort,
            self.cop,
            self.normal_force,
            self.push_now,
            th0d,
            self.time,
            f64::from(u8::from(diverged)),
        ];
        out.copy_from_slice(&values);
    }

    fn draw(&self, scene: &mut Scene) -> Point3<f64> {
        let r0 = self.config.params.r0;
        let (centre_x, mass) = match &self.plant {
            Plant::Flat(s) => {
                let k = s.model.kinematics(&s.q, &s.qd);
                draw::cylinder(scene, r0, s.q[0]);
                // The contact is r0·θ1 ahead of the ankle; the sole spans heel to toe around the ankle.
                let phi = s.q[0] + s.q[1];
                draw::sole(
                    scene,
                    k.ankle,
                    phi,
                    self.config.heel_length,
                    self.config.toe_length,
                );
                draw::body(scene, draw::at(k.ankle), draw::at(k.mass));
                (r0 * s.q[0], k.mass)
            }
            Plant::Geta(s) => {
                let k = s.model.kinematics(&s.q, &s.qd);
                let theta0 = s.q[0];
                draw::cylinder(scene, r0, theta0);
                let (a_t, h_t) = (self.config.geta.a_t, self.config.geta.h_t);
                let (t, n) = (
                    Vector2::new(theta0.cos(), -theta0.sin()),
                    Vector2::new(theta0.sin(), theta0.cos()),
                );
                let sole_point = k.ankle - n * SOLE_DRAWN;
                draw::sole(scene, sole_point, theta0, 1.5 * a_t, 1.5 * a_t);
                for side in [-1.0, 1.0] {
                    let top = sole_point + t * (side * a_t);
                    draw::tooth(scene, top, k.ankle - n * h_t + t * (side * a_t), theta0);
                }
                draw::body(scene, draw::at(k.ankle), draw::at(k.mass));
                (r0 * theta0, k.mass)
            }
        };
        draw::push(scene, draw::at(mass), self.push_now, Vector3::x());
        Point3::new(centre_x, 0.0, 0.5 * (r0 + mass.y))
    }
}

/// How far below the ankle the geta's sole plate is drawn (its teeth fill the rest down to h_t).
const SOLE_DRAWN: f64 = 0.04;
