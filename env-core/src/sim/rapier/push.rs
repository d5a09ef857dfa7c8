//! Push disturbances: a constant world-frame force on a body, at a point fixed in the body, during
//! a time window (the hip pushes of spec Ch. 2, e.g. 20 N x 100 ms).

use rapier3d_f64::prelude::*;

use crate::env::{require_non_negative, require_positive, EnvError};

/// A force `force` (N, world frame) at `local_point` (body frame) during `[start, start + duration)`.
///
/// A physics step that only partly overlaps the window gets the force scaled by the overlap
/// fraction, so the impulse delivered is `force * duration` exactly whatever the step size and
/// however the window falls between steps. Within a step the force is held constant over all solver
/// substeps (rapier keeps user forces for the whole step); its moment arm is taken at the
/// start of the step, an O(dt) error on the moment of a rotating body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Push {
    pub body: RigidBodyHandle,
    pub local_point: Vector,
    pub force: Vector,
    pub start: f64,
    pub duration: f64,
}

impl Push {
    /// The end of the window (s).
    pub fn end(&self) -> f64 {
        self.start + self.duration
    }

    pub fn validate(&self) -> Result<(), EnvError> {
        require_non_negative("push.start", self.start)?;
        require_positive("push.duration", self.duration)?;
        if !(self.force.is_finite() && self.local_point.is_finite()) {
            return Err(EnvError::config(
                "push",
                "force and local_point must be finite",
            ));
        }
        Ok(())
    }

    /// The fraction of the step `[t0, t1)` that lies in the window.
    pub fn overlap_fraction(&self, t0: f64, t1: f64) -> f64 {
        let overlap = t1.min(self.end()) - t0.max(self.start);
        if overlap > 0.0 {
            overlap / (t1 - t0)
        } else {
            0.0
        }
    }

    /// Adds this push's share of the step `[t0, t1)` to its body's user force and torque.
    pub fn apply(&self, bodies: &mut RigidBodySet, t0: f64, t1: f64) {
        let share = self.overlap_fraction(t0, t1);
        if share == 0.0 {
            return;
        }
        if let Some(rb) = bodies.get_mut(self.body) {
            let point = rb.position().transform_point(self.local_point);
            rb.add_force_at_point(self.force * share, point, true);
        }
    }
}
