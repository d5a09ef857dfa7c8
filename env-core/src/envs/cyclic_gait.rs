//! `geta/CyclicGait-v0`: the flat-foot model walks on the rolling cylinder without double support
//! (dissertation §3.4): single-support steps of the LQR loop, and at the end of each period the swing
//! foot lands and the collision model maps the state to the new support leg.
//!
//! The plant is the flat-foot model with the *simulated* parameters (`sim_*` kwargs), the loop's
//! gain and the planned gait come from the *nominal* chapter-3 model. Each control step the ankle
//! torque and leg force are u = −Kx + residual (the action) + ankle-torque noise, with the feedback
//! evaluated continuously inside the integrator (an analog inner loop, as the flow (3.7) assumes)
//! and the residual and noise held over the step.
//!
//! Observation: [x (8), x_s0 (8), phase]: the support leg's flat-foot state, the state at the start
//! of the current gait step, and the fraction of the step elapsed. A step lasts `period / dt` control steps. The observation after the last one has phase 1: the
//! swing foot is about to land, and the next action's swing part sets its pre-impact velocity. The
//! landing configuration is the IK (3.37) under the hip nearest the step's initial configuration.
//!
//! The gain K and the planned cyclic state come from a [`GaitDesigner`], which the baselines crate
//! registers (env-core cannot depend on the control design).

use super::draw;
use crate::env::{
    require_non_negative, require_positive, validate_action, ConfigValue, Configure, Env, EnvError,
    EnvSpec, Episode, StepOutcome,
};
use crate::render::{Scene, View};
use crate::rng::Rng;
use crate::sim::models::impact::{
    com_position, landing_configuration, physical_impact, FlatState, HipMass, ImpactParams,
};
use crate::sim::models::{Dynamics as ModelDynamics, FlatFoot, PlanarModel, SagittalParams};
use nalgebra::{DMatrix, Point3, SMatrix, SVector, Vector2, Vector3, Vector4};
use std::sync::OnceLock;

/// The plan of a gait: the LQR gain of the nominal model, the cyclic initial state and the swing
/// velocity [α̇_c⁻, θ̇_c2⁻, l̇_c⁻] of its impact.
#[derive(Clone, Debug, PartialEq)]
pub struct GaitPlan {
    pub gain: SMatrix<f64, 2, 8>,
    pub initial_state: FlatState,
    pub swing: Vector3<f64>,
    /// The cyclic cost E (3.32) of the planned state: below 1e-8 for an exact gait.
    pub cost: f64,
}

/// Plans the gait of a configuration; the error says why no gait exists.
pub type GaitDesigner = fn(&CyclicGaitConfig) -> Result<GaitPlan, String>;

static DESIGNER: OnceLock<GaitDesigner> = OnceLock::new();

