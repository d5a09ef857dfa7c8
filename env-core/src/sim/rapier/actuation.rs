//! Joint torques as equal and opposite torque pairs on multibody links.
//!
//! Rapier has no joint-torque call. It maps each link's user wrench to generalized forces through
//! the link's Jacobian, Q = Σ_k J_kᵀ w_k. A pure torque +τ a on the child and -τ a on the parent
//! (a the joint axis in world frame) gives Q_i = τ a·(ω-column of child - ω-column of parent),
//! and that difference is exactly the joint's own angular motion subspace: the pair is an exact
//! joint torque, with no effect on the other coordinates and no net wrench on the system.
//! For a spherical joint, a torque vector τ (three components on three axes) is the same pair.
//!
//! User forces persist in rapier until reset; [`super::World::step`] resets them after each step,
//! so torques are applied anew before every step.

use rapier3d_f64::prelude::*;

use crate::env::{require_positive, EnvError};

/// Adds `torque` (N m, world frame vector) to `child` and its opposite to `parent`.
///
/// Either body may be absent from the set (e.g. a fixed base that was removed); a fixed parent
/// simply ignores its half. Both are woken up.
pub fn apply_torque_pair(
    bodies: &mut RigidBodySet,
    parent: RigidBodyHandle,
    child: RigidBodyHandle,
    torque: Vector,
) {
    if let Some(rb) = bodies.get_mut(child) {
        rb.add_torque(torque, true);
    }
    if let Some(rb) = bodies.get_mut(parent) {
        rb.add_torque(-torque, true);
    }
}

/// Applies a scalar joint torque `tau` about `world_axis` (unit, world frame) as a torque pair.
pub fn apply_joint_torque(
    bodies: &mut RigidBodySet,
    parent: RigidBodyHandle,
    child: RigidBodyHandle,
    world_axis: Vector,
    tau: f64,
) {
    apply_torque_pair(bodies, parent, child, world_axis * tau);
}

/// One actuated joint axis: a torque about `local_axis`, fixed in the parent link's frame, with
/// `|τ| <= limit`.
///
/// A revolute joint's axis is fixed in both links, so either frame works; for the three axes of a
/// spherical joint, expressing them in the parent frame gives the usual "torque in the parent
/// frame" convention of a 3-DOF joint driven by three motors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActuatedAxis {
    pub parent: RigidBodyHandle,
    pub child: RigidBodyHandle,
    /// Unit axis in the parent body's frame.
    pub local_axis: Vector,
    /// Torque limit (N m), > 0.
    pub limit: f64,
}

/// A fixed set of actuated joint axes: clips commanded torques to their limits and applies them
/// as torque pairs.
#[derive(Clone, Debug, Default)]
pub struct Actuators {
    axes: Vec<ActuatedAxis>,
}

impl Actuators {
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds an axis (normalized here); returns its index in the torque vector.
    pub fn add(&mut self, mut axis: ActuatedAxis) -> Result<usize, EnvError> {
        require_positive("actuator.limit", axis.limit)?;
        let n = axis.local_axis.length();
        if !(n.is_finite() && n > 1e-12) {
            return Err(EnvError::config(
                "actuator.local_axis",
                format!(
                    "must be a finite non-zero vector, got {:?}",
                    axis.local_axis
                ),
            ));
        }
        axis.local_axis /= n;
        self.axes.push(axis);
        Ok(self.axes.len() - 1)
    }

    pub fn axes(&self) -> &[ActuatedAxis] {
        &self.axes
    }

    pub fn len(&self) -> usize {
        self.axes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.axes.is_empty()
    }

    /// Clips `torques` to the limits, writes the applied values into `applied`, and adds the torque
    /// pairs to the bodies. Call once before each [`super::World::step`].
    pub fn apply(
        &self,
        bodies: &mut RigidBodySet,
        torques: &[f64],
        applied: &mut [f64],
    ) -> Result<(), EnvError> {
        if torques.len() != self.axes.len() || applied.len() != self.axes.len() {
            return Err(EnvError::config(
                "torques",
                format!(
                    "expected {} values (and as many outputs), got {} and {}",
                    self.axes.len(),
                    torques.len(),
                    applied.len()
                ),
            ));
        }
        if let Some(i) = torques.iter().position(|t| !t.is_finite()) {
            return Err(EnvError::config(
                "torques",
                format!("torques[{i}] = {} is not finite", torques[i]),
            ));
        }
        for ((axis, &tau), out) in self.axes.iter().zip(torques).zip(applied.iter_mut()) {
            let tau = tau.clamp(-axis.limit, axis.limit);
            *out = tau;
            let Some(parent) = bodies.get(axis.parent) else {
                continue;
            };
            let world_axis = parent.rotation() * axis.local_axis;
            apply_joint_torque(bodies, axis.parent, axis.child, world_axis, tau);
        }
        Ok(())
    }
}
