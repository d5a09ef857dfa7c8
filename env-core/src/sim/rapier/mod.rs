//! The rapier worlds of issues 4 and 5 (the flat ground of [`FlatGround`]): a floor, a free-rolling cylinder with the contact fix, joint
//! torques as torque pairs, contact force readout and push disturbances.
//!
//! Building a robot on it (the humanoid of `CylinderBalance-v0`):
//! 1. `let mut world = World::new(&WorldConfig::default())?;` (floor, cylinder of r = 0.254 m on
//!    it, dt 1 ms, 4 substeps, gravity -z, the cylinder contact fix on).
//! 2. Describe the robot as a [`MultibodySpec`] (links with explicit mass properties and
//!    colliders; revolute, spherical or fixed joints in URDF conventions; a spherical joint where
//!    three revolute axes meet) and [`MultibodySpec::build`] it (a free root gets rapier's 6-DOF
//!    joint; DOF damping is zeroed). Pose it with [`World::displace_multibody`]. Building by hand
//!    works too: insert bodies through [`World::physics`], join them with
//!    [`World::insert_multibody_joint`], then call [`World::refresh`].
//! 3. Describe each actuated axis as an [`ActuatedAxis`] (parent, child, axis in the parent
//!    frame, torque limit) in an [`Actuators`]; for each physics step:
//!    `actuators.apply(&mut world.physics.bodies, &tau, &mut applied)?; world.step();`.
//! 4. After the step, read foot forces with [`contact_wrench_between`] (foot vs cylinder) and link
//!    velocities with [`World::link_velocity`] (a link body's own velocity lags one step in
//!    rapier 0.36.1); push the hip with [`World::add_push`].
//!
//! Rapier's math types (`Vector` = glam `DVec3`, `Pose`, `Rotation`, `Matrix`) are used
//! throughout; all f64.

mod actuation;
mod contact_fix;
mod contact_readout;
mod flat_ground;
mod humanoid;
mod multibody;
mod push;
mod world;

pub use actuation::{apply_joint_torque, apply_torque_pair, ActuatedAxis, Actuators};
pub use contact_fix::CylinderContactDispatcher;
pub use contact_readout::{contact_wrench, contact_wrench_between, ContactWrench};
pub use flat_ground::{FlatGround, FlatGroundConfig};
pub use humanoid::{
    euler_angles, euler_rotation, se3_to_pose, Humanoid, HumanoidConfig, RapierJoint,
};
pub use multibody::{BuiltMultibody, ColliderSpec, JointSpec, LinkSpec, MultibodySpec};
pub use push::Push;
pub use world::{
    body_angular_momentum, body_kinetic_energy, world_inertia, ContactSoftness, Cylinder,
    CylinderConfig, CylinderInertia, FloorConfig, FloorShape, World, WorldConfig,
    DEFAULT_CYLINDER_RADIUS, DEFAULT_DT, DEFAULT_SUBSTEPS,
};
