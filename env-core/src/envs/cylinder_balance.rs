//! `geta/CylinderBalance-v0`: the full-body humanoid (25 torque-controlled joints, flat or geta
//! feet) standing on a cylinder that rolls freely on the floor, pushed at the hip (issue 4).
//!
//! # World
//! Rapier ([`crate::sim::rapier`]): a half-space floor, the cylinder (axis along y, so it rolls in x,
//! the sagittal direction; solid, radius `cylinder_radius`, mass `cylinder_mass`, 1 m long) with the
//! cylinder contact fix, and the humanoid as a reduced-coordinate multibody
//! ([`crate::sim::rapier::Humanoid`]: spherical waist, shoulders, hips and ankles, self-collision
//! off, no joint damping in torque control). It starts at rest on top of the cylinder, facing +x,
//! feet side by side along the cylinder axis, in the statically balanced crouch of
//! [`pose::standing_pose`] (plus `reset_noise_scale` on the joints), seated by reset's hold phase
//! (`settle_time`, see [`settle`]): the first observation is a loaded standing state.
//!
//! # Time step and contacts
//! One 2 ms physics step per env step (500 Hz control; `frame_skip` physics steps per env step to
//! change it). Solver substeps and the softness of every contact (feet on the cylinder, cylinder on
//! the floor: natural frequency and damping ratio of rapier's contact spring) are kwargs
//! (`substeps`, `contact_frequency`, `contact_damping_ratio`) whose defaults depend on `control`:
//! - **torque: 6 substeps, 150 Hz, damping ratio 10.** With rapier's default contacts (1 substep,
//!   30 Hz, ratio 10) the loaded front geta tooth sinks 1.8 mm in 20 ms and 19 mm in 0.15 s, the foot
//!   tips about the back tooth, the geta model reads the tilt as cylinder roll and the torque loop
//!   falls in 0.8 s. Measured with `FullBodyBalance` (geta, 40 N push at 1 s, 6 seeds, 6 s):
//!   1 substep / 30 Hz 0/6; 4 / 120 Hz 2/6; 4 / 150 Hz 5/6; 6 / 150 Hz 6/6; 8 / 150 Hz 6/6;
//!   8 / 200 Hz 3/6; 8 / 150 Hz ratio 5 1/6; 4 / 200 Hz ratio 5 0/6; over 20 seeds with the
//!   push at a random time 6 / 150 Hz held 13/20, 8 / 150 Hz 14/20, 8 / 120 Hz 15/20; once the
//!   robot started resting on the cylinder (no first-step kick, see [`Humanoid::build`]) 6 / 150 Hz
//!   held 10/10 and 4 / 150 Hz 5/10 (6 s, 40 N at a random time). Stiffer
//!   contacts need the substeps: stiffness alone at 1 substep made the loop worse. On stock rapier
//!   6 substeps cost 3.3x the 1-substep step (3.0 vs 0.9 ms per geta env step: it rebuilt the
//!   multibody mass matrix every substep); with the vendored rapier and the mass matrix rebuilt
//!   every 3 substeps (`MASS_MATRIX_INTERVAL`) about 2x (flat: 9.5 against 18.6 simulated s
//!   per CPU s, evals/reports/step_profile.md).
//! - **position: 1 substep, 30 Hz, damping ratio 10** (rapier's default for moving bodies). The PD
//!   servos hold geta feet on these soft contacts (14/20 through a 40 N push over 6 s, 10/10 without
//!   the first-step kick; over 20 s, seeds 0-99, 87/100 at the position PID's defaults in
//!   `FullBodyConfig`)
//!   and not on the stiff ones (1/20 at 6 / 150 Hz, with the kick). Every contact at 60 Hz instead of
//!   30 Hz did not help at K_i = 20 (9/20 over 20 s either way, falls earlier at 60 Hz).
//!
//! Further measurements (`cylinder_balance_measurements`, release, on the shared 2-core machine
//! under load, so the absolute figures are pessimistic):
//! - cost: ~240 us per env step with 1 substep, ~440 with 2, ~700 with 4; of a step, rapier takes
//!   98% (its multibody mass matrix and its LU factorization about two thirds, see the perf
//!   profile in the report), our torque pairs ~1 us and state + sensors ~6 us;
//! - stability with 1 substep and soft contacts: a stiff PD posture hold stands 20 s with flat feet
//!   on the floor (pelvis tilt 6.7e-3 rad, ankle F/T sum = weight to 0.01 N) and with geta feet on
//!   a blocked cylinder (tilt 4e-3 rad); on torque control's stiff contacts the same hold creeps on
//!   the geta teeth (tilt 0.044 rad after 3 s). On the free cylinder the hold falls in ~2 s, and
//!   without any torque the robot falls in 0.27 s: the pose is a balanced but unstable
//!   equilibrium, as on the real rig;
//! - the cylinder alone keeps its energy to 2e-8 (torque defaults) and 7e-4 (position defaults) of
//!   its kinetic energy over 10 s, and a spun cylinder settles at the analytic rolling speed to
//!   2e-5 and 2e-4.
//!
//! Box colliders (the soles and geta teeth) have their edges rounded by 2 mm: with sharp edges the
//! geta's tooth contacts on the cylinder chattered and a posture hold crept off within 15 s.
//!
//! # Controller-side model
//! [`CylinderBalance::robot`] is the robot the controller should model (the shipped URDF, unscaled
//! masses), [`CylinderBalance::cylinder_radius`] and [`CylinderBalance::feet`] the rest of its
//! world; the observation layout is [`OBS_SENSORS`] (+ [`OBS_PRIVILEGED`]).

