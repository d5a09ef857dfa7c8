//! The humanoid's sensor suite and its readings.

use nalgebra::{UnitQuaternion, Vector3};
use rapier3d_f64::prelude::*;

use super::noise::{Channel, NoiseSpec, VecChannel};
use crate::env::EnvError;
use crate::rng::Rng;
use crate::sim::rapier::{contact_wrench, Humanoid, World};

/// The links whose origins the F/T sensors measure about (the ankles), left then right.
pub const FT_POINT_LINKS: [&str; 2] = ["l_foot", "r_foot"];

/// Noise of every channel. [`SensorNoise::typical`] gives levels of common hardware at 500 Hz;
/// `sensor_noise = s` in the env scales them all by `s`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorNoise {
    /// IMU orientation (rad, a small rotation in the pelvis frame).
    pub orientation: NoiseSpec,
    /// Gyro (rad/s).
    pub angular_velocity: NoiseSpec,
    /// Accelerometer (m/s²).
    pub specific_force: NoiseSpec,
    /// Encoders (rad, rad/s).
    pub joint_angle: NoiseSpec,
    pub joint_rate: NoiseSpec,
    /// F/T (N, N m).
    pub force: NoiseSpec,
    pub moment: NoiseSpec,
}

impl SensorNoise {
    pub const NONE: SensorNoise = SensorNoise {
        orientation: NoiseSpec::NONE,
        angular_velocity: NoiseSpec::NONE,
        specific_force: NoiseSpec::NONE,
        joint_angle: NoiseSpec::NONE,
        joint_rate: NoiseSpec::NONE,
        force: NoiseSpec::NONE,
        moment: NoiseSpec::NONE,
    };

    /// Per-sample std / per-episode bias spread: orientation 0.002 / 0.005 rad, gyro 0.01 / 0.002
    /// rad/s, accelerometer 0.05 / 0.05 m/s², encoder angle 1e-4 / 1e-3 rad, encoder rate 0.01 / 0
    /// rad/s, F/T force 1 / 2 N, F/T moment 0.05 / 0.1 N m.
    ///
    /// Datasheet-class levels, on the conservative side of each: MEMS AHRS units quote a static
    /// pitch/roll accuracy of 0.2-0.5° (0.0035-0.009 rad; the bias here is 0.29°); MEMS gyros a
    /// noise density of ~0.005-0.015 °/s/√Hz, 0.001-0.004 rad/s over a 250 Hz band (0.01 here);
    /// accelerometers ~100-200 µg/√Hz, 0.02-0.03 m/s² over 250 Hz; 17-bit absolute joint
    /// encoders resolve 4.8e-5 rad (1e-4 here, with a 0.06° calibration offset); six-axis F/T
    /// sensors of ankle size resolve ~0.1-0.25 N and a few mN m (1 N and 0.05 N m here, with
    /// offsets of a few N that drift between tares). The orientation bias is the level that
    /// matters for the full-body balance loop (evals/reports/full_body_push.md, branch `noise`).
    pub fn typical() -> SensorNoise {
        let n = |std, bias| NoiseSpec { std, bias };
        SensorNoise {
            orientation: n(0.002, 0.005),
            angular_velocity: n(0.01, 0.002),
            specific_force: n(0.05, 0.05),
            joint_angle: n(1e-4, 1e-3),
            joint_rate: n(0.01, 0.0),
            force: n(1.0, 2.0),
            moment: n(0.05, 0.1),
        }
    }

    pub fn scaled(&self, s: f64) -> SensorNoise {
        SensorNoise {
            orientation: self.orientation.scaled(s),
            angular_velocity: self.angular_velocity.scaled(s),
            specific_force: self.specific_force.scaled(s),
            joint_angle: self.joint_angle.scaled(s),
            joint_rate: self.joint_rate.scaled(s),
            force: self.force.scaled(s),
            moment: self.moment.scaled(s),
        }
    }

    pub fn validate(&self) -> Result<(), EnvError> {
        self.orientation.validate("sensor_noise.orientation")?;
        self.angular_velocity
            .validate("sensor_noise.angular_velocity")?;
        self.specific_force
            .validate("sensor_noise.specific_force")?;
        self.joint_angle.validate("sensor_noise.joint_angle")?;
        self.joint_rate.validate("sensor_noise.joint_rate")?;
        self.force.validate("sensor_noise.force")?;
        self.moment.validate("sensor_noise.moment")
    }
}

/// One sample of every sensor.
#[derive(Clone, Debug, PartialEq)]
pub struct SensorReadings {
    /// Pelvis orientation (x, y, z, w), pelvis frame to world.
    pub orientation: [f64; 4],
    /// Pelvis angular velocity, pelvis frame (rad/s).
    pub angular_velocity: [f64; 3],
    /// Specific force a − g of the pelvis origin, pelvis frame (m/s²): +9.81 up at rest.
    pub specific_force: [f64; 3],
    /// Joint angles and rates in `Robot::joints` order.
    pub joint_angles: Vec<f64>,
    pub joint_rates: Vec<f64>,
    /// Per ankle (left, right): force then moment on the foot from what it touches, in the foot
    /// link frame, moment about the link origin.
    pub ankle_wrench: [[f64; 6]; 2],
}

impl SensorReadings {
    pub fn new(num_joints: usize) -> Self {
        SensorReadings {
            orientation: [0.0, 0.0, 0.0, 1.0],
            angular_velocity: [0.0; 3],
            specific_force: [0.0; 3],
            joint_angles: vec![0.0; num_joints],
            joint_rates: vec![0.0; num_joints],
            ankle_wrench: [[0.0; 6]; 2],
        }
    }

