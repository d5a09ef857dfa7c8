//! The full-body balance controller of Ch. 2 for the humanoid on a free-rolling cylinder
//! (`geta/CylinderBalance-v0`): measurement from the robot's sensors (§2.5, spec §4), the sagittal
//! and frontal LQR loops of [`super::LqrBalance`] on simplified models lumped from the humanoid,
//! the desired COP, and its mapping to joint torques by the QP (2.21)–(2.29) (spec §5) or to joint
//! position targets by the PID (2.30).
//!
//! Frames: world z up, x forward (the cylinder rolls along x), y left (the cylinder axis). The
//! spec's planar angles (positive clockwise with x to the right) are rotations about world +y, so
//! n(φ) = R_y(φ) e_z and t(φ) = R_y(φ) e_x.

mod config;
mod controller;
mod cop;
mod dense;
mod estimate;
mod geometry;
mod imu;
mod mapping;
mod observation;
mod pitch_bias;
mod position;

pub use config::FullBodyConfig;
pub use controller::{Control, FullBodyBalance, ObserveMode};
pub use cop::{measure_configuration, measure_cop, CopPlane, FootWrench, SimplifiedConfiguration};
pub use estimate::{CylinderState, StateEstimate};
pub use geometry::{CylinderParams, HumanoidGeometry, SimplifiedModels, FLAT_HINGE};
pub use mapping::{MappingInput, TorqueMapping, CYLINDER_NV};
pub use observation::{Observation, PRIVILEGED_OBS_DIM, SENSOR_OBS_DIM};
pub use position::PositionMapping;