/// Installs the designer `make` uses for `CyclicGait-v0` (the first registration wins).
pub fn register_gait_designer(designer: GaitDesigner) {
    let _ = DESIGNER.set(designer);
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dynamics {
    /// The full nonlinear flat-foot model (spec §1).
    Nonlinear,
    /// Its linearization about upright, the model the gait is planned on.
    Linear,
}

/// Configuration of `CyclicGait-v0`; kwargs of the same names (the simulated parameters as
/// `sim_m0` … `sim_g`).
#[derive(Clone, Debug, PartialEq)]
pub struct CyclicGaitConfig {
    pub period: f64,
    pub speed: f64,
    /// The controller's model (chapter 3) and the simulated one.
    pub nominal: SagittalParams,
    pub sim: SagittalParams,
    pub mu: f64,
    pub hip_mass: HipMass,
    /// Ankle-torque noise σ (N m), drawn every control step.
    pub torque_noise: f64,
    pub dt: f64,
    pub substeps: usize,
    pub dynamics: Dynamics,
    /// What an action of ±1 stands for: residual ankle torque (N m), residual leg force (N), and the
    /// swing velocity offset from the plan's (rad/s, rad/s, m/s). The swing scale must cover what
    /// maintenance asks for: the chapter-3 plan lands with the swing foot spinning at ≈1.3e3 rad/s
    /// (the foot's inertia is small, so the impact QP (3.31) leaves that direction nearly free),
    /// and its corrections under the chapter's model errors reach ≈370 rad/s; at ±2 rad/s the
    /// maintenance saturated and the walk ended after 5-6 landings.
    pub max_residual_torque: f64,
    pub max_residual_force: f64,
    pub max_swing_rate: f64,
    /// Accept the least-cost state as the plan when no exact cyclic gait exists (its cost is
    /// `info["plan_cost"]`); otherwise such a request is an error.
    pub approximate_gait: bool,
    /// End the episode when a landing's impulses leave the friction cones (the foot would slip);
    /// otherwise the impact is applied anyway and `info["impact_margin"]` is negative.
    pub terminate_on_slip: bool,
    pub heel_length: f64,
    pub toe_length: f64,
    pub reset_noise_scale: f64,
    pub fall_angle: f64,
    pub healthy_reward: f64,
    pub speed_weight: f64,
    pub effort_weight: f64,
}

impl Default for CyclicGaitConfig {
    fn default() -> Self {
        CyclicGaitConfig {
            period: 0.5,
            speed: 0.2,
            nominal: SagittalParams::default(),
            sim: SagittalParams::default(),
            mu: ImpactParams::default().mu,
            hip_mass: ImpactParams::default().hip_mass,
            torque_noise: 0.0,
            dt: 0.002,
            substeps: 2,
            dynamics: Dynamics::Nonlinear,
            max_residual_torque: 50.0,
            max_residual_force: 100.0,
            max_swing_rate: 1000.0,
            approximate_gait: false,
            terminate_on_slip: true,
            heel_length: 0.055,
            toe_length: 0.197,
            reset_noise_scale: 0.0,
            fall_angle: 0.6,
            healthy_reward: 1.0,
            speed_weight: 1.0,
            effort_weight: 1e-3,
        }
    }
}

const SIM_KEYS: [&str; 9] = [
    "sim_m0",
    "sim_I0",
    "sim_m1",
    "sim_I1",
    "sim_m2",
    "sim_I2",
    "sim_radius",
    "sim_l0",
    "sim_g",
];

impl Configure for CyclicGaitConfig {
    const KEYS: &'static [&'static str] = &[
        "period",
        "speed",
        "sim_m0",
        "sim_I0",
        "sim_m1",
        "sim_I1",
        "sim_m2",
        "sim_I2",
        "sim_radius",
        "sim_l0",
        "sim_g",
        "mu",
        "hip_mass",
        "torque_noise",
        "dt",
        "substeps",
        "dynamics",
        "max_residual_torque",
        "max_residual_force",
        "max_swing_rate",
        "approximate_gait",
        "terminate_on_slip",
        "heel_length",
        "toe_length",
        "reset_noise_scale",
        "fall_angle",
        "healthy_reward",
        "speed_weight",
        "effort_weight",
    ];

    fn set(&mut self, key: &str, value: &ConfigValue) -> Result<(), EnvError> {
        if SIM_KEYS.contains(&key) {
            let field = self.sim.field_mut(&key[4..]).expect("SIM_KEYS name fields");
            *field = value.as_f64(key)?;
            return Ok(());
        }
        let f = |v: &ConfigValue| v.as_f64(key);
        match key {
            "period" => self.period = f(value)?,
            "speed" => self.speed = f(value)?,
            "mu" => self.mu = f(value)?,
            "hip_mass" => self.hip_mass = HipMass::parse(value.as_str(key)?)?,
            "torque_noise" => self.torque_noise = f(value)?,
            "dt" => self.dt = f(value)?,
            "substeps" => self.substeps = super::positive_count(key, value)?,
            "dynamics" => {
                self.dynamics = match value.as_str(key)? {
                    "nonlinear" => Dynamics::Nonlinear,
                    "linear" => Dynamics::Linear,
                    s => {
                        return Err(EnvError::config(
                            key,
                            format!("must be \"nonlinear\" or \"linear\", got {s:?}"),
                        ))
                    }
                }
            }
            "max_residual_torque" => self.max_residual_torque = f(value)?,
            "max_residual_force" => self.max_residual_force = f(value)?,
            "max_swing_rate" => self.max_swing_rate = f(value)?,
            "approximate_gait" => self.approximate_gait = value.as_bool(key)?,
            "terminate_on_slip" => self.terminate_on_slip = value.as_bool(key)?,
            "heel_length" => self.heel_length = f(value)?,
            "toe_length" => self.toe_length = f(value)?,
            "reset_noise_scale" => self.reset_noise_scale = f(value)?,
            "fall_angle" => self.fall_angle = f(value)?,
            "healthy_reward" => self.healthy_reward = f(value)?,
            "speed_weight" => self.speed_weight = f(value)?,
            "effort_weight" => self.effort_weight = f(value)?,
            _ => return Err(Self::unknown(key)),
        }
        Ok(())
    }

    fn validate(&self) -> Result<(), EnvError> {
        let sim = self.sim;
        let values = [
            sim.m0, sim.i0, sim.m1, sim.i1, sim.m2, sim.i2, sim.r0, sim.l0, sim.g,
        ];
        for (name, v) in SIM_KEYS.iter().zip(values) {
            require_positive(name, v)?;
        }
        require_positive("period", self.period)?;
        if !self.speed.is_finite() {
            return Err(EnvError::config(
                "speed",
                format!("must be a finite number (rad/s), got {}", self.speed),
            ));
        }
        require_positive("mu", self.mu)?;
        require_non_negative("torque_noise", self.torque_noise)?;
        require_positive("dt", self.dt)?;
        let steps = self.period / self.dt;
        if (steps - steps.round()).abs() > 1e-9 * steps || steps.round() < 1.0 {
            return Err(EnvError::config(
                "period",
                format!(
                    "must be a whole number of control steps dt = {}, got {}",
                    self.dt, self.period
                ),
            ));
        }
        require_positive("max_residual_torque", self.max_residual_torque)?;
        require_positive("max_residual_force", self.max_residual_force)?;
        require_positive("max_swing_rate", self.max_swing_rate)?;
        require_positive("heel_length", self.heel_length)?;
        require_positive("toe_length", self.toe_length)?;
        require_non_negative("reset_noise_scale", self.reset_noise_scale)?;
        require_positive("fall_angle", self.fall_angle)?;
        require_non_negative("healthy_reward", self.healthy_reward)?;
        require_non_negative("speed_weight", self.speed_weight)?;
        require_non_negative("effort_weight", self.effort_weight)
    }
}

