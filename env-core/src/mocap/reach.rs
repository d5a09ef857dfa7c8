//! Placing one link of a retargeted robot at a world pose with the joints of its own chain: how
//! a planted foot is lowered onto the floor ([`super::retarget`]) and held where it stands while
//! the balance filter moves the pelvis ([`super::balance`]).

use nalgebra::{DMatrix, DVector, Rotation3, UnitQuaternion, Vector3, Vector6};

use super::quat;
use crate::dynamics::{forward_kinematics, jacobian, link_pose, Data};
use crate::model::spatial::Se3;
use crate::model::{Robot, BASE_NQ, BASE_NV};

/// The bodies from `link`'s body up to the root, the root excluded: the joints that move it
/// relative to the base.
pub(super) fn chain(robot: &Robot, link: usize) -> Vec<usize> {
    let mut chain = Vec::new();
    let mut b = robot.links[link].body;
    while b != 0 {
        chain.push(b);
        b = robot.bodies[b].parent.unwrap_or(0);
    }
    chain
}

/// Moves `link` toward the world pose `goal` with the joints of the bodies `chain` (damped least
/// squares, each step clipped to the joint limits, so an unreachable goal ends at the nearest
/// pose the limits allow). Leaves `data` at the result.
pub(super) fn place_link(
    robot: &Robot,
    data: &mut Data,
    q: &mut [f64],
    link: usize,
    goal: &Se3,
    chain: &[usize],
) {
    // A near-straight knee makes J Jᵀ nearly singular; the damping bounds the step there.
    const DAMPING: f64 = 1e-6;
    forward_kinematics(robot, data, q);
    for _ in 0..10 {
        let pose = link_pose(robot, data, link);
        let dp = goal.translation - pose.translation;
        let dr = quat::log(&UnitQuaternion::from_rotation_matrix(
            &Rotation3::from_matrix_unchecked(goal.rotation * pose.rotation.transpose()),
        ));
        let e = Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z);
        if e.norm() < 1e-10 {
            break;
        }
        let j = jacobian(robot, data, q, link, &Vector3::zeros());
        let jl = DMatrix::from_fn(6, chain.len(), |r, c| j[(r, BASE_NV + chain[c] - 1)]);
        let jjt = &jl * jl.transpose() + DMatrix::identity(6, 6) * DAMPING;
        let Some(ch) = jjt.cholesky() else { break };
        let dq = jl.transpose() * ch.solve(&DVector::from_column_slice(e.as_slice()));
        for (c, &b) in chain.iter().enumerate() {
            let l = robot.joints[b - 1].limits;
            let x = &mut q[BASE_NQ + b - 1];
            *x = (*x + dq[c]).clamp(l.lower.min(l.upper), l.upper.max(l.lower));
        }
        forward_kinematics(robot, data, q);
    }
}
