//! Forward kinematics, point Jacobians and `Jdot * qdot`.

use nalgebra::{Matrix3, Vector3, Vector6};

use super::{body_col, Data};
use crate::model::spatial::{Motion, Se3};
use crate::model::{BodyJoint, Robot, BASE_NQ, BASE_NV};

/// `(k, sign)` if `axis` is `sign * e_k`, a principal axis (most URDF joints), else `None`.
#[inline]
pub(crate) fn principal_axis(axis: &Vector3<f64>) -> Option<(usize, f64)> {
    let k = if axis.x != 0.0 {
        0
    } else if axis.y != 0.0 {
        1
    } else {
        2
    };
    let (i, j) = ((k + 1) % 3, (k + 2) % 3);
    (axis[k].abs() == 1.0 && axis[i] == 0.0 && axis[j] == 0.0).then_some((k, axis[k]))
}

/// `p * Rot(e_k, θ)` from `s = sin θ`, `c = cos θ`: only columns `k+1`, `k+2` of `p` change
/// (12 multiplies instead of the 27 of a matrix product).
#[inline]
fn rotate_about_principal<const I: usize, const J: usize>(
    p: &Matrix3<f64>,
    s: f64,
    c: f64,
) -> Matrix3<f64> {
    let mut r = *p;
    let (pi, pj) = (p.column(I), p.column(J));
    r.set_column(I, &(pi * c + pj * s));
    r.set_column(J, &(pj * c - pi * s));
    r
}

/// Rodrigues' formula for a rotation about the unit `axis`, expanded to avoid temporaries.
#[inline]
fn axis_angle(a: &Vector3<f64>, s: f64, c: f64) -> Matrix3<f64> {
    let t = 1.0 - c;
    Matrix3::new(
        c + t * a.x * a.x,
        t * a.x * a.y - s * a.z,
        t * a.x * a.z + s * a.y,
        t * a.x * a.y + s * a.z,
        c + t * a.y * a.y,
        t * a.y * a.z - s * a.x,
        t * a.x * a.z - s * a.y,
        t * a.y * a.z + s * a.x,
        c + t * a.z * a.z,
    )
}

/// Pose of body `i` in its parent for joint position `x`.
#[inline]
pub(crate) fn joint_transform(placement: &Se3, joint: &BodyJoint, x: f64) -> Se3 {
    match joint {
        BodyJoint::Revolute { axis } => {
            let (s, c) = x.sin_cos();
            let p = &placement.rotation;
            let rotation = match principal_axis(axis) {
                Some((0, sign)) => rotate_about_principal::<1, 2>(p, sign * s, c),
                Some((1, sign)) => rotate_about_principal::<2, 0>(p, sign * s, c),
                Some((_, sign)) => rotate_about_principal::<0, 1>(p, sign * s, c),
                None => p * axis_angle(axis, s, c),
            };
            Se3::new(rotation, placement.translation)
        }
        BodyJoint::Prismatic { axis } => Se3::new(
            placement.rotation,
            placement.translation + placement.rotation * (axis * x),
        ),
        BodyJoint::Free => *placement,
    }
}

/// The motion subspace column of 1-DOF body with pose `m` (in the world), in world axes: the
/// joint axis is a column of the rotation for a principal axis, so no product is needed.
#[inline]
pub(crate) fn world_joint_column(m: &Se3, joint: &BodyJoint) -> Motion {
    match joint {
        BodyJoint::Revolute { axis } => {
            let ang = match principal_axis(axis) {
                Some((k, sign)) => m.rotation.column(k) * sign,
                None => m.rotation * axis,
            };
            Motion::new(m.translation.cross(&ang), ang)
        }
        BodyJoint::Prismatic { axis } => Motion::new(m.rotation * axis, Vector3::zeros()),
        BodyJoint::Free => Motion::ZERO,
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

/// `data.path`: the bodies from `body` up to the root.
fn fill_path(robot: &Robot, data: &mut Data, body: usize) {
    data.path.clear();
    let mut i = Some(body);
    while let Some(b) = i {
        data.path.push(b);
        i = robot.bodies[b].parent;
    }
}

/// Poses of the bodies from the root to `body` only: a Jacobian needs no other.
fn chain_kinematics(robot: &Robot, data: &mut Data, q: &[f64], body: usize) {
    assert_eq!(q.len(), robot.nq, "q must have nq entries");
    fill_path(robot, data, body);
    let path = std::mem::take(&mut data.path);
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
    chain_jacobian(robot, data, link, point)
}

/// [`jacobian`] from the poses of the last [`forward_kinematics`] (or any pass that set the
/// link's ancestors at the same `q`), so several points share one pass over the tree.
pub fn point_jacobian<'d>(
    robot: &Robot,
    data: &'d mut Data,
    link: usize,
    point: &Vector3<f64>,
) -> &'d nalgebra::DMatrix<f64> {
    fill_path(robot, data, robot.links[link].body);
    chain_jacobian(robot, data, link, point)
}

/// The Jacobian over `data.path` (the link's body up to the root) from the current poses.
fn chain_jacobian<'d>(
    robot: &Robot,
    data: &'d mut Data,
    link: usize,
    point: &Vector3<f64>,
) -> &'d nalgebra::DMatrix<f64> {
    let p = link_pose(robot, data, link).act_point(point);
    // Column-major 6 x nv: column c is js[6c..6c + 6], linear rows first.
    let js = data.jacobian.as_mut_slice();
    js.fill(0.0);
    for &b in &data.path {
        let m = &data.world_from_body[b];
        if b == 0 {
            // Base-frame linear velocity moves every point alike; base angular velocity w about
            // the base origin p0 moves the point by w x (p - p0).
            let r = p - m.translation;
            for k in 0..3 {
                let e = m.rotation.column(k);
                let lin = e.cross(&r);
                js[6 * k..6 * k + 3].copy_from_slice(e.as_slice());
                js[6 * (k + 3)..6 * (k + 3) + 3].copy_from_slice(lin.as_slice());
                js[6 * (k + 3) + 3..6 * (k + 4)].copy_from_slice(e.as_slice());
            }
        } else {
            let s = world_joint_column(m, &robot.bodies[b].joint);
            let lin = s.lin + s.ang.cross(&p);
            let c = body_col(b);
            js[6 * c..6 * c + 3].copy_from_slice(lin.as_slice());
            js[6 * c + 3..6 * c + 6].copy_from_slice(s.ang.as_slice());
        }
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
    point_jdot_qdot(robot, data, link, point)
}

/// [`jdot_qdot`] from the state of the last [`forward_kinematics_velocity`], so several points
/// share one pass over the tree. After [`crate::dynamics::rnea`] (or `nonlinear_effects`) instead,
/// `data.a` also holds the world's upward acceleration −g, so the linear rows come out shifted by
/// −`data.gravity`.
pub fn point_jdot_qdot(
    robot: &Robot,
    data: &Data,
    link: usize,
    point: &Vector3<f64>,
) -> Vector6<f64> {
    let l = &robot.links[link];
    let r = l.placement.act_point(point);
    let (vb, ab) = (data.v[l.body], data.a[l.body]);
    let acc = ab.lin + ab.ang.cross(&r) + vb.ang.cross(&(vb.lin + vb.ang.cross(&r)));
    let rot = data.world_from_body[l.body].rotation;
    let (lin, ang) = (rot * acc, rot * ab.ang);
    Vector6::new(lin.x, lin.y, lin.z, ang.x, ang.y, ang.z)
}
