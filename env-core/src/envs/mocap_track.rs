//! `geta/MocapTrack-v0`: the full-body humanoid on flat ground tracking a retargeted motion-capture
//! clip (issue 5).
//!
//! # World
//! [`crate::sim::rapier::FlatGround`]: the cylinder env's humanoid multibody, torque-pair
//! actuation, PD servos and sensor suite on a half-space floor (2 ms physics steps). Substeps and
//! contact softness follow the cylinder env's per-control defaults (torque: 6 substeps, 150 Hz;
//! position: 1 substep, rapier's 60 Hz floor contact), for the same reason: under rapier's soft
//! floor a torque-controlled foot carrying the robot sank 24 mm (see
//! [`MocapTrackConfig::contact`]).
//! The clip is retargeted ([`crate::mocap::retarget`] with [`JointMap::geta`], and by default
//! the balance filter of [`crate::mocap::balance`]) into a [`Reference`] `q_ref(t)`, `v_ref(t)`,
//! with contact states, once per process for each clip, robot and `balance_reference`.
//!
//! # Episode
//! A reset puts the robot exactly in the reference state (`q_ref`, `v_ref`) at the start time (0,
//! or uniform in the clip minus its last 0.1 s: reference state initialization); the reference
//! time then advances with the simulation. Reward terms are DeepMimic's exponentials of the
//! tracking errors (see [`Terms`]); the episode terminates on a fall (a robot body other than
//! the feet presses on the floor, when `end_on_fall`) or when the mean position error of the root
//! and the end effectors exceeds `max_pose_error`, and is truncated at the end of the clip.

mod config;
mod references;
mod scene;

pub use config::{MocapTrackConfig, Observe as TrackObserve, Start, TrackingWeights};

#[cfg(test)]
mod tests;

use std::sync::Arc;

use nalgebra::{Point3, UnitQuaternion, Vector3};
use rapier3d_f64::prelude::RigidBodyHandle;

use super::cylinder_balance::{
    Control, KD_PER_KP, KP_PER_EFFORT, MASS_MATRIX_INTERVAL, OBS_SENSORS,
};
use crate::dynamics::{center_of_mass, forward_kinematics, link_pose, Data};
use crate::env::{validate_action, Configure, Env, EnvError, EnvSpec, Episode, StepOutcome};
use crate::mocap::{self, ContactState, JointMap, Reference, RetargetOptions};
use crate::model::humanoid::{humanoid, Feet};
use crate::model::{Robot, BASE_NQ, BASE_NV};
use crate::render::{Scene, View};
use crate::rng::Rng;
use crate::sensors::{SensorNoise, SensorReadings, Sensors};
use crate::sim::rapier::{FlatGround, FlatGroundConfig, HumanoidConfig};

/// Physics step (s).
pub const PHYSICS_DT: f64 = 0.002;
/// The end effectors of the end-effector reward and the pose error.
pub const END_EFFECTORS: [&str; 4] = ["l_hand", "r_hand", "l_foot", "r_foot"];
/// Error scales of the reward terms (DeepMimic's for pose, velocity, end effectors and centre of
/// mass; the root term weighs 1 rad of orientation error like 0.3 m of position error).
pub const POSE_SCALE: f64 = 2.0;
pub const VELOCITY_SCALE: f64 = 0.1;
pub const END_EFFECTOR_SCALE: f64 = 40.0;
pub const ROOT_SCALE: f64 = 20.0;
pub const ROOT_ANGLE_WEIGHT: f64 = 0.1;
pub const COM_SCALE: f64 = 10.0;
/// A random start leaves at least this much of the clip (s).
const MIN_REMAINING: f64 = 0.1;
const DIVERGED_POSITION: f64 = 100.0;
const DIVERGED_SPEED: f64 = 50.0;

pub const INFO_KEYS: [&str; 18] = [
    "reward_pose",
    "reward_velocity",
    "reward_end_effector",
    "reward_root",
    "reward_com",
    "phase",
    "time",
    "reference_time",
    "joint_error",
    "root_error",
    "pose_error",
    "fallen",
    "left_contact",
    "right_contact",
    "reference_left_contact",
    "reference_right_contact",
    "limit_violation",
    "diverged",
];