impl CyclicGaitConfig {
    /// Control steps per gait step.
    pub fn steps_per_period(&self) -> usize {
        (self.period / self.dt).round() as usize
    }

    /// The collision model of the simulated plant.
    pub fn sim_impact(&self) -> ImpactParams {
        ImpactParams {
            model: self.sim,
            mu: self.mu,
            hip_mass: self.hip_mass,
        }
    }

    /// The collision model the controller plans with.
    pub fn nominal_impact(&self) -> ImpactParams {
        ImpactParams {
            model: self.nominal,
            ..self.sim_impact()
        }
    }
}

pub const INFO_KEYS: [&str; 14] = [
    "reward_alive",
    "reward_speed",
    "reward_effort",
    "cycles",
    "mean_speed",
    "cylinder_speed",
    "cylinder_angle",
    "phase",
    "cop",
    "normal_force",
    "impact_margin",
    "plan_cost",
    "time",
    "diverged",
];

pub const OBS_DIM: usize = 17;
pub const ACTION_DIM: usize = 5;

/// Contact margins (N s, m/s) above −this count as inside the friction cones. The planned landing
/// releases the support foot at zero separation speed (the constraint is active), so the plant's
/// landing sits within ~2e-9 m/s of it: 1e-9 called such landings slips.
const IMPACT_TOL: f64 = 1e-6;
/// IK tolerance of the landing (3.37).
const IK_TOL: f64 = 1e-12;
/// Beyond this speed (rad/s or m/s) the model has left any physical meaning.
const DIVERGENCE_SPEED: f64 = 1e3;

pub struct CyclicGait {
    config: CyclicGaitConfig,
    spec: EnvSpec,
    plan: GaitPlan,
    plant: FlatFoot,
    /// The simulated model's linearization, for `Dynamics::Linear`.
    a_sim: SMatrix<f64, 8, 8>,
    b_sim: SMatrix<f64, 8, 2>,
    rng: Rng,
    x: FlatState,
    /// The state at the start of the current gait step.
    x_s0: FlatState,
    step_in_cycle: usize,
    cycles: usize,
    /// Cylinder roll accumulated over completed gait steps, and its value at the last landing.
    roll_base: f64,
    /// Absolute roll one period ago (ring buffer of `steps_per_period` entries).
    roll_history: Vec<f64>,
    time: f64,
    normal_force: f64,
    /// The nonlinear dynamics at the state the contact check last saw: the next step's first RK4
    /// stage starts there (only its input differs). Keyed by the state, so a landing or a reset never
    /// pairs with a stale one.
    kept: Option<(FlatState, ModelDynamics<4>)>,
    impact_margin: f64,
    terms: [f64; 3],
    episode: Episode,
}

