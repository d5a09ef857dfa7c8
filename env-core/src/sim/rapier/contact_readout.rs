//! Contact force readout: the net contact wrench on a body over the last step, from the impulses
//! the solver stored in the contact manifolds.
//!
//! Each active solver contact stores a normal impulse λ_n and two friction impulses (λ_1, λ_2),
//! summed over the step's substeps, all "applied to the first collider's body" along the
//! solver's directions: d = -n (n the manifold normal, pointing from collider 1 to collider 2),
//! t_1 = the Pixar orthonormal vector of d, t_2 = d x t_1 (rapier's `compute_tangent_contact_directions`).
//! The force on body 1 is (λ_n d + λ_1 t_1 + λ_2 t_2) / dt at the contact point; body 2 gets the
//! opposite. Friction impulses are per point only under the Coulomb friction model, which
//! [`super::World`] selects (multibody contacts always use it).
//!
//! The point of application is the midpoint of the two witness points (they differ by the
//! penetration depth, micrometres). Only the contacts the solver saw in the last step count;
//! speculative contacts with zero impulse add nothing.

use rapier3d_f64::prelude::*;

/// Net contact wrench on a body, in the world frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactWrench {
    /// Net contact force (N).
    pub force: Vector,
    /// Net moment of the contact forces about the reference point (N m).
    pub torque: Vector,
    /// Sum of the normal force magnitudes (N), the "support" of a force plate.
    pub normal_force: f64,
    /// Number of active solver contact points counted.
    pub num_points: usize,
}

/// The solver's friction basis for force direction `d` (unit), as in rapier.
fn tangent_basis(d: Vector) -> (Vector, Vector) {
    let sign = 1.0_f64.copysign(d.z);
    let a = -1.0 / (sign + d.z);
    let b = d.x * d.y * a;
    let t1 = Vector::new(b, sign + d.y * d.y * a, -d.y);
    (t1, d.cross(t1))
}

/// Which side(s) of a pair count: the wrench on `body`, optionally only from contacts with `other`.
fn accumulate(
    physics: &PhysicsWorld,
    body: RigidBodyHandle,
    other: Option<RigidBodyHandle>,
    point: Vector,
    dt: f64,
) -> ContactWrench {
    let mut out = ContactWrench::default();
    let Some(rb) = physics.bodies.get(body) else {
        return out;
    };
    let inv_dt = 1.0 / dt;
    for &collider in rb.colliders() {
        for pair in physics.narrow_phase.contact_pairs_with(collider) {
            let (Some(co1), Some(co2)) = (
                physics.colliders.get(pair.collider1),
                physics.colliders.get(pair.collider2),
            ) else {
                continue;
            };
            let (b1, b2) = (co1.parent(), co2.parent());
            // A body's two colliders never form a pair, so exactly one side is `body` here.
            let (sign, partner) = if pair.collider1 == collider {
                (1.0, b2)
            } else {
                (-1.0, b1)
            };
            if other.is_some() && partner != other {
                continue;
            }
            for m in pair.solver_manifolds() {
                let d = -m.data.normal;
                let (t1, t2) = tangent_basis(d);
                for sc in &m.data.solver_contacts {
                    let id = (sc.contact_id[0] & 0x7fff_ffff) as usize;
                    let Some(pt) = m.points.get(id) else {
                        continue;
                    };
                    let f1 = (d * pt.data.impulse
                        + t1 * pt.data.tangent_impulse.x
                        + t2 * pt.data.tangent_impulse.y)
                        * inv_dt;
                    let f = f1 * sign;
                    let p = 0.5
                        * (co1.position().transform_point(pt.local_p1)
                            + co2.position().transform_point(pt.local_p2));
                    out.force += f;
                    out.torque += (p - point).cross(f);
                    out.normal_force += pt.data.impulse * inv_dt;
                    out.num_points += 1;
                }
            }
        }
    }
    out
}

/// Net contact wrench on `body` over the last step, torque about `point` (world frame).
/// `dt` is the step the impulses were accumulated over ([`super::World::dt`]).
pub fn contact_wrench(
    physics: &PhysicsWorld,
    body: RigidBodyHandle,
    point: Vector,
    dt: f64,
) -> ContactWrench {
    accumulate(physics, body, None, point, dt)
}

/// As [`contact_wrench`], counting only the contacts between `body` and `other`
/// (e.g. foot and cylinder, or cylinder and floor).
pub fn contact_wrench_between(
    physics: &PhysicsWorld,
    body: RigidBodyHandle,
    other: RigidBodyHandle,
    point: Vector,
    dt: f64,
) -> ContactWrench {
    accumulate(physics, body, Some(other), point, dt)
}