/// One step's weighted reward terms; the reward is their sum.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Terms {
    pub pose: f64,
    pub velocity: f64,
    pub end_effector: f64,
    pub root: f64,
    pub com: f64,
}

impl Terms {
    pub fn total(&self) -> f64 {
        self.pose + self.velocity + self.end_effector + self.root + self.com
    }
}

/// Tracking errors of one state against the reference.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Errors {
    /// Σ (q_j − q̂_j)² over the joints (rad²) and Σ (q̇_j − q̂̇_j)² ((rad/s)²).
    pub pose_sq: f64,
    pub velocity_sq: f64,
    /// Σ ‖p_e − p̂_e‖² over [`END_EFFECTORS`] (m²).
    pub end_effector_sq: f64,
    /// Root position error (m) and orientation error (rad).
    pub root_position: f64,
    pub root_angle: f64,
    /// Centre-of-mass error (m).
    pub com: f64,
    /// Mean position error of the root and the end effectors (m).
    pub mean_position: f64,
}

pub struct MocapTrack {
    config: MocapTrackConfig,
    spec: EnvSpec,
    robot: Robot,
    reference: Arc<Reference>,
    ground: FlatGround,
    sensors: Sensors,
    readings: SensorReadings,
    data: Data,
    ref_data: Data,
    feet_links: [usize; 2],
    feet_bodies: [RigidBodyHandle; 2],
    effectors: [usize; 4],
    rng: Rng,
    start_time: f64,
    time: f64,
    mid: Vec<f64>,
    half: Vec<f64>,
    kp: Vec<f64>,
    action: Vec<f64>,
    tau: Vec<f64>,
    applied: Vec<f64>,
    q: Vec<f64>,
    v: Vec<f64>,
    q_ref: Vec<f64>,
    v_ref: Vec<f64>,
    a_ref: Vec<f64>,
    contact: [bool; 2],
    fallen: bool,
    errors: Errors,
    terms: Terms,
    episode: Episode,
    diverged: bool,
}

/// The robot of the `robot` kwarg: `"geta"` (flat feet), `"geta_feet"` or a URDF path.
pub fn load_robot(name: &str) -> Result<Robot, EnvError> {
    match name {
        "geta" => Ok(humanoid(Feet::Flat)),
        "geta_feet" => Ok(humanoid(Feet::Geta)),
        path => Robot::from_urdf_file(path).map_err(|e| {
            EnvError::config(
                "robot",
                format!("must be \"geta\", \"geta_feet\" or a URDF path: {e}"),
            )
        }),
    }
}

/// The motion of the `clip` kwarg: a shipped clip by name, else a file.
fn load_clip(clip: &str) -> Result<mocap::Motion, EnvError> {
    let result = if mocap::clips::names().any(|n| n == clip) {
        mocap::clips::load(clip)
    } else if std::path::Path::new(clip).exists() {
        mocap::load(std::path::Path::new(clip))
    } else {
        return Err(EnvError::config(
            "clip",
            format!(
                "{clip:?} is neither a shipped clip ({}) nor an existing file",
                mocap::clips::names().collect::<Vec<_>>().join(", ")
            ),
        ));
    };
    result.map_err(|e| EnvError::config("clip", e.to_string()))
}

fn rotation(q: &[f64]) -> UnitQuaternion<f64> {
    UnitQuaternion::new_normalize(nalgebra::Quaternion::new(q[6], q[3], q[4], q[5]))
}

impl MocapTrack {
    pub const ID: &'static str = "geta/MocapTrack-v0";

    pub fn from_kwargs(kwargs: &[(String, crate::env::ConfigValue)]) -> Result<Self, EnvError> {
        Self::new(MocapTrackConfig::from_kwargs(kwargs)?)
    }