impl CyclicGait {
    pub const ID: &'static str = "geta/CyclicGait-v0";

    /// Builds the env with the registered [`GaitDesigner`].
    pub fn from_config(config: CyclicGaitConfig) -> Result<Self, EnvError> {
        config.validate()?;
        let designer = DESIGNER.get().ok_or_else(|| {
            EnvError::config(
                "id",
                format!(
                    "{} plans its gait with the baselines crate; call \
                     baselines::gait::register_env_designer() first (the geta Python package does)",
                    Self::ID
                ),
            )
        })?;
        let plan = designer(&config).map_err(|e| EnvError::config("speed", e))?;
        Self::new(config, plan)
    }

    pub fn new(config: CyclicGaitConfig, plan: GaitPlan) -> Result<Self, EnvError> {
        config.validate()?;
        if plan
            .gain
            .iter()
            .chain(plan.initial_state.iter())
            .any(|v| !v.is_finite())
        {
            return Err(EnvError::config(
                "plan",
                "gain and initial state must be finite",
            ));
        }
        let plant = FlatFoot::new(config.sim);
        let (a, b) = plant.state_space();
        let fixed = |m: &DMatrix<f64>| m.iter().copied().collect::<Vec<_>>();
        let spec = EnvSpec {
            id: Self::ID,
            obs_low: vec![f32::NEG_INFINITY; OBS_DIM],
            obs_high: vec![f32::INFINITY; OBS_DIM],
            action_dim: ACTION_DIM,
            dt: config.dt,
            info_keys: INFO_KEYS.to_vec(),
            view: View::Side,
            camera_distance: 4.5,
        };
        let n = config.steps_per_period();
        Ok(CyclicGait {
            a_sim: SMatrix::from_column_slice(&fixed(&a)),
            b_sim: SMatrix::from_column_slice(&fixed(&b)),
            spec,
            plan,
            plant,
            rng: Rng::new(0),
            x: FlatState::zeros(),
            x_s0: FlatState::zeros(),
            step_in_cycle: 0,
            cycles: 0,
            roll_base: 0.0,
            roll_history: vec![0.0; n],
            time: 0.0,
            normal_force: 0.0,
            kept: None,
            impact_margin: 0.0,
            terms: [0.0; 3],
            episode: Episode::NotStarted,
            config,
        })
    }

    pub fn config(&self) -> &CyclicGaitConfig {
        &self.config
    }

    pub fn plan(&self) -> &GaitPlan {
        &self.plan
    }

    /// The support leg's flat-foot state [θ0, θ1, θ2, l, θ̇0, θ̇1, θ̇2, l̇] in the current step's frame.
    pub fn state(&self) -> FlatState {
        self.x
    }

    /// The state at the start of the current gait step.
    pub fn step_start(&self) -> FlatState {
        self.x_s0
    }

    /// Whether the next `step` begins with a landing.
    pub fn landing_pending(&self) -> bool {
        self.step_in_cycle == self.config.steps_per_period()
    }

    /// Absolute cylinder roll since reset (rad).
    pub fn cylinder_angle(&self) -> f64 {
        self.roll_base + self.x[0] - self.x_s0[0]
    }

    /// Mean rolling speed over the completed gait steps (before the first landing: since reset).
    pub fn mean_speed(&self) -> f64 {
        if self.cycles > 0 {
            self.roll_base / (self.cycles as f64 * self.config.period)
        } else if self.time > 0.0 {
            self.cylinder_angle() / self.time
        } else {
            0.0
        }
    }

    fn input(&self, x: &FlatState, held: &[f64; 2]) -> [f64; 2] {
        let fb = -(self.plan.gain * x);
        [fb[0] + held[0], fb[1] + held[1]]
    }

