//! Configuration of `geta/CylinderBalance-v0`: every field is a kwarg.

use crate::env::{require_non_negative, require_positive, ConfigValue, Configure, EnvError};
use crate::envs::push::PushConfig;
use crate::envs::reward::RewardWeights;
use crate::model::humanoid::Feet;
use crate::sim::rapier::{ContactSoftness, CylinderConfig, WorldConfig};

/// Joint torques, or joint position targets tracked by PD servos.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    Torque,
    Position,
}

/// What the observation holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Observe {
    /// The 72 sensor values a real robot has.
    Sensors,
    /// The sensors plus 19 values of the true pelvis and cylinder state.
    Privileged,
}

/// Horizontal direction of the hip push.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PushDirection {
    /// +x, the rolling direction.
    Sagittal,
    /// +y, along the cylinder axis.
    Frontal,
    /// Angle (rad) about +z from +x.
    Angle(f64),
}

impl PushDirection {
    /// Unit horizontal vector (x, y).
    pub fn unit(&self) -> (f64, f64) {
        match *self {
            PushDirection::Sagittal => (1.0, 0.0),
            PushDirection::Frontal => (0.0, 1.0),
            PushDirection::Angle(a) => (a.cos(), a.sin()),
        }
    }
}

/// Default physics step (s): one step per env step at 500 Hz.
pub const PHYSICS_DT: f64 = 0.002;
/// Solver substeps between rebuilds of the robot's mass matrix (`WorldConfig::mass_matrix_interval`):
/// torque control's 6 substeps build it twice per step instead of six times. Measured with
/// `FullBodyBalance` (`geta_torque_seeds`, seeds 0-19, 20 s; survived / cylinder below 0.01 rad/s
/// within 10 s of the push): geta 40 N at 1: 20/20, 20/20; at 3: 20/20, 19/20; at 6: 20/20, 16/20;
/// flat 20 N at 3 and at 6: 18/20 (as at 1). Position control (1 substep) is not affected.
pub const MASS_MATRIX_INTERVAL: usize = 3;

/// Default solver substeps and softness of every contact (feet on the cylinder, cylinder on the
/// floor) under torque control, and under position control (see the env's module docs for the
/// measurements: the torque loop needs stiff contacts, the servos hold only on soft ones).
pub const TORQUE_SUBSTEPS: usize = 6;
pub const TORQUE_CONTACT: ContactSoftness = ContactSoftness {
    natural_frequency: 150.0,
    damping_ratio: 10.0,
};
/// Default hold phase of reset for flat feet (s), and the bound of the kwarg (see
/// `CylinderBalanceConfig::settle_time`).
pub const SETTLE_TIME: f64 = 0.1;
pub const MAX_SETTLE_TIME: f64 = 1.0;
pub const POSITION_SUBSTEPS: usize = 1;
pub const POSITION_CONTACT: ContactSoftness = ContactSoftness::RAPIER_DEFAULT;

#[derive(Clone, Debug, PartialEq)]
pub struct CylinderBalanceConfig {
    pub feet: Feet,
    pub cylinder_radius: f64,
    pub cylinder_mass: f64,
    /// Coulomb friction of the cylinder and the robot's colliders.
    pub friction: f64,
    pub push: PushConfig,
    pub push_direction: PushDirection,
    /// Scale of [`crate::sensors::SensorNoise::typical`]; 0 for exact sensors.
    pub sensor_noise: f64,
    /// Factor on the simulated robot's link masses and inertias (not on [`super::CylinderBalance::robot`]).
    pub mass_scale: f64,
    pub control: Control,
    /// Physics steps per env step.
    pub frame_skip: usize,
    /// Solver substeps; `None` for the control mode's default ([`TORQUE_SUBSTEPS`],
    /// [`POSITION_SUBSTEPS`]).
    pub substeps: Option<usize>,
    /// Natural frequency (Hz) and damping ratio of every contact; `None` for the control mode's
    /// default ([`TORQUE_CONTACT`], [`POSITION_CONTACT`]).
    pub contact_frequency: Option<f64>,
    pub contact_damping_ratio: Option<f64>,
    pub observe: Observe,
    /// Factor on the effort limits (action scale and clipping); a huge value tests divergence.
    pub torque_limit_scale: f64,
    /// Uniform noise (rad) on the initial joint angles.
    pub reset_noise_scale: f64,
    /// Hold phase of reset (s): the robot is held at its reset pose on the locked cylinder, so the
    /// episode starts seated, with loaded feet (see the env's `settle` module); 0 for none, `None`
    /// for the feet's default ([`SETTLE_TIME`] flat, 0 geta).
    pub settle_time: Option<f64>,
    /// Termination: pelvis tilt from vertical (rad), pelvis drop below its initial height (m),
    /// cylinder travel from its start (m), time a foot may lose the cylinder (s).
    pub fall_angle: f64,
    pub fall_height: f64,
    pub max_cylinder_travel: f64,
    pub foot_off_time: f64,
    pub rewards: RewardWeights,
    pub feet_weight: f64,
}

