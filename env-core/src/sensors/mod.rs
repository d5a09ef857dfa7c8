//! The humanoid's sensors: a pelvis IMU, joint encoders and a 6-axis force/torque sensor at each
//! ankle, each with optional white noise and a per-episode constant bias ([`noise`]).
//!
//! [`Sensors::read`] samples all of them after a physics step into a [`SensorReadings`], in the
//! frames of the observation contract of `geta/CylinderBalance-v0`.

mod noise;
mod suite;

pub use noise::{Channel, NoiseSpec, VecChannel};
pub use suite::{SensorNoise, SensorReadings, Sensors, FT_POINT_LINKS};
