//! Forward kinematics, point Jacobians and `Jdot * qdot`.

use nalgebra::{Matrix3, Vector3, Vector6};

use super::{body_col, Data};
use crate::model::spatial::{Motion, Se3};
use crate::model::{BodyJoint, Robot, BASE_NQ, BASE_NV};

/// Pose of body `i` in its parent for joint position `x`.
#[inline]
pub(crate) fn joint_transform(placement: &Se3, joint: &BodyJoint, x: f64) -> Se3 {
    match joint {
        BodyJoint::Revolute { axis } => {
            let (s, c) = x.sin_cos();
            let a = axis;
            let t = 1.0 - c;
            // Rodrigues' formula, expanded to avoid temporaries.
            let r = Matrix3::new(
                c + t * a.x * a.x,
                t * a.x * a.y - s * a.z,
                t * a.x * a.z + s * a.y,
                t * a.x * a.y + s * a.z,
                c + t * a.y * a.y,
                t * a.y * a.z - s * a.x,
                t * a.x * a.z - s * a.y,
                t * a.y * a.z + s * a.x,
                c + t * a.z * a.z,
            );
            Se3::new(placement.rotation * r, placement.translation)
        }
        BodyJoint::Prismatic { axis } => Se3::new(
            placement.rotation,
            placement.translation + placement.rotation * (axis * x),
        ),
        BodyJoint::Free => *placement,
    }
}

/// The motion subspace column of a 1-DOF joint, in the body frame.
#[inline]
pub(crate) fn joint_axis(joint: &BodyJoint) -> Motion {
    match joint {
        BodyJoint::Revolute { axis } => Motion::new(Vector3::zeros(), *axis),
        BodyJoint::Prismatic { axis } => Motion::new(*axis, Vector3::zeros()),
        BodyJoint::Free => Motion::ZERO,
    }
}

/// Base pose from `q[0..7]`.
#[inline]
pub(crate) fn base_pose(q: &[f64]) -> Se3 {
    Se3::from_quat_xyzw(Vector3::new(q[0], q[1], q[2]), [q[3], q[4], q[5], q[6]])
}

/// Base twist (or acceleration) from `v[0..6]`.
#[inline]
pub(crate) fn base_motion(v: &[f64]) -> Motion {
    Motion::new(
        Vector3::new(v[0], v[1], v[2]),
        Vector3::new(v[3], v[4], v[5]),
    )
}

/// Computes the pose of every body (`data.parent_from_body`, `data.world_from_body`).
pub fn forward_kinematics(robot: &Robot, data: &mut Data, q: &[f64]) {
    assert_eq!(q.len(), robot.nq, "q must have nq entries");
    data.parent_from_body[0] = base_pose(q);
    data.world_from_body[0] = data.parent_from_body[0];
    for (i, b) in robot.bodies.iter().enumerate().skip(1) {
        let p = b.parent.expect("only the base has no parent");
        let m = joint_transform(&b.joint_placement, &b.joint, q[BASE_NQ + i - 1]);
        data.parent_from_body[i] = m;
        data.world_from_body[i] = data.world_from_body[p].compose(&m);
    }
}

/// Forward kinematics with body twists and the velocity-product accelerations (`qdd = 0`, no
/// gravity) in `data.v` and `data.a`.
pub fn forward_kinematics_velocity(robot: &Robot, data: &mut Data, q: &[f64], v: &[f64]) {
    assert_eq!(v.len(), robot.nv, "v must have nv entries");
    forward_kinematics(robot, data, q);
    data.v[0] = base_motion(v);
    data.a[0] = Motion::ZERO;
    for (i, b) in robot.bodies.iter().enumerate().skip(1) {
        let p = b.parent.expect("only the base has no parent");
        let m = &data.parent_from_body[i];
        let vj = joint_axis(&b.joint).scale(v[BASE_NV + i - 1]);
        let vi = m.inv_act_motion(&data.v[p]) + vj;
        data.a[i] = m.inv_act_motion(&data.a[p]) + vi.cross_motion(&vj);
        data.v[i] = vi;
    }
}