impl Default for CylinderBalanceConfig {
    fn default() -> Self {
        CylinderBalanceConfig {
            feet: Feet::Flat,
            cylinder_radius: crate::sim::rapier::DEFAULT_CYLINDER_RADIUS,
            cylinder_mass: 157.0,
            friction: 1.0,
            push: PushConfig::default(),
            push_direction: PushDirection::Sagittal,
            sensor_noise: 0.0,
            mass_scale: 1.0,
            control: Control::Torque,
            frame_skip: 1,
            substeps: None,
            contact_frequency: None,
            contact_damping_ratio: None,
            observe: Observe::Sensors,
            torque_limit_scale: 1.0,
            reset_noise_scale: 0.005,
            settle_time: None,
            fall_angle: 0.8,
            fall_height: 0.3,
            max_cylinder_travel: 1.5,
            foot_off_time: 0.05,
            rewards: RewardWeights::default(),
            feet_weight: 0.5,
        }
    }
}

impl CylinderBalanceConfig {
    /// Solver substeps per physics step.
    pub fn substeps(&self) -> usize {
        self.substeps.unwrap_or(match self.control {
            Control::Torque => TORQUE_SUBSTEPS,
            Control::Position => POSITION_SUBSTEPS,
        })
    }

    /// Hold phase of reset (s).
    pub fn settle_time(&self) -> f64 {
        self.settle_time.unwrap_or(match self.feet {
            Feet::Flat => SETTLE_TIME,
            Feet::Geta => 0.0,
        })
    }

    /// Softness of every contact.
    pub fn contact(&self) -> ContactSoftness {
        let default = match self.control {
            Control::Torque => TORQUE_CONTACT,
            Control::Position => POSITION_CONTACT,
        };
        ContactSoftness {
            natural_frequency: self.contact_frequency.unwrap_or(default.natural_frequency),
            damping_ratio: self.contact_damping_ratio.unwrap_or(default.damping_ratio),
        }
    }

    /// The env's rapier world: the physics step, substeps and contact softness (every contact,
    /// the floor's included), and the cylinder.
    pub fn world(&self) -> WorldConfig {
        WorldConfig {
            dt: PHYSICS_DT,
            substeps: self.substeps(),
            contact_softness: self.contact(),
            static_contact_softness: self.contact(),
            cylinder: Some(CylinderConfig {
                radius: self.cylinder_radius,
                mass: self.cylinder_mass,
                friction: self.friction,
                ..CylinderConfig::default()
            }),
            mass_matrix_interval: MASS_MATRIX_INTERVAL,
            ..WorldConfig::default()
        }
    }
}