mod config;
pub mod pose;
pub(crate) mod scene;
mod settle;

pub use config::{
    Control, CylinderBalanceConfig, Observe, PushDirection, MASS_MATRIX_INTERVAL, PHYSICS_DT,
    POSITION_CONTACT, POSITION_SUBSTEPS, TORQUE_CONTACT, TORQUE_SUBSTEPS,
};

#[cfg(test)]
mod tests;

use nalgebra::Point3;
use rapier3d_f64::prelude::*;

use crate::env::{validate_action, Configure, Env, EnvError, EnvSpec, Episode, StepOutcome};
use crate::model::humanoid::{humanoid, Feet};
use crate::model::{Robot, BASE_NV};
use crate::render::{Scene, View};
use crate::rng::Rng;
use crate::sensors::{SensorNoise, SensorReadings, Sensors};
use crate::sim::rapier::{contact_wrench_between, Humanoid, HumanoidConfig, Push, World};

/// Entries of the default observation (`observe="sensors"`).
pub const OBS_SENSORS: usize = 72;
/// Entries `observe="privileged"` appends.
pub const OBS_PRIVILEGED: usize = 19;

/// PD servo gains of `control="position"`, per unit of the joint's effort limit: kp = 5 x effort
/// (N m/rad), kd = kp / 20 (N m s/rad).
pub const KP_PER_EFFORT: f64 = 5.0;
pub const KD_PER_KP: f64 = 0.05;

/// Beyond these the simulation has left physics (m, m/s, rad/s): truncate with `diverged`.
const DIVERGED_POSITION: f64 = 100.0;
const DIVERGED_SPEED: f64 = 50.0;
const DIVERGED_RATE: f64 = 200.0;

pub const INFO_KEYS: [&str; 16] = [
    "reward_alive",
    "reward_upright",
    "reward_feet",
    "reward_rest",
    "reward_effort",
    "push_force",
    "pelvis_height",
    "tilt",
    "cylinder_x",
    "cylinder_speed",
    "left_contact",
    "right_contact",
    "normal_force",
    "limit_violation",
    "time",
    "diverged",
];

#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Terms {
    alive: f64,
    upright: f64,
    feet: f64,
    rest: f64,
    effort: f64,
}

impl Terms {
    fn total(&self) -> f64 {
        self.alive + self.upright + self.feet + self.rest + self.effort
    }
}