    /// ẋ at `x`; `kept` is the nonlinear model's dynamics at `x` if already known.
    fn derivative(
        &self,
        x: &FlatState,
        held: &[f64; 2],
        kept: Option<&ModelDynamics<4>>,
    ) -> FlatState {
        let u = self.input(x, held);
        match self.config.dynamics {
            Dynamics::Linear => self.a_sim * x + self.b_sim * SVector::<f64, 2>::new(u[0], u[1]),
            Dynamics::Nonlinear => {
                let q = x.fixed_rows::<4>(0).into_owned();
                let qd = x.fixed_rows::<4>(4).into_owned();
                let force = self.plant.input_force(&u);
                let qdd = match kept {
                    Some(dynamics) => dynamics.acceleration(&force, 0.0),
                    None => self.plant.dynamics(&q, &qd).acceleration(&force, 0.0),
                };
                let mut d = FlatState::zeros();
                d.fixed_rows_mut::<4>(0).copy_from(&qd);
                d.fixed_rows_mut::<4>(4).copy_from(&qdd);
                d
            }
        }
    }

    /// RK4 over one control step with the feedback inside every stage.
    fn integrate(&mut self, held: &[f64; 2]) -> bool {
        let h = self.config.dt / self.config.substeps as f64;
        let mut x = self.x;
        let kept = self.kept.take();
        for k in 0..self.config.substeps {
            let start = kept.as_ref().filter(|(at, _)| k == 0 && *at == x);
            let k1 = self.derivative(&x, held, start.map(|(_, d)| d));
            let k2 = self.derivative(&(x + k1 * (h / 2.0)), held, None);
            let k3 = self.derivative(&(x + k2 * (h / 2.0)), held, None);
            let k4 = self.derivative(&(x + k3 * h), held, None);
            x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
        let ok = x.iter().all(|v| v.is_finite())
            && x.fixed_rows::<4>(4)
                .iter()
                .all(|v| v.abs() < DIVERGENCE_SPEED);
        if ok {
            self.x = x;
        }
        ok
    }

    /// The swing foot lands: IK under the hip, then the impact map with the swing velocity `w`.
    /// Returns false when an impulse leaves its friction cone (the foot would slip).
    fn land(&mut self, w: &Vector3<f64>) -> Result<bool, ()> {
        let sim = &self.config.sim;
        let theta = |x: &FlatState| -> Vector4<f64> { x.fixed_rows::<4>(0).into_owned() };
        let p_sf = com_position(sim, &theta(&self.x));
        let theta_c =
            landing_configuration(sim, &p_sf, &theta(&self.x_s0), IK_TOL).map_err(|_| ())?;
        let impact = physical_impact(&self.config.sim_impact(), &theta_c, &self.x, w, IMPACT_TOL)
            .map_err(|_| ())?;
        self.impact_margin = impact.friction_margins.min();
        self.roll_base += self.x[0] - self.x_s0[0];
        self.x = impact.post_state;
        self.x_s0 = self.x;
        self.step_in_cycle = 0;
        self.cycles += 1;
        Ok(impact.feasible(IMPACT_TOL))
    }

    fn update_contact(&mut self, held: &[f64; 2]) {
        let q = self.x.fixed_rows::<4>(0).into_owned();
        let qd = self.x.fixed_rows::<4>(4).into_owned();
        let u = self.input(&self.x, held);
        let dynamics = self.plant.dynamics(&q, &qd);
        let qdd = dynamics.acceleration(&self.plant.input_force(&u), 0.0);
        self.normal_force = dynamics.support.at(&qdd, 0.0).0;
        self.kept = Some((self.x, dynamics));
    }

    fn cop(&self) -> f64 {
        self.config.sim.r0 * self.x[1]
    }

    fn contact_valid(&self) -> bool {
        let cop = self.cop();
        cop >= -self.config.heel_length && cop <= self.config.toe_length && self.normal_force > 0.0
    }
}

impl Env for CyclicGait {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self, seed: Option<u64>) -> Result<(), EnvError> {
        if let Some(s) = seed {
            self.rng = Rng::new(s);
        }
        let scale = self.config.reset_noise_scale;
        let mut x = self.plan.initial_state;
        if scale > 0.0 {
            for v in x.iter_mut() {
                *v += self.rng.uniform_in(-scale, scale);
            }
        }
        self.x = x;
        self.x_s0 = x;
        self.step_in_cycle = 0;
        self.cycles = 0;
        self.roll_base = 0.0;
        self.roll_history.fill(0.0);
        self.time = 0.0;
        self.impact_margin = 0.0;
        self.terms = [0.0; 3];
        self.update_contact(&[0.0, 0.0]);
        self.episode = Episode::Running;
        Ok(())
    }