/// Poses of the bodies from the root to `body` only: a Jacobian needs no other.
fn chain_kinematics(robot: &Robot, data: &mut Data, q: &[f64], body: usize) {
    assert_eq!(q.len(), robot.nq, "q must have nq entries");
    let mut path = std::mem::take(&mut data.path);
    path.clear();
    let mut i = Some(body);
    while let Some(b) = i {
        path.push(b);
        i = robot.bodies[b].parent;
    }
    for &b in path.iter().rev() {
        if b == 0 {
            data.parent_from_body[0] = base_pose(q);
            data.world_from_body[0] = data.parent_from_body[0];
        } else {
            let bd = &robot.bodies[b];
            let p = bd.parent.expect("only the base has no parent");
            let m = joint_transform(&bd.joint_placement, &bd.joint, q[BASE_NQ + b - 1]);
            data.parent_from_body[b] = m;
            data.world_from_body[b] = data.world_from_body[p].compose(&m);
        }
    }
    data.path = path;
}

/// World pose of `link` (after [`forward_kinematics`]).
pub fn link_pose(robot: &Robot, data: &Data, link: usize) -> Se3 {
    let l = &robot.links[link];
    data.world_from_body[l.body].compose(&l.placement)
}

/// Fills `data.world_s` for the bodies on the path from `body` to the root; the columns of other
/// bodies are left as they were.
fn world_columns_to_root(robot: &Robot, data: &mut Data, body: usize) {
    let mut i = Some(body);
    while let Some(b) = i {
        let m = data.world_from_body[b];
        match robot.bodies[b].joint {
            BodyJoint::Free => {
                for k in 0..6 {
                    let mut e = Motion::ZERO;
                    if k < 3 {
                        e.lin[k] = 1.0;
                    } else {
                        e.ang[k - 3] = 1.0;
                    }
                    data.world_s[k] = m.act_motion(&e);
                }
            }
            ref j => data.world_s[body_col(b)] = m.act_motion(&joint_axis(j)),
        }
        i = robot.bodies[b].parent;
    }
}

/// The 6 x nv Jacobian of a point of `link` (`point` in the link frame): rows 0..3 map `v` to the
/// point's velocity, rows 3..6 to the link's angular velocity, both in world axes. Updates the
/// poses of the link's ancestors only; the result is `data.jacobian`.
pub fn jacobian<'d>(
    robot: &Robot,
    data: &'d mut Data,
    q: &[f64],
    link: usize,
    point: &Vector3<f64>,
) -> &'d nalgebra::DMatrix<f64> {
    let body = robot.links[link].body;
    chain_kinematics(robot, data, q, body);
    let p = link_pose(robot, data, link).act_point(point);
    world_columns_to_root(robot, data, body);
    data.jacobian.fill(0.0);
    let mut i = Some(body);
    while let Some(b) = i {
        let c0 = body_col(b);
        let n = if b == 0 { 6 } else { 1 };
        for c in c0..c0 + n {
            let s = data.world_s[c];
            let lin = s.lin + s.ang.cross(&p);
            for r in 0..3 {
                data.jacobian[(r, c)] = lin[r];
                data.jacobian[(r + 3, c)] = s.ang[r];
            }
        }
        i = robot.bodies[b].parent;
    }
    &data.jacobian
}

/// `Jdot * qdot` of the [`jacobian`] of the same point: the point's classical acceleration and the
/// link's angular acceleration, in world axes, when `qdd = 0`. Runs
/// [`forward_kinematics_velocity`].
pub fn jdot_qdot(
    robot: &Robot,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
    link: usize,
    point: &Vector3<f64>,
) -> Vector6<f64> {
    forward_kinematics_velocity(robot, data, q, v);
    let l = &robot.links[link];
    let r = l.placement.act_point(point);
    let (vb, ab) = (data.v[l.body], data.a[l.body]);
    let acc = ab.lin + ab.ang.cross(&r) + vb.ang.cross(&(vb.lin + vb.ang.cross(&r)));
    let rot = data.world_from_body[l.body].rotation;
    let (lin, ang) = (rot * acc, rot * ab.ang);
    Vector6::new(lin.x, lin.y, lin.z, ang.x, ang.y, ang.z)
}