    pub fn new(config: MocapTrackConfig) -> Result<Self, EnvError> {
        config.validate()?;
        let robot = load_robot(&config.robot)?;
        let reference = references::shared(&config, || {
            let options = RetargetOptions {
                balance: config
                    .balance_reference
                    .then(mocap::BalanceOptions::default),
                ..RetargetOptions::default()
            };
            mocap::retarget(
                &load_clip(&config.clip)?,
                &robot,
                &JointMap::geta(),
                &options,
            )
            .map_err(|e| EnvError::config("clip", e.to_string()))
        })?;
        let link = |name: &str| {
            robot
                .link_index(name)
                .map_err(|e| EnvError::config("robot", e.to_string()))
        };
        let feet_links = [link("l_foot")?, link("r_foot")?];
        let effectors = [
            link(END_EFFECTORS[0])?,
            link(END_EFFECTORS[1])?,
            link(END_EFFECTORS[2])?,
            link(END_EFFECTORS[3])?,
        ];
        let (q0, _, _) = reference.frame(0);
        let ground = Self::build(&config, &robot, q0)?;
        let n = robot.joints.len();
        let noise = SensorNoise::typical().scaled(config.sensor_noise);
        let sensors = Sensors::new(feet_links, n, &noise, 9.81)?;
        let robot_part = match config.observe {
            TrackObserve::State => robot.nq - 2 + robot.nv,
            TrackObserve::Sensors => OBS_SENSORS,
        };
        let obs_dim = robot_part + 1 + config.future_frames * robot.nq;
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
        let kp = ground
            .humanoid
            .torque_limits()
            .iter()
            .map(|l| KP_PER_EFFORT * l)
            .collect();
        let feet_bodies = feet_links.map(|l| ground.humanoid.link_body(l).0);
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
        let (nq, nv) = (robot.nq, robot.nv);
        Ok(MocapTrack {
            readings: SensorReadings::new(n),
            data: Data::new(&robot),
            ref_data: Data::new(&robot),
            config,
            spec,
            reference,
            ground,
            sensors,
            feet_links,
            feet_bodies,
            effectors,
            rng: Rng::new(0),
            start_time: 0.0,
            time: 0.0,
            mid,
            half,
            kp,
            action: vec![0.0; n],
            tau: vec![0.0; n],
            applied: vec![0.0; n],
            q: vec![0.0; nq],
            v: vec![0.0; nv],
            q_ref: vec![0.0; nq],
            v_ref: vec![0.0; nv],
            a_ref: vec![0.0; nv],
            contact: [false; 2],
            fallen: false,
            errors: Errors::default(),
            terms: Terms::default(),
            episode: Episode::NotStarted,
            diverged: false,
            robot,
        })
    }

    fn build(config: &MocapTrackConfig, robot: &Robot, q: &[f64]) -> Result<FlatGround, EnvError> {
        let mut ground = FlatGround::new(
            robot,
            &FlatGroundConfig {
                dt: PHYSICS_DT,
                substeps: config.substeps(),
                floor_friction: 1.0,
                contact_softness: config.contact(),
                mass_matrix_interval: MASS_MATRIX_INTERVAL,
                humanoid: HumanoidConfig {
                    friction: config.friction,
                    ..HumanoidConfig::default()
                },
            },
            q,
        )?;
        if config.control == Control::Position {
            // As in CylinderBalance-v0: the servos' D term is rapier's implicit joint damping.
            let kd: Vec<f64> = ground
                .humanoid
                .torque_limits()
                .iter()
                .map(|l| KD_PER_KP * KP_PER_EFFORT * l)
                .collect();
            ground.humanoid.set_joint_damping(&mut ground.world, &kd)?;
        }
        Ok(ground)
    }

    pub fn config(&self) -> &MocapTrackConfig {
        &self.config
    }

    /// The robot a controller should model (the simulated one, unscaled).
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The retargeted reference the robot tracks.
    pub fn reference(&self) -> &Reference {
        &self.reference
    }

    /// The world and robot (read-only).
    pub fn ground(&self) -> &FlatGround {
        &self.ground
    }

    /// Simulated robot's true state (robot layout).
    pub fn robot_state(&self) -> (&[f64], &[f64]) {
        (&self.q, &self.v)
    }

    /// The reference time now (s).
    pub fn reference_time(&self) -> f64 {
        self.start_time + self.time
    }

    /// The joint torques applied in the last physics step (N m, after clipping).
    pub fn applied_torques(&self) -> &[f64] {
        &self.applied
    }

    /// The latest errors against the reference.
    pub fn errors(&self) -> &Errors {
        &self.errors
    }