    fn step(&mut self, action: &[f64]) -> Result<StepOutcome, EnvError> {
        self.episode.ensure_running()?;
        let mut a = [0.0; ACTION_DIM];
        validate_action(action, &mut a)?;
        let mut slipped = false;
        if self.landing_pending() {
            let w = self.plan.swing + Vector3::new(a[2], a[3], a[4]) * self.config.max_swing_rate;
            match self.land(&w) {
                Ok(feasible) => slipped = !feasible && self.config.terminate_on_slip,
                Err(()) => {
                    self.episode = Episode::Diverged;
                    return Ok(StepOutcome {
                        reward: 0.0,
                        terminated: false,
                        truncated: true,
                    });
                }
            }
        }
        let noise = if self.config.torque_noise > 0.0 {
            self.config.torque_noise * self.rng.normal()
        } else {
            0.0
        };
        let held = [
            a[0] * self.config.max_residual_torque + noise,
            a[1] * self.config.max_residual_force,
        ];
        let n = self.config.steps_per_period();
        let slot = ((self.time / self.config.dt).round() as usize) % n;
        let roll_then = self.roll_history[slot];
        if !self.integrate(&held) {
            self.episode = Episode::Diverged;
            self.terms = [0.0; 3];
            return Ok(StepOutcome {
                reward: 0.0,
                terminated: false,
                truncated: true,
            });
        }
        self.time += self.config.dt;
        self.step_in_cycle += 1;
        let roll = self.cylinder_angle();
        // The window mean over the last period (since reset during the first one).
        let window = (self.time).min(self.config.period);
        let base = if self.time > self.config.period + 1e-12 {
            roll_then
        } else {
            0.0
        };
        self.roll_history[slot] = roll;
        let mean = (roll - base) / window;
        self.update_contact(&held);
        let psi = self.x[0] + self.x[1] + self.x[2];
        let terminated = slipped || !self.contact_valid() || psi.abs() > self.config.fall_angle;
        let speed_scale = self.config.speed.abs().max(0.1);
        self.terms = [
            self.config.healthy_reward,
            -self.config.speed_weight * ((mean - self.config.speed) / speed_scale).powi(2),
            -self.config.effort_weight * a.iter().map(|v| v * v).sum::<f64>(),
        ];
        if terminated {
            self.episode = Episode::Terminated;
        }
        Ok(StepOutcome {
            reward: self.terms.iter().sum(),
            terminated,
            truncated: false,
        })
    }

    fn observe(&self, out: &mut [f32]) {
        for i in 0..8 {
            out[i] = self.x[i] as f32;
            out[8 + i] = self.x_s0[i] as f32;
        }
        out[16] = (self.step_in_cycle as f64 / self.config.steps_per_period() as f64) as f32;
    }

    fn info(&self, out: &mut [f64]) {
        let diverged = self.episode == Episode::Diverged;
        let values = [
            self.terms[0],
            self.terms[1],
            self.terms[2],
            self.cycles as f64,
            self.mean_speed(),
            self.x[4],
            self.cylinder_angle(),
            self.step_in_cycle as f64 / self.config.steps_per_period() as f64,
            self.cop(),
            self.normal_force,
            self.impact_margin,
            self.plan.cost,
            self.time,
            f64::from(u8::from(diverged)),
        ];
        out.copy_from_slice(&values);
    }

    fn draw(&self, scene: &mut Scene) -> Point3<f64> {
        let r0 = self.config.sim.r0;
        let roll = self.cylinder_angle();
        draw::cylinder(scene, r0, roll);
        let q = self.x.fixed_rows::<4>(0).into_owned();
        let qd = self.x.fixed_rows::<4>(4).into_owned();
        let k = self.plant.kinematics(&q, &qd);
        // The model's frame has the axis at r0 θ0; the world's at r0 × the absolute roll.
        let shift = Vector2::new(r0 * (roll - q[0]), 0.0);
        let (ankle, mass) = (k.ankle + shift, k.mass + shift);
        draw::sole(
            scene,
            ankle,
            q[0] + q[1],
            self.config.heel_length,
            self.config.toe_length,
        );
        draw::body(scene, draw::at(ankle), draw::at(mass));
        Point3::new(r0 * roll, 0.0, 0.5 * (r0 + mass.y))
    }
}