pub struct CylinderBalance {
    config: CylinderBalanceConfig,
    spec: EnvSpec,
    /// The controller-side model (unscaled); the simulated one is built from it with mass_scale.
    robot: Robot,
    world: World,
    humanoid: Humanoid,
    sensors: Sensors,
    readings: SensorReadings,
    /// The readings and privileged values of the last finite state, kept when the simulation
    /// diverges so that the final observation stays finite.
    last_good: SensorReadings,
    privileged: [f64; OBS_PRIVILEGED],
    last_privileged: [f64; OBS_PRIVILEGED],
    feet_links: [usize; 2],
    q0: Vec<f64>,
    rng: Rng,
    time: f64,
    push_start: f64,
    push_now: f64,
    /// Action-to-target map of position control: q* = mid + a * half.
    mid: Vec<f64>,
    half: Vec<f64>,
    kp: Vec<f64>,
    action: Vec<f64>,
    tau: Vec<f64>,
    applied: Vec<f64>,
    q: Vec<f64>,
    v: Vec<f64>,
    contact: [f64; 2],
    off_time: [f64; 2],
    terms: Terms,
    episode: Episode,
}

impl CylinderBalance {
    pub const ID: &'static str = "geta/CylinderBalance-v0";

    pub fn from_kwargs(kwargs: &[(String, crate::env::ConfigValue)]) -> Result<Self, EnvError> {
        Self::new(CylinderBalanceConfig::from_kwargs(kwargs)?)
    }

    pub fn new(config: CylinderBalanceConfig) -> Result<Self, EnvError> {
        config.validate()?;
        let robot = humanoid(config.feet);
        let q0 = pose::standing_pose(&robot, config.feet, config.cylinder_radius)?;
        let feet_links = [
            robot
                .link_index("l_foot")
                .map_err(|e| EnvError::config("robot", e.to_string()))?,
            robot
                .link_index("r_foot")
                .map_err(|e| EnvError::config("robot", e.to_string()))?,
        ];
        let (world, humanoid) = Self::build_world(&config, &robot, &q0, false)?;
        let n = robot.joints.len();
        let noise = SensorNoise::typical().scaled(config.sensor_noise);
        let sensors = Sensors::new(feet_links, n, &noise, 9.81)?;
        let obs_dim = match config.observe {
            Observe::Sensors => OBS_SENSORS,
            Observe::Privileged => OBS_SENSORS + OBS_PRIVILEGED,
        };
        let (mid, half) = robot
            .joints
            .iter()
            .map(|j| {
                let (lo, hi) = (j.limits.lower, j.limits.upper);
                if lo.is_finite() && hi.is_finite() {
                    (0.5 * (lo + hi), 0.5 * (hi - lo))
                } else {
                    (0.0, std::f64::consts::PI)
                }
            })
            .unzip();
        let kp = humanoid
            .torque_limits()
            .iter()
            .map(|l| KP_PER_EFFORT * l / config.torque_limit_scale)
            .collect();
        let spec = EnvSpec {
            id: Self::ID,
            obs_low: vec![f32::NEG_INFINITY; obs_dim],
            obs_high: vec![f32::INFINITY; obs_dim],
            action_dim: n,
            dt: PHYSICS_DT * config.frame_skip as f64,
            info_keys: INFO_KEYS.to_vec(),
            view: View::ThreeQuarter,
            camera_distance: 4.0,
        };
        let nq = robot.nq;
        let nv = robot.nv;
        Ok(CylinderBalance {
            readings: SensorReadings::new(n),
            last_good: SensorReadings::new(n),
            privileged: [0.0; OBS_PRIVILEGED],
            last_privileged: [0.0; OBS_PRIVILEGED],
            config,
            spec,
            world,
            humanoid,
            sensors,
            feet_links,
            q0,
            rng: Rng::new(0),
            time: 0.0,
            push_start: f64::INFINITY,
            push_now: 0.0,
            mid,
            half,
            kp,
            action: vec![0.0; n],
            tau: vec![0.0; n],
            applied: vec![0.0; n],
            q: vec![0.0; nq],
            v: vec![0.0; nv],
            contact: [0.0; 2],
            off_time: [0.0; 2],
            terms: Terms::default(),
            episode: Episode::NotStarted,
            robot,
        })
    }

