//! Rigid-body dynamics of a [`Robot`]: kinematics, RNEA, CRBA, ABA, Jacobians, centre of mass and
//! centroidal momentum, in Featherstone's spatial algebra.
//!
//! Every algorithm works on a [`Data`] workspace allocated once per robot, so no call allocates.
//! The `q`/`v` layout and the base-velocity frame are defined in [`crate::model`]. Link velocities
//! and accelerations are kept in body frames; the composite inertias of CRBA and the Jacobians in
//! the world frame. A [`Data`] may be used with any robot of the same shape, so a controller's model
//! can differ from the simulated one (e.g. a perturbed copy of the [`Robot`]).
//!
//! All functions expect `q.len() == robot.nq` and `v.len() == a.len() == tau.len() == robot.nv`
//! and panic otherwise; the Python layer checks shapes before calling.

mod aba;
mod centroidal;
mod crba;
mod kinematics;
mod rnea;

use nalgebra::{DMatrix, DVector, Matrix6, Vector3};

use crate::model::spatial::{Force, InertiaAtOrigin, Motion, Se3};
use crate::model::Robot;

pub use aba::aba;
pub use centroidal::{center_of_mass, centroidal_momentum_matrix, com_jacobian};
pub use crba::crba;
pub use kinematics::{
    forward_kinematics, forward_kinematics_velocity, jacobian, jdot_qdot, link_pose,
    point_jacobian, point_jdot_qdot,
};
pub use rnea::{nonlinear_effects, rnea};

/// Standard gravity (m/s²) along -z.
pub const STANDARD_GRAVITY: f64 = 9.81;

/// Preallocated workspace and outputs of the dynamics algorithms for one robot.
#[derive(Clone, Debug)]
pub struct Data {
    /// Gravity acceleration in the world frame.
    pub gravity: Vector3<f64>,
    /// Pose of each body in its parent body's frame (the base: in the world).
    pub parent_from_body: Vec<Se3>,
    /// Pose of each body in the world.
    pub world_from_body: Vec<Se3>,
    /// Body twists and spatial accelerations, in body frames.
    pub v: Vec<Motion>,
    pub a: Vec<Motion>,
    pub f: Vec<Force>,
    /// Composite (subtree) inertias about the world origin, after [`crba`] or
    /// [`centroidal_momentum_matrix`]; [`com_jacobian`] updates only their masses and first moments.
    pub composite: Vec<InertiaAtOrigin>,
    /// Motion subspace columns in the world frame, one per velocity coordinate.
    pub world_s: Vec<Motion>,
    /// Joint-space mass matrix (`nv x nv`, both triangles), after [`crba`].
    pub mass_matrix: DMatrix<f64>,
    /// Generalized forces, after [`rnea`] / [`nonlinear_effects`].
    pub tau: DVector<f64>,
    /// Generalized accelerations, after [`aba`].
    pub ddq: DVector<f64>,
    /// 6 x nv point Jacobian (linear rows first, world-aligned), after [`jacobian`].
    pub jacobian: DMatrix<f64>,
    /// 3 x nv Jacobian of the centre of mass, after [`com_jacobian`].
    pub com_jacobian: DMatrix<f64>,
    /// 6 x nv centroidal momentum matrix, after [`centroidal_momentum_matrix`].
    pub centroidal: DMatrix<f64>,
    // ABA: articulated inertias, bias forces and bias accelerations per body; U and D per 1-DOF body.
    ia: Vec<Matrix6<f64>>,
    pa: Vec<Force>,
    c: Vec<Motion>,
    u_col: Vec<Force>,
    d_inv: Vec<f64>,
    u_bias: Vec<f64>,
    // Bodies from a link to the root, for the Jacobian.
    path: Vec<usize>,
}

impl Data {
    pub fn new(robot: &Robot) -> Data {
        let nb = robot.bodies.len();
        let nv = robot.nv;
        Data {
            gravity: Vector3::new(0.0, 0.0, -STANDARD_GRAVITY),
            parent_from_body: vec![Se3::identity(); nb],
            world_from_body: vec![Se3::identity(); nb],
            v: vec![Motion::ZERO; nb],
            a: vec![Motion::ZERO; nb],
            f: vec![Force::ZERO; nb],
            composite: vec![InertiaAtOrigin::ZERO; nb],
            world_s: vec![Motion::ZERO; nv],
            mass_matrix: DMatrix::zeros(nv, nv),
            tau: DVector::zeros(nv),
            ddq: DVector::zeros(nv),
            jacobian: DMatrix::zeros(6, nv),
            com_jacobian: DMatrix::zeros(3, nv),
            centroidal: DMatrix::zeros(6, nv),
            ia: vec![Matrix6::zeros(); nb],
            pa: vec![Force::ZERO; nb],
            c: vec![Motion::ZERO; nb],
            u_col: vec![Force::ZERO; nb],
            d_inv: vec![0.0; nb],
            u_bias: vec![0.0; nb],
            path: Vec::with_capacity(nb),
        }
    }
}

/// First velocity column of body `i` (the base owns columns 0..6).
#[inline]
pub(crate) fn body_col(i: usize) -> usize {
    if i == 0 {
        0
    } else {
        5 + i
    }
}

#[cfg(test)]
mod tests;
