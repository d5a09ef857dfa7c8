//! Configuration of `geta/MocapTrack-v0`: every field is a kwarg.

use crate::env::{require_non_negative, require_positive, ConfigValue, Configure, EnvError};
use crate::envs::cylinder_balance::{Control, POSITION_SUBSTEPS, TORQUE_CONTACT, TORQUE_SUBSTEPS};
use crate::sim::rapier::ContactSoftness;

/// Where an episode starts in the clip.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Start {
    /// Reference state initialization: a uniformly random time of the clip.
    Random,
    /// Its first frame.
    Beginning,
}

/// What the observation's robot part holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Observe {
    /// The true state `q[2..]`, `v` (robot layout).
    State,
    /// The 72 sensor readings of `CylinderBalance-v0`.
    Sensors,
}

/// Weights of the reward terms (they sum to 1 by default, so a perfect tracker earns 1 a step).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackingWeights {
    pub pose: f64,
    pub velocity: f64,
    pub end_effector: f64,
    pub root: f64,
    pub com: f64,
}

impl Default for TrackingWeights {
    /// DeepMimic's pose / velocity / end-effector / centre-of-mass split (0.65, 0.1, 0.15, 0.1),
    /// with its root-in-pose share made a term of its own.
    fn default() -> Self {
        TrackingWeights {
            pose: 0.5,
            velocity: 0.1,
            end_effector: 0.15,
            root: 0.15,
            com: 0.1,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct MocapTrackConfig {
    /// A shipped clip name or a path to a `.bvh`, `.amc` (with its `.asf`) or DeepMimic file.
    pub clip: String,
    /// `"geta"` (the shipped humanoid, flat feet), `"geta_feet"` (geta feet) or a URDF path whose
    /// links carry the humanoid's names.
    pub robot: String,
    pub start: Start,
    pub end_on_fall: bool,
    pub control: Control,
    pub observe: Observe,
    pub frame_skip: usize,
    /// Solver substeps; `None` for the control mode's default (as `CylinderBalance-v0`'s:
    /// 6 under torque control, 1 under position control).
    pub substeps: Option<usize>,
    /// Natural frequency (Hz) and damping ratio of the robot's contacts with the floor; `None`
    /// for the control mode's default (`CylinderBalance-v0`'s torque contacts, 150 Hz, under
    /// torque control; rapier's floor default, 60 Hz, under position control; ratio 10).
    pub contact_frequency: Option<f64>,
    pub contact_damping_ratio: Option<f64>,
    /// Coulomb friction of the robot's colliders (the floor's is 1).
    pub friction: f64,
    pub sensor_noise: f64,
    /// Reference frames in the observation, `future_dt` apart after the current time.
    pub future_frames: usize,
    pub future_dt: f64,
    /// Termination when the mean position error of the root and end effectors exceeds it (m).
    pub max_pose_error: f64,
    pub weights: TrackingWeights,
    /// Draw the reference pose as a translucent ghost over the robot (default true).
    pub render_ghost: bool,
    /// Run the retargeted clip through the balance filter ([`crate::mocap::balance`]), so the
    /// reference's centre of pressure stays in its support (default true; false tracks the
    /// kinematic retarget).
    pub balance_reference: bool,
}

impl Default for MocapTrackConfig {
    fn default() -> Self {
        MocapTrackConfig {
            clip: "cmu_02_05".into(),
            robot: "geta".into(),
            start: Start::Random,
            end_on_fall: true,
            control: Control::Torque,
            observe: Observe::State,
            frame_skip: 1,
            substeps: None,
            contact_frequency: None,
            contact_damping_ratio: None,
            friction: 1.0,
            sensor_noise: 0.0,
            future_frames: 2,
            future_dt: 1.0 / 30.0,
            max_pose_error: 0.5,
            weights: TrackingWeights::default(),
            render_ghost: true,
            balance_reference: true,
        }
    }
}

impl MocapTrackConfig {
    /// Solver substeps per physics step.
    pub fn substeps(&self) -> usize {
        self.substeps.unwrap_or(match self.control {
            Control::Torque => TORQUE_SUBSTEPS,
            Control::Position => POSITION_SUBSTEPS,
        })
    }

    /// Softness of the robot's contacts with the floor. Under torque control rapier's floor
    /// default let a foot carrying the robot sink 24 mm (cmu_05_12's single support); the
    /// cylinder env's torque contacts hold it to 3 mm, and the tracker went on from 1.50 s to
    /// 7.97 s on that clip (median of five frictions) and from 6.86 s to 11.96 s on cmu_02_05.
    pub fn contact(&self) -> ContactSoftness {
        let default = match self.control {
            Control::Torque => TORQUE_CONTACT,
            Control::Position => ContactSoftness::RAPIER_STATIC_DEFAULT,
        };
        ContactSoftness {
            natural_frequency: self.contact_frequency.unwrap_or(default.natural_frequency),
            damping_ratio: self.contact_damping_ratio.unwrap_or(default.damping_ratio),
        }
    }
}

fn choice<T: Copy>(key: &str, value: &ConfigValue, options: &[(&str, T)]) -> Result<T, EnvError> {
    let s = value.as_str(key)?;
    options
        .iter()
        .find(|(name, _)| *name == s)
        .map(|(_, v)| *v)
        .ok_or_else(|| {
            let names: Vec<String> = options.iter().map(|(n, _)| format!("{n:?}")).collect();
            EnvError::config(
                key,
                format!("must be one of {}, got {s:?}", names.join(", ")),
            )
        })
}

impl Configure for MocapTrackConfig {
    const KEYS: &'static [&'static str] = &[
        "clip",
        "robot",
        "start",
        "end_on_fall",
        "control",
        "observe",
        "frame_skip",
        "substeps",
        "contact_frequency",
        "contact_damping_ratio",
        "friction",
        "sensor_noise",
        "future_frames",
        "future_dt",
        "max_pose_error",
        "pose_weight",
        "velocity_weight",
        "end_effector_weight",
        "root_weight",
        "com_weight",
        "render_ghost",
        "balance_reference",
    ];

    fn set(&mut self, key: &str, value: &ConfigValue) -> Result<(), EnvError> {
        match key {
            "clip" => self.clip = value.as_str(key)?.to_string(),
            "robot" => self.robot = value.as_str(key)?.to_string(),
            "start" => {
                self.start = choice(
                    key,
                    value,
                    &[("random", Start::Random), ("beginning", Start::Beginning)],
                )?
            }
            "end_on_fall" => self.end_on_fall = value.as_bool(key)?,
            "balance_reference" => self.balance_reference = value.as_bool(key)?,
            "control" => {
                self.control = choice(
                    key,
                    value,
                    &[("torque", Control::Torque), ("position", Control::Position)],
                )?
            }
            "observe" => {
                self.observe = choice(
                    key,
                    value,
                    &[("state", Observe::State), ("sensors", Observe::Sensors)],
                )?
            }
            "frame_skip" => self.frame_skip = super::super::positive_count(key, value)?,
            "substeps" => self.substeps = Some(super::super::positive_count(key, value)?),
            "contact_frequency" => self.contact_frequency = Some(value.as_f64(key)?),
            "contact_damping_ratio" => self.contact_damping_ratio = Some(value.as_f64(key)?),
            "friction" => self.friction = value.as_f64(key)?,
            "sensor_noise" => self.sensor_noise = value.as_f64(key)?,
            "future_frames" => match value {
                ConfigValue::Int(n) if (0..=10).contains(n) => self.future_frames = *n as usize,
                _ => {
                    return Err(EnvError::config(
                        key,
                        format!("must be an integer in 0..=10, got {value}"),
                    ))
                }
            },
            "future_dt" => self.future_dt = value.as_f64(key)?,
            "max_pose_error" => self.max_pose_error = value.as_f64(key)?,
            "pose_weight" => self.weights.pose = value.as_f64(key)?,
            "velocity_weight" => self.weights.velocity = value.as_f64(key)?,
            "end_effector_weight" => self.weights.end_effector = value.as_f64(key)?,
            "root_weight" => self.weights.root = value.as_f64(key)?,
            "com_weight" => self.weights.com = value.as_f64(key)?,
            "render_ghost" => self.render_ghost = value.as_bool(key)?,
            _ => return Err(Self::unknown(key)),
        }
        Ok(())
    }

    fn validate(&self) -> Result<(), EnvError> {
        if self.clip.is_empty() {
            return Err(EnvError::config(
                "clip",
                "must name a shipped clip or a file",
            ));
        }
        require_non_negative("friction", self.friction)?;
        let contact = self.contact();
        require_positive("contact_frequency", contact.natural_frequency)?;
        require_positive("contact_damping_ratio", contact.damping_ratio)?;
        require_non_negative("sensor_noise", self.sensor_noise)?;
        require_positive("future_dt", self.future_dt)?;
        require_positive("max_pose_error", self.max_pose_error)?;
        let w = &self.weights;
        require_non_negative("pose_weight", w.pose)?;
        require_non_negative("velocity_weight", w.velocity)?;
        require_non_negative("end_effector_weight", w.end_effector)?;
        require_non_negative("root_weight", w.root)?;
        require_non_negative("com_weight", w.com)
    }
}