    /// The world with the robot at `q` resting on the cylinder, seated by the reset's hold phase
    /// if `seat` (see [`settle`]).
    fn build_world(
        config: &CylinderBalanceConfig,
        robot: &Robot,
        q: &[f64],
        seat: bool,
    ) -> Result<(World, Humanoid), EnvError> {
        let mut world = World::new(&config.world())?;
        let humanoid = Humanoid::build(
            &mut world,
            robot,
            &HumanoidConfig {
                mass_scale: config.mass_scale,
                friction: config.friction,
                joint_damping: 0.0,
                torque_limit_scale: config.torque_limit_scale,
            },
            q,
        )?;
        Self::rest_on_cylinder(&mut world, &humanoid, q)?;
        if seat {
            let steps = (config.settle_time() / PHYSICS_DT).round() as usize;
            settle::settle(&mut world, &humanoid, q, steps, config.torque_limit_scale)?;
        }
        humanoid.set_joint_damping(&mut world, &vec![0.0; humanoid.num_joints()])?;
        if config.control == Control::Position {
            // The servos' D term is rapier's implicit joint damping: stable at any gain, and on the
            // true joint velocity (the P term uses the encoder angles).
            let kd: Vec<f64> = humanoid
                .torque_limits()
                .iter()
                .map(|l| KD_PER_KP * KP_PER_EFFORT * l / config.torque_limit_scale)
                .collect();
            humanoid.set_joint_damping(&mut world, &kd)?;
        }
        Ok((world, humanoid))
    }

    /// Lowers the robot at configuration `q` by the smallest gap between its colliders and the
    /// cylinder. The standing pose puts the geta teeth's sharp edges on the surface; their 2 mm
    /// rounding leaves them 0.6 mm above it, a 10 ms fall that hit the cylinder with ~3x the
    /// robot's weight.
    fn rest_on_cylinder(world: &mut World, humanoid: &Humanoid, q: &[f64]) -> Result<(), EnvError> {
        let cylinder = world
            .cylinder()
            .expect("the env's world has a cylinder")
            .body;
        let physics = &world.physics;
        let parent = |c: ColliderHandle| physics.colliders.get(c).and_then(|c| c.parent());
        let gap = physics
            .narrow_phase
            .contact_pairs()
            .filter(|p| {
                let (a, b) = (parent(p.collider1), parent(p.collider2));
                let robot = |h: Option<RigidBodyHandle>| {
                    h.is_some_and(|h| humanoid.built.bodies.contains(&h))
                };
                (a == Some(cylinder) && robot(b)) || (b == Some(cylinder) && robot(a))
            })
            .flat_map(|p| p.manifolds().iter().flat_map(|m| m.points.iter()))
            .map(|p| p.dist)
            .fold(f64::INFINITY, f64::min);
        if gap > 0.0 && gap.is_finite() {
            let mut lowered = q.to_vec();
            lowered[2] -= gap;
            humanoid.set_state(world, &lowered, &vec![0.0; BASE_NV + humanoid.num_joints()])?;
            world.refresh();
        }
        Ok(())
    }

    pub fn config(&self) -> &CylinderBalanceConfig {
        &self.config
    }

    /// The robot a controller should model: the shipped humanoid with the env's feet and
    /// unscaled masses (the simulator applies `mass_scale` to its own copy only).
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    pub fn cylinder_radius(&self) -> f64 {
        self.config.cylinder_radius
    }

    pub fn feet(&self) -> Feet {
        self.config.feet
    }

    /// The rapier world and the humanoid in it (read-only, for analysis and tests).
    pub fn world(&self) -> &World {
        &self.world
    }

    pub fn humanoid(&self) -> &Humanoid {
        &self.humanoid
    }

    /// The true state of the simulated robot in the robot's `q`/`v` layout.
    pub fn robot_state(&self) -> (&[f64], &[f64]) {
        (&self.q, &self.v)
    }

    /// The latest sensor sample.
    pub fn readings(&self) -> &SensorReadings {
        &self.readings
    }

    /// The initial configuration (before reset noise).
    pub fn initial_configuration(&self) -> &[f64] {
        &self.q0
    }

    /// Time at which this episode's push starts (s).
    pub fn push_start(&self) -> f64 {
        self.push_start
    }

    /// The joint torques applied in the last physics step (N m, after clipping).
    pub fn applied_torques(&self) -> &[f64] {
        &self.applied
    }