    fn sense(&mut self) {
        self.ground.state(&mut self.q, &mut self.v);
        self.sensors.read(
            &self.ground.world,
            &self.ground.humanoid,
            &mut self.rng,
            &mut self.readings,
        );
        let t = self.reference_time();
        self.reference
            .sample_into(t, &mut self.q_ref, &mut self.v_ref, &mut self.a_ref);
        for (side, &link) in self.feet_links.iter().enumerate() {
            self.contact[side] = self.ground.touches_floor(link);
        }
        let feet = self.feet_bodies;
        self.fallen = self.ground.bodies_on_floor().any(|b| !feet.contains(&b));
        self.errors = self.tracking_errors();
    }

    fn tracking_errors(&mut self) -> Errors {
        let (q, v, qr, vr) = (&self.q, &self.v, &self.q_ref, &self.v_ref);
        let sq = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>();
        let pose_sq = sq(&q[BASE_NQ..], &qr[BASE_NQ..]);
        let velocity_sq = sq(&v[BASE_NV..], &vr[BASE_NV..]);
        let com = center_of_mass(&self.robot, &mut self.data, q);
        let com_ref = center_of_mass(&self.robot, &mut self.ref_data, qr);
        forward_kinematics(&self.robot, &mut self.data, q);
        forward_kinematics(&self.robot, &mut self.ref_data, qr);
        let root_position =
            (Vector3::new(q[0], q[1], q[2]) - Vector3::new(qr[0], qr[1], qr[2])).norm();
        let mut end_effector_sq = 0.0;
        let mut sum = root_position;
        for &e in &self.effectors {
            let d = link_pose(&self.robot, &self.data, e).translation
                - link_pose(&self.robot, &self.ref_data, e).translation;
            end_effector_sq += d.norm_squared();
            sum += d.norm();
        }
        Errors {
            pose_sq,
            velocity_sq,
            end_effector_sq,
            root_position,
            root_angle: rotation(q).angle_to(&rotation(qr)),
            com: (com - com_ref).norm(),
            mean_position: sum / (1 + self.effectors.len()) as f64,
        }
    }

    fn servo_torques(&mut self) {
        let qj = &self.readings.joint_angles;
        for j in 0..self.tau.len() {
            let target = self.mid[j] + self.action[j] * self.half[j];
            self.tau[j] = self.kp[j] * (target - qj[j]);
        }
    }

    fn diverged(&self) -> bool {
        !self.q.iter().chain(&self.v).all(|x| x.is_finite())
            || self.q[..3].iter().any(|x| x.abs() > DIVERGED_POSITION)
            || self.v[..3].iter().any(|x| x.abs() > DIVERGED_SPEED)
    }

    /// The reference frame `k` steps of `future_dt` ahead, relative to the robot's horizontal
    /// position, into `out` (`nq` values).
    fn write_future(&self, k: usize, out: &mut [f32]) {
        let t = self.reference_time() + (k + 1) as f64 * self.config.future_dt;
        let (q, _, _) = self.reference.sample(t);
        for (i, (o, x)) in out.iter_mut().zip(&q).enumerate() {
            *o = if i < 2 {
                (x - self.q[i]) as f32
            } else {
                *x as f32
            };
        }
    }
}

