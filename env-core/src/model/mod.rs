//! Robot models: the URDF loader, the kinematic tree and spatial algebra.
//!
//! # Floating-base convention (the one place it is defined)
//!
//! Every [`Robot`] has a floating base at its URDF root link. With `n` actuated joints:
//!
//! * `q` has `nq = 7 + n` entries: `q[0..3]` is the base origin in the world frame, `q[3..7]` the
//!   base orientation as a unit quaternion in **(x, y, z, w)** order (base frame to world), and
//!   `q[7 + j]` the position of actuated joint `j` (radians or metres).
//! * `v` has `nv = 6 + n` entries: `v[0..3]` is the linear velocity of the base origin and
//!   `v[3..6]` the angular velocity of the base, **both expressed in the base frame**; `v[6 + j]`
//!   is the rate of joint `j`. Accelerations and generalized forces use the `v` layout.
//! * Joints are numbered depth-first from the root in document order. This layout and velocity
//!   frame are those of Pinocchio's `JointModelFreeFlyer`, except that Pinocchio orders the
//!   children of a link by joint name and stores a continuous joint as (cos, sin):
//!   [`Robot::q_to_pinocchio`] and [`Robot::v_to_pinocchio`] convert.
//! * The world's z axis points up; gravity is `(0, 0, -9.81)` m/s² unless a [`crate::dynamics::Data`]
//!   is told otherwise.
//! * Spatial 6-vectors (Jacobian rows, momenta) put the linear part first.

mod error;
pub mod humanoid;
mod robot;
pub mod spatial;
mod urdf;

pub use error::ModelError;
pub use robot::{Body, BodyJoint, Joint, Link, Robot, Sole, BASE_NQ, BASE_NV};
pub use urdf::{parse_urdf, Collision, JointKind, Limits, Shape, UrdfJoint, UrdfLink, UrdfModel};

#[cfg(test)]
mod tests;