    pub(crate) fn cylinder(&self) -> &RigidBody {
        let c = self
            .world
            .cylinder()
            .expect("the env's world has a cylinder");
        &self.world.physics.bodies[c.body]
    }

    pub(crate) fn pelvis_tilt(&self) -> f64 {
        let r = self.world.physics.bodies[self.humanoid.root_body()].rotation();
        (*r * Vector::Z).z.clamp(-1.0, 1.0).acos()
    }

    /// Normal force of each foot (left, right) on the cylinder in the last physics step (N).
    pub(crate) fn contact_forces(&self) -> [f64; 2] {
        self.contact
    }

    /// The push force acting now (N) and the simulated time (s).
    pub(crate) fn push_now(&self) -> f64 {
        self.push_now
    }

    pub(crate) fn time(&self) -> f64 {
        self.time
    }

    /// Position-control torques from the encoder angles.
    fn servo_torques(&mut self) {
        let qj = &self.readings.joint_angles;
        for j in 0..self.tau.len() {
            let target = self.mid[j] + self.action[j] * self.half[j];
            self.tau[j] = self.kp[j] * (target - qj[j]);
        }
    }

    fn diverged(&self) -> bool {
        if !self.q.iter().chain(&self.v).all(|x| x.is_finite()) {
            return true;
        }
        let c = self.cylinder();
        !c.translation().is_finite()
            || self.q[..3].iter().any(|x| x.abs() > DIVERGED_POSITION)
            || self.v[..3].iter().any(|x| x.abs() > DIVERGED_SPEED)
            || self.v[3..].iter().any(|x| x.abs() > DIVERGED_RATE)
            || c.linvel().length() > DIVERGED_SPEED
    }

    fn sense(&mut self) {
        self.humanoid.state(&self.world, &mut self.q, &mut self.v);
        self.sensors.read(
            &self.world,
            &self.humanoid,
            &mut self.rng,
            &mut self.readings,
        );
        let c = self.world.cylinder().expect("cylinder").body;
        for (side, &link) in self.feet_links.iter().enumerate() {
            let (body, _) = self.humanoid.link_body(link);
            let w =
                contact_wrench_between(&self.world.physics, body, c, Vector::ZERO, self.world.dt());
            self.contact[side] = w.normal_force;
        }
        let base = self.humanoid.base_pose(&self.world);
        let (v, _) = self.humanoid.base_velocity(&self.world);
        let c = self.cylinder();
        let r = c.rotation();
        let values = base
            .translation
            .to_array()
            .into_iter()
            .chain(v.to_array())
            .chain(c.translation().to_array())
            .chain([r.x, r.y, r.z, r.w])
            .chain(c.linvel().to_array())
            .chain(c.angvel().to_array());
        for (o, x) in self.privileged.iter_mut().zip(values) {
            *o = x;
        }
    }
}