impl Configure for CylinderBalanceConfig {
    const KEYS: &'static [&'static str] = &[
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
        "torque_limit_scale",
        "reset_noise_scale",
        "settle_time",
        "fall_angle",
        "fall_height",
        "max_cylinder_travel",
        "foot_off_time",
        "healthy_reward",
        "upright_weight",
        "feet_weight",
        "rest_weight",
        "effort_weight",
    ];

    fn set(&mut self, key: &str, value: &ConfigValue) -> Result<(), EnvError> {
        if self.push.set(key, value)? || self.rewards.set(key, value)? {
            return Ok(());
        }
        match key {
            "feet" => {
                self.feet = match value.as_str(key)? {
                    "flat" => Feet::Flat,
                    "geta" => Feet::Geta,
                    s => {
                        return Err(EnvError::config(
                            key,
                            format!("must be \"flat\" or \"geta\", got {s:?}"),
                        ))
                    }
                }
            }
            "cylinder_radius" => self.cylinder_radius = value.as_f64(key)?,
            "cylinder_mass" => self.cylinder_mass = value.as_f64(key)?,
            "friction" => self.friction = value.as_f64(key)?,
            "push_direction" => {
                self.push_direction = match value {
                    ConfigValue::Str(s) if s == "sagittal" => PushDirection::Sagittal,
                    ConfigValue::Str(s) if s == "frontal" => PushDirection::Frontal,
                    ConfigValue::Str(s) => {
                        return Err(EnvError::config(
                            key,
                            format!(
                                "must be \"sagittal\", \"frontal\" or an angle in rad, got {s:?}"
                            ),
                        ))
                    }
                    v => {
                        let a = v.as_f64(key)?;
                        if !a.is_finite() {
                            return Err(EnvError::config(key, "angle must be finite"));
                        }
                        PushDirection::Angle(a)
                    }
                }
            }
            "sensor_noise" => self.sensor_noise = value.as_f64(key)?,
            "mass_scale" => self.mass_scale = value.as_f64(key)?,
            "control" => {
                self.control = match value.as_str(key)? {
                    "torque" => Control::Torque,
                    "position" => Control::Position,
                    s => {
                        return Err(EnvError::config(
                            key,
                            format!("must be \"torque\" or \"position\", got {s:?}"),
                        ))
                    }
                }
            }
            "frame_skip" => self.frame_skip = super::super::positive_count(key, value)?,
            "substeps" => self.substeps = Some(super::super::positive_count(key, value)?),
            "contact_frequency" => self.contact_frequency = Some(value.as_f64(key)?),
            "contact_damping_ratio" => self.contact_damping_ratio = Some(value.as_f64(key)?),
            "observe" => {
                self.observe = match value.as_str(key)? {
                    "sensors" => Observe::Sensors,
                    "privileged" => Observe::Privileged,
                    s => {
                        return Err(EnvError::config(
                            key,
                            format!("must be \"sensors\" or \"privileged\", got {s:?}"),
                        ))
                    }
                }
            }
            "torque_limit_scale" => self.torque_limit_scale = value.as_f64(key)?,
            "reset_noise_scale" => self.reset_noise_scale = value.as_f64(key)?,
            "settle_time" => self.settle_time = Some(value.as_f64(key)?),
            "fall_angle" => self.fall_angle = value.as_f64(key)?,
            "fall_height" => self.fall_height = value.as_f64(key)?,
            "max_cylinder_travel" => self.max_cylinder_travel = value.as_f64(key)?,
            "foot_off_time" => self.foot_off_time = value.as_f64(key)?,
            "feet_weight" => self.feet_weight = value.as_f64(key)?,
            _ => return Err(Self::unknown(key)),
        }
        Ok(())
    }

    fn validate(&self) -> Result<(), EnvError> {
        require_positive("cylinder_radius", self.cylinder_radius)?;
        if !(0.1..=1.0).contains(&self.cylinder_radius) {
            return Err(EnvError::config(
                "cylinder_radius",
                format!(
                    "must be in [0.1, 1.0] m (the feet must fit on it), got {}",
                    self.cylinder_radius
                ),
            ));
        }
        require_positive("cylinder_mass", self.cylinder_mass)?;
        require_non_negative("friction", self.friction)?;
        self.push.validate()?;
        require_non_negative("sensor_noise", self.sensor_noise)?;
        require_positive("mass_scale", self.mass_scale)?;
        let contact = self.contact();
        require_positive("contact_frequency", contact.natural_frequency)?;
        require_positive("contact_damping_ratio", contact.damping_ratio)?;
        require_positive("torque_limit_scale", self.torque_limit_scale)?;
        require_non_negative("reset_noise_scale", self.reset_noise_scale)?;
        let settle = self.settle_time();
        require_non_negative("settle_time", settle)?;
        if settle > MAX_SETTLE_TIME {
            return Err(EnvError::config(
                "settle_time",
                format!(
                    "must be in [0, {MAX_SETTLE_TIME}] s (the hold is not statically stable \
                     for long), got {}",
                    settle
                ),
            ));
        }
        require_positive("fall_angle", self.fall_angle)?;
        require_positive("fall_height", self.fall_height)?;
        require_positive("max_cylinder_travel", self.max_cylinder_travel)?;
        require_non_negative("foot_off_time", self.foot_off_time)?;
        self.rewards.validate()?;
        require_non_negative("feet_weight", self.feet_weight)
    }
}
