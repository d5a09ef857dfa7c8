//! The composite-rigid-body algorithm for the joint-space mass matrix.

use nalgebra::DMatrix;

use super::kinematics::{forward_kinematics, joint_axis};
use super::{body_col, Data};
use crate::model::spatial::Motion;
use crate::model::{BodyJoint, Robot};

/// Composite inertias (`data.composite`) and world-frame motion subspaces (`data.world_s`) of
/// every body, after [`forward_kinematics`].
pub(crate) fn composite_inertias(robot: &Robot, data: &mut Data) {
    for (i, b) in robot.bodies.iter().enumerate() {
        let m = &data.world_from_body[i];
        data.composite[i] = m.act_inertia(&b.inertia);
        match b.joint {
            BodyJoint::Free => {
                let r = m.rotation;
                for k in 0..3 {
                    let col = r.column(k).into_owned();
                    // A unit base-frame linear velocity, then a unit angular velocity.
                    data.world_s[k] = Motion::new(col, nalgebra::Vector3::zeros());
                    data.world_s[k + 3] = Motion::new(m.translation.cross(&col), col);
                }
            }
            ref j => data.world_s[body_col(i)] = m.act_motion(&joint_axis(j)),
        }
    }
    for (i, b) in robot.bodies.iter().enumerate().skip(1).rev() {
        let p = b.parent.expect("only the base has no parent");
        let ci = data.composite[i];
        data.composite[p] = data.composite[p].add(&ci);
    }
}

/// The joint-space mass matrix `M(q)` (both triangles), in `data.mass_matrix`.
///
/// World-frame variant: with composite inertias `Y_i` and subspace columns `S` in the world
/// frame, `M[j, i] = S_j . (Y_i S_i)` for every ancestor `j` of body `i`, so no force needs to
/// be carried down the tree. Entries of bodies on different branches are never written and stay
/// zero from [`Data::new`].
pub fn crba<'d>(robot: &Robot, data: &'d mut Data, q: &[f64]) -> &'d DMatrix<f64> {
    forward_kinematics(robot, data, q);
    composite_inertias(robot, data);
    for (i, b) in robot.bodies.iter().enumerate().rev() {
        let (c0, n) = if i == 0 { (0, 6) } else { (body_col(i), 1) };
        for c in c0..c0 + n {
            let f = data.composite[i].mul_motion(&data.world_s[c]);
            // Within the body itself (the 6 x 6 base block).
            for d in c0..=c {
                let x = data.world_s[d].dot(&f);
                data.mass_matrix[(d, c)] = x;
                data.mass_matrix[(c, d)] = x;
            }
            let mut j = b.parent;
            while let Some(a) = j {
                let (a0, an) = if a == 0 { (0, 6) } else { (body_col(a), 1) };
                for d in a0..a0 + an {
                    let x = data.world_s[d].dot(&f);
                    data.mass_matrix[(d, c)] = x;
                    data.mass_matrix[(c, d)] = x;
                }
                j = robot.bodies[a].parent;
            }
        }
    }
    &data.mass_matrix
}
