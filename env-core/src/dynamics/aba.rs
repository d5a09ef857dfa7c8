//! The articulated-body algorithm: forward dynamics `a = M^-1 (tau - c)` in O(n).

use nalgebra::{DVector, Matrix3, Matrix6, Vector3, Vector6};

use super::kinematics::{base_motion, forward_kinematics, joint_axis};
use super::Data;
use crate::model::spatial::{skew, Force, Inertia, Motion, Se3};
use crate::model::{Robot, BASE_NV};

/// A rigid-body inertia as a 6 x 6 matrix acting on (linear, angular) twists at the frame origin.
#[inline]
pub(crate) fn inertia6(i: &Inertia) -> Matrix6<f64> {
    let mc = skew(&i.com) * i.mass;
    let c = i.inertia_com - skew(&i.com) * mc;
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(Matrix3::identity() * i.mass));
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-mc));
    out.fixed_view_mut::<3, 3>(3, 0).copy_from(&mc);
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&c);
    out
}

#[inline]
fn mul6(m: &Matrix6<f64>, v: &Motion) -> Force {
    let x = m * Vector6::new(v.lin.x, v.lin.y, v.lin.z, v.ang.x, v.ang.y, v.ang.z);
    Force {
        lin: Vector3::new(x[0], x[1], x[2]),
        ang: Vector3::new(x[3], x[4], x[5]),
    }
}

/// Expresses a child-frame articulated inertia in the parent frame: `X* I X^-1`, by 3 x 3 blocks.
#[inline]
pub(crate) fn act_inertia6(m: &Se3, i: &Matrix6<f64>) -> Matrix6<f64> {
    let r = &m.rotation;
    let rt = r.transpose();
    let a = r * i.fixed_view::<3, 3>(0, 0) * rt;
    let b = r * i.fixed_view::<3, 3>(0, 3) * rt;
    let c = r * i.fixed_view::<3, 3>(3, 3) * rt;
    let p = skew(&m.translation);
    let b2 = b - a * p;
    let pb = p * b;
    let c2 = c + pb + pb.transpose() - p * a * p;
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(&a);
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&b2);
    out.fixed_view_mut::<3, 3>(3, 0).copy_from(&b2.transpose());
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&c2);
    out
}

/// Forward dynamics: the generalized acceleration under torques `tau` at state `(q, v)`, with
/// `tau[0..6]` a wrench on the base (in the base frame). The result is `data.ddq`.
pub fn aba<'d>(
    robot: &Robot,
    data: &'d mut Data,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
) -> &'d DVector<f64> {
    assert_eq!(v.len(), robot.nv, "v must have nv entries");
    assert_eq!(tau.len(), robot.nv, "tau must have nv entries");
    forward_kinematics(robot, data, q);
    let nb = robot.bodies.len();
    for (i, b) in robot.bodies.iter().enumerate() {
        let vi = if i == 0 {
            data.c[0] = Motion::ZERO;
            base_motion(v)
        } else {
            let p = b.parent.expect("only the base has no parent");
            let vj = joint_axis(&b.joint).scale(v[BASE_NV + i - 1]);
            let vi = data.parent_from_body[i].inv_act_motion(&data.v[p]) + vj;
            data.c[i] = vi.cross_motion(&vj);
            vi
        };
        data.v[i] = vi;
        data.ia[i] = inertia6(&b.inertia);
        data.pa[i] = vi.cross_force(&b.inertia.mul_motion(&vi));
    }
    for i in (1..nb).rev() {
        let b = &robot.bodies[i];
        let p = b.parent.expect("only the base has no parent");
        let s = joint_axis(&b.joint);
        let u_col = mul6(&data.ia[i], &s);
        let d_inv = 1.0 / s.dot(&u_col);
        let u = tau[BASE_NV + i - 1] - s.dot(&data.pa[i]);
        let uv = Vector6::new(
            u_col.lin.x,
            u_col.lin.y,
            u_col.lin.z,
            u_col.ang.x,
            u_col.ang.y,
            u_col.ang.z,
        );
        let ia = data.ia[i] - uv * uv.transpose() * d_inv;
        let ci = data.c[i];
        let pa = data.pa[i]
            + mul6(&ia, &ci)
            + Force {
                lin: u_col.lin * (u * d_inv),
                ang: u_col.ang * (u * d_inv),
            };
        let m = data.parent_from_body[i];
        data.ia[p] += act_inertia6(&m, &ia);
        data.pa[p] += m.act_force(&pa);
        data.u_col[i] = u_col;
        data.d_inv[i] = d_inv;
        data.u_bias[i] = u;
    }
    // The base: IA a0 + pA = tau_base, with a0 including the world's upward acceleration.
    let a_world = Motion::new(-data.gravity, Vector3::zeros());
    let ag = data.parent_from_body[0].inv_act_motion(&a_world);
    let rhs = Vector6::new(
        tau[0] - data.pa[0].lin.x,
        tau[1] - data.pa[0].lin.y,
        tau[2] - data.pa[0].lin.z,
        tau[3] - data.pa[0].ang.x,
        tau[4] - data.pa[0].ang.y,
        tau[5] - data.pa[0].ang.z,
    );
    let a0 = data.ia[0]
        .cholesky()
        .expect("the articulated inertia of the base is positive definite")
        .solve(&rhs);
    let a0 = Motion::new(
        Vector3::new(a0[0], a0[1], a0[2]),
        Vector3::new(a0[3], a0[4], a0[5]),
    );
    data.a[0] = a0;
    let base = a0 + ag.scale(-1.0);
    for k in 0..3 {
        data.ddq[k] = base.lin[k];
        data.ddq[k + 3] = base.ang[k];
    }
    for i in 1..nb {
        let b = &robot.bodies[i];
        let p = b.parent.expect("only the base has no parent");
        let ai = data.parent_from_body[i].inv_act_motion(&data.a[p]) + data.c[i];
        let u_col = data.u_col[i];
        let qdd =
            (data.u_bias[i] - (ai.lin.dot(&u_col.lin) + ai.ang.dot(&u_col.ang))) * data.d_inv[i];
        data.ddq[BASE_NV + i - 1] = qdd;
        data.a[i] = ai + joint_axis(&b.joint).scale(qdd);
    }
    &data.ddq
}