impl Env for MocapTrack {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self, seed: Option<u64>) -> Result<(), EnvError> {
        if let Some(s) = seed {
            self.rng = Rng::new(s);
        }
        let d = self.reference.duration();
        self.start_time = match self.config.start {
            Start::Beginning => 0.0,
            Start::Random => self.rng.uniform_in(0.0, (d - MIN_REMAINING).max(0.0)),
        };
        self.time = 0.0;
        let (mut q, mut v, mut a) = (self.q_ref.clone(), self.v_ref.clone(), self.a_ref.clone());
        self.reference
            .sample_into(self.start_time, &mut q, &mut v, &mut a);
        self.ground = Self::build(&self.config, &self.robot, &q)?;
        self.ground.set_state(&q, &v)?;
        self.feet_bodies = self.feet_links.map(|l| self.ground.humanoid.link_body(l).0);
        self.sensors.reset(&mut self.rng);
        self.action.fill(0.0);
        self.applied.fill(0.0);
        self.terms = Terms::default();
        self.diverged = false;
        self.sense();
        self.episode = Episode::Running;
        Ok(())
    }

    fn step(&mut self, action: &[f64]) -> Result<StepOutcome, EnvError> {
        self.episode.ensure_running()?;
        validate_action(action, &mut self.action)?;
        if self.config.control == Control::Torque {
            let limits = self.ground.humanoid.torque_limits();
            for ((t, a), l) in self.tau.iter_mut().zip(&self.action).zip(limits) {
                *t = a * l;
            }
        }
        let q_good = self.q.clone();
        let v_good = self.v.clone();
        for _ in 0..self.config.frame_skip {
            if self.config.control == Control::Position {
                self.servo_torques();
            }
            self.ground.step(&self.tau, &mut self.applied)?;
            self.time += PHYSICS_DT;
            self.sense();
            if self.diverged() {
                break;
            }
        }
        if self.diverged() {
            // Keep the last finite state for the final observation.
            self.q = q_good;
            self.v = v_good;
            self.diverged = true;
            self.episode = Episode::Truncated;
            self.terms = Terms::default();
            return Ok(StepOutcome {
                reward: 0.0,
                terminated: false,
                truncated: true,
            });
        }
        let (w, e) = (&self.config.weights, &self.errors);
        self.terms = Terms {
            pose: w.pose * (-POSE_SCALE * e.pose_sq).exp(),
            velocity: w.velocity * (-VELOCITY_SCALE * e.velocity_sq).exp(),
            end_effector: w.end_effector * (-END_EFFECTOR_SCALE * e.end_effector_sq).exp(),
            root: w.root
                * (-ROOT_SCALE
                    * (e.root_position.powi(2) + ROOT_ANGLE_WEIGHT * e.root_angle.powi(2)))
                .exp(),
            com: w.com * (-COM_SCALE * e.com.powi(2)).exp(),
        };
        let terminated = (self.config.end_on_fall && self.fallen)
            || e.mean_position > self.config.max_pose_error;
        let truncated = !terminated && self.reference_time() >= self.reference.duration() - 1e-9;
        if terminated {
            self.episode = Episode::Terminated;
        } else if truncated {
            self.episode = Episode::Truncated;
        }
        Ok(StepOutcome {
            reward: self.terms.total(),
            terminated,
            truncated,
        })
    }

    fn observe(&self, out: &mut [f32]) {
        let robot_part = match self.config.observe {
            TrackObserve::State => {
                let (q, v) = (&self.q[2..], &self.v[..]);
                for (o, x) in out.iter_mut().zip(q.iter().chain(v)) {
                    *o = *x as f32;
                }
                q.len() + v.len()
            }
            TrackObserve::Sensors => {
                self.readings.write(&mut out[..OBS_SENSORS]);
                OBS_SENSORS
            }
        };
        let d = self.reference.duration();
        out[robot_part] = if d > 0.0 {
            (self.reference_time() / d).clamp(0.0, 1.0) as f32
        } else {
            1.0
        };
        let nq = self.robot.nq;
        for k in 0..self.config.future_frames {
            let start = robot_part + 1 + k * nq;
            self.write_future(k, &mut out[start..start + nq]);
        }
    }

    fn info(&self, out: &mut [f64]) {
        let d = self.reference.duration();
        let t = self.reference_time();
        let contacts = self.reference.contacts(t);
        let planted = |i: usize| f64::from(u8::from(contacts.get(i) != Some(&ContactState::None)));
        let flag = |b: bool| f64::from(u8::from(b));
        let n = self.robot.joints.len() as f64;
        let values = [
            self.terms.pose,
            self.terms.velocity,
            self.terms.end_effector,
            self.terms.root,
            self.terms.com,
            if d > 0.0 {
                (t / d).clamp(0.0, 1.0)
            } else {
                1.0
            },
            self.time,
            t,
            (self.errors.pose_sq / n).sqrt(),
            self.errors.root_position,
            self.errors.mean_position,
            flag(self.fallen),
            flag(self.contact[0]),
            flag(self.contact[1]),
            planted(0),
            planted(1),
            self.ground
                .humanoid
                .limit_violation(&self.q[crate::model::BASE_NQ..]),
            flag(self.diverged),
        ];
        out.copy_from_slice(&values);
    }

    fn draw(&self, scene: &mut Scene) -> Point3<f64> {
        let target = super::cylinder_balance::scene::draw(
            scene,
            &self.ground.world,
            &self.ground.humanoid,
            self.feet_bodies,
            0.0,
            rapier3d_f64::prelude::Vector::X,
        );
        if self.config.render_ghost {
            scene::ghost(scene, &self.robot, &self.q_ref);
        }
        target
    }
}