impl Env for CylinderBalance {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self, seed: Option<u64>) -> Result<(), EnvError> {
        if let Some(s) = seed {
            self.rng = Rng::new(s);
        }
        let mut q = self.q0.clone();
        let s = self.config.reset_noise_scale;
        if s > 0.0 {
            for x in &mut q[crate::model::BASE_NQ..] {
                *x += self.rng.uniform_in(-s, s);
            }
        }
        let (world, humanoid) = Self::build_world(&self.config, &self.robot, &q, true)?;
        self.world = world;
        self.humanoid = humanoid;
        self.time = 0.0;
        self.push_start = self.config.push.draw_start(&mut self.rng);
        self.push_now = 0.0;
        let p = self.config.push;
        if p.force != 0.0 && p.duration > 0.0 {
            let (ux, uy) = self.config.push_direction.unit();
            // At the pelvis centre of mass, the root body's origin (see `Humanoid`). The world's
            // clock has run through the hold phase; the episode's starts now.
            self.world.add_push(Push {
                body: self.humanoid.root_body(),
                local_point: Vector::ZERO,
                force: Vector::new(ux, uy, 0.0) * p.force,
                start: self.world.time() + self.push_start,
                duration: p.duration,
            })?;
        }
        self.sensors.reset(&mut self.rng);
        self.action.fill(0.0);
        self.applied.fill(0.0);
        self.off_time = [0.0; 2];
        self.terms = Terms::default();
        self.sense();
        self.episode = Episode::Running;
        Ok(())
    }

    fn step(&mut self, action: &[f64]) -> Result<StepOutcome, EnvError> {
        self.episode.ensure_running()?;
        validate_action(action, &mut self.action)?;
        let limits = self.humanoid.torque_limits();
        if self.config.control == Control::Torque {
            for ((t, a), l) in self.tau.iter_mut().zip(&self.action).zip(limits) {
                *t = a * l;
            }
        }
        for _ in 0..self.config.frame_skip {
            self.last_good.clone_from(&self.readings);
            self.last_privileged = self.privileged;
            if self.config.control == Control::Position {
                self.servo_torques();
            }
            self.humanoid
                .apply_torques(&mut self.world, &self.tau, &mut self.applied)?;
            self.world.step();
            self.time += PHYSICS_DT;
            self.sense();
            if self.diverged() {
                break;
            }
            let dt = PHYSICS_DT;
            for side in 0..2 {
                self.off_time[side] = if self.contact[side] > 0.0 {
                    0.0
                } else {
                    self.off_time[side] + dt
                };
            }
        }
        let p = self.config.push;
        self.push_now = if self.time + 1e-9 >= self.push_start
            && self.time + 1e-9 < self.push_start + p.duration
        {
            p.force
        } else {
            0.0
        };
        if self.diverged() {
            std::mem::swap(&mut self.readings, &mut self.last_good);
            self.privileged = self.last_privileged;
            self.episode = Episode::Diverged;
            self.terms = Terms::default();
            return Ok(StepOutcome {
                reward: 0.0,
                terminated: false,
                truncated: true,
            });
        }
        let tilt = self.pelvis_tilt();
        let c = self.cylinder();
        let (cx, spin) = (c.translation().x, c.angvel().y);
        let fallen =
            tilt > self.config.fall_angle || self.q[2] < self.q0[2] - self.config.fall_height;
        let foot_off = self.off_time.iter().any(|&t| t > self.config.foot_off_time);
        let travelled = cx.abs() > self.config.max_cylinder_travel;
        let terminated = fallen || foot_off || travelled;
        let w = &self.config.rewards;
        let off = self.contact.iter().filter(|&&f| f <= 0.0).count() as f64;
        self.terms = Terms {
            alive: w.healthy_reward,
            upright: -w.upright_weight * tilt * tilt,
            feet: -self.config.feet_weight * 0.5 * off,
            rest: -w.rest_weight * spin * spin,
            effort: -w.effort_weight * self.action.iter().map(|a| a * a).sum::<f64>(),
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
        self.readings.write(&mut out[..OBS_SENSORS]);
        if self.config.observe == Observe::Privileged {
            for (o, x) in out[OBS_SENSORS..].iter_mut().zip(&self.privileged) {
                *o = *x as f32;
            }
        }
    }

    fn info(&self, out: &mut [f64]) {
        let c = self.cylinder();
        let diverged = self.episode == Episode::Diverged;
        let values = [
            self.terms.alive,
            self.terms.upright,
            self.terms.feet,
            self.terms.rest,
            self.terms.effort,
            self.push_now,
            self.q[2],
            self.pelvis_tilt(),
            c.translation().x,
            c.angvel().y,
            f64::from(u8::from(self.contact[0] > 0.0)),
            f64::from(u8::from(self.contact[1] > 0.0)),
            self.contact[0] + self.contact[1],
            self.humanoid
                .limit_violation(&self.q[crate::model::BASE_NQ..]),
            self.time,
            f64::from(u8::from(diverged)),
        ];
        out.copy_from_slice(&values);
    }

    fn draw(&self, scene: &mut Scene) -> Point3<f64> {
        let (ux, uy) = self.config.push_direction.unit();
        scene::draw(
            scene,
            &self.world,
            &self.humanoid,
            self.feet_links.map(|l| self.humanoid.link_body(l).0),
            self.push_now,
            Vector::new(ux, uy, 0.0),
        )
    }
}
