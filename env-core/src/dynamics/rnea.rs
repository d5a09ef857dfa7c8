//! The recursive Newton-Euler algorithm: `tau = M(q) a + c(q, v)`.

use nalgebra::{DVector, Vector3};

use super::kinematics::{base_motion, forward_kinematics, joint_axis};
use super::Data;
use crate::model::spatial::Motion;
use crate::model::{Robot, BASE_NV};

/// Inverse dynamics: the generalized forces (base wrench in the base frame, then joint torques)
/// that produce acceleration `a` at state `(q, v)` under gravity. The result is `data.tau`.
pub fn rnea<'d>(
    robot: &Robot,
    data: &'d mut Data,
    q: &[f64],
    v: &[f64],
    a: &[f64],
) -> &'d DVector<f64> {
    assert_eq!(v.len(), robot.nv, "v must have nv entries");
    assert_eq!(a.len(), robot.nv, "a must have nv entries");
    forward_kinematics(robot, data, q);
    // Gravity enters as an upward acceleration of the world (Featherstone's trick).
    let a_world = Motion::new(-data.gravity, Vector3::zeros());
    let i0 = &robot.bodies[0].inertia;
    data.v[0] = base_motion(v);
    data.a[0] = data.parent_from_body[0].inv_act_motion(&a_world) + base_motion(a);
    data.f[0] = i0.mul_motion(&data.a[0]) + data.v[0].cross_force(&i0.mul_motion(&data.v[0]));
    for (i, b) in robot.bodies.iter().enumerate().skip(1) {
        let p = b.parent.expect("only the base has no parent");
        let m = &data.parent_from_body[i];
        let s = joint_axis(&b.joint);
        let vj = s.scale(v[BASE_NV + i - 1]);
        let vi = m.inv_act_motion(&data.v[p]) + vj;
        let ai = m.inv_act_motion(&data.a[p]) + s.scale(a[BASE_NV + i - 1]) + vi.cross_motion(&vj);
        let inertia = &b.inertia;
        data.f[i] = inertia.mul_motion(&ai) + vi.cross_force(&inertia.mul_motion(&vi));
        data.v[i] = vi;
        data.a[i] = ai;
    }
    for (i, b) in robot.bodies.iter().enumerate().skip(1).rev() {
        let p = b.parent.expect("only the base has no parent");
        data.tau[BASE_NV + i - 1] = joint_axis(&b.joint).dot(&data.f[i]);
        let fp = data.parent_from_body[i].act_force(&data.f[i]);
        data.f[p] += fp;
    }
    let f0 = data.f[0];
    for k in 0..3 {
        data.tau[k] = f0.lin[k];
        data.tau[k + 3] = f0.ang[k];
    }
    &data.tau
}

/// The bias forces `c(q, v)` (Coriolis, centrifugal and gravity): [`rnea`] with `a = 0`.
pub fn nonlinear_effects<'d>(
    robot: &Robot,
    data: &'d mut Data,
    q: &[f64],
    v: &[f64],
) -> &'d DVector<f64> {
    // The acceleration argument is a zero slice that must not allocate: reuse ddq as scratch.
    let mut zero = std::mem::take(&mut data.ddq);
    zero.fill(0.0);
    rnea(robot, data, q, v, zero.as_slice());
    data.ddq = zero;
    &data.tau
}