    /// Number of values [`SensorReadings::write`] writes: 4 + 3 + 3 + 2 n + 12.
    pub fn len(&self) -> usize {
        22 + 2 * self.joint_angles.len()
    }

    pub fn is_empty(&self) -> bool {
        false
    }

    /// Writes the readings in the observation order of `geta/CylinderBalance-v0`.
    pub fn write(&self, out: &mut [f32]) {
        let n = self.joint_angles.len();
        let values = self
            .orientation
            .iter()
            .chain(&self.angular_velocity)
            .chain(&self.specific_force)
            .chain(&self.joint_angles)
            .chain(&self.joint_rates)
            .chain(self.ankle_wrench.iter().flatten());
        for (o, v) in out[..22 + 2 * n].iter_mut().zip(values) {
            *o = *v as f32;
        }
    }
}

/// The pelvis IMU, encoders and ankle F/T sensors of one humanoid.
#[derive(Clone, Debug)]
pub struct Sensors {
    /// Robot link of the IMU (the root link) and of each F/T sensor.
    ft_links: [usize; 2],
    orientation: Channel<3>,
    angular_velocity: Channel<3>,
    specific_force: Channel<3>,
    force: [Channel<3>; 2],
    moment: [Channel<3>; 2],
    joint_angle: VecChannel,
    joint_rate: VecChannel,
    /// World velocity of the IMU point at the previous sample; `None` right after a reset.
    previous_velocity: Option<Vector>,
    gravity: Vector,
}

impl Sensors {
    /// Sensors of `humanoid`, F/T at the robot links `ft_links` (left, right).
    pub fn new(
        ft_links: [usize; 2],
        num_joints: usize,
        noise: &SensorNoise,
        gravity: f64,
    ) -> Result<Self, EnvError> {
        noise.validate()?;
        Ok(Sensors {
            ft_links,
            orientation: Channel::new(noise.orientation),
            angular_velocity: Channel::new(noise.angular_velocity),
            specific_force: Channel::new(noise.specific_force),
            force: [Channel::new(noise.force), Channel::new(noise.force)],
            moment: [Channel::new(noise.moment), Channel::new(noise.moment)],
            joint_angle: VecChannel::new(noise.joint_angle, num_joints),
            joint_rate: VecChannel::new(noise.joint_rate, num_joints),
            previous_velocity: None,
            gravity: Vector::new(0.0, 0.0, -gravity),
        })
    }

    /// Draws the episode's biases and forgets the previous IMU sample.
    pub fn reset(&mut self, rng: &mut Rng) {
        self.orientation.reset(rng);
        self.angular_velocity.reset(rng);
        self.specific_force.reset(rng);
        for c in self.force.iter_mut().chain(self.moment.iter_mut()) {
            c.reset(rng);
        }
        self.joint_angle.reset(rng);
        self.joint_rate.reset(rng);
        self.previous_velocity = None;
    }

    /// Samples every sensor after a physics step of `world` (time step `world.dt()`).
    ///
    /// The accelerometer differentiates the IMU point's velocity over the step (the step's mean
    /// acceleration, exact for rapier's symplectic Euler); the first sample after a reset assumes
    /// the previous velocity equal to the current one. F/T sensors sum the contact impulses of
    /// every contact of the foot's body over the last step, divided by dt.
    pub fn read(
        &mut self,
        world: &World,
        humanoid: &Humanoid,
        rng: &mut Rng,
        out: &mut SensorReadings,
    ) {
        let r = humanoid.base_pose(world).rotation;
        let (v, w) = humanoid.base_velocity(world);
        let a = match self.previous_velocity {
            Some(prev) => (v - prev) / world.dt(),
            None => Vector::ZERO,
        };
        self.previous_velocity = Some(v);
        let inv = r.inverse();

        let mut dtheta = [0.0; 3];
        self.orientation.corrupt(&mut dtheta, rng);
        let q = UnitQuaternion::new_normalize(nalgebra::Quaternion::new(r.w, r.x, r.y, r.z))
            * UnitQuaternion::from_scaled_axis(Vector3::from(dtheta));
        out.orientation = [q.i, q.j, q.k, q.w];
        out.angular_velocity = (inv * w).to_array();
        self.angular_velocity
            .corrupt(&mut out.angular_velocity, rng);
        out.specific_force = (inv * (a - self.gravity)).to_array();
        self.specific_force.corrupt(&mut out.specific_force, rng);

        humanoid.joint_state(world, &mut out.joint_angles, &mut out.joint_rates);
        self.joint_angle.corrupt(&mut out.joint_angles, rng);
        self.joint_rate.corrupt(&mut out.joint_rates, rng);

        for (side, &link) in self.ft_links.iter().enumerate() {
            let (body, _) = humanoid.link_body(link);
            let frame = humanoid.link_pose(world, link);
            let cw = contact_wrench(&world.physics, body, frame.translation, world.dt());
            let inv = frame.rotation.inverse();
            let mut f = (inv * cw.force).to_array();
            let mut m = (inv * cw.torque).to_array();
            self.force[side].corrupt(&mut f, rng);
            self.moment[side].corrupt(&mut m, rng);
            out.ankle_wrench[side][..3].copy_from_slice(&f);
            out.ankle_wrench[side][3..].copy_from_slice(&m);
        }
    }
}
