//! The composite-rigid-body algorithm for the joint-space mass matrix.

use nalgebra::{DMatrix, Matrix3, Vector3};

use super::kinematics::{forward_kinematics, world_joint_column};
use super::{body_col, Data};
use crate::model::spatial::{Force, InertiaAtOrigin, Motion, Se3};
use crate::model::Robot;

/// The six base columns of the motion subspace in world axes: a unit base-frame linear velocity
/// (the base axes `e_k`), then a unit angular velocity about the base origin `p`.
#[inline]
fn base_columns(m: &Se3, out: &mut [Motion]) {
    for k in 0..3 {
        let e: Vector3<f64> = m.rotation.column(k).into_owned();
        out[k] = Motion::new(e, Vector3::zeros());
        out[k + 3] = Motion::new(m.translation.cross(&e), e);
    }
}

/// The components of `f` along the base columns of [`base_columns`]: the wrench `f` (world axes,
/// about the world origin) expressed in the base frame, about the base origin.
#[inline]
pub(crate) fn base_components(m: &Se3, f: &Force) -> [f64; 6] {
    let rt: Matrix3<f64> = m.rotation.transpose();
    let lin = rt * f.lin;
    let ang = rt * (f.ang - m.translation.cross(&f.lin));
    [lin.x, lin.y, lin.z, ang.x, ang.y, ang.z]
}

/// Composite (subtree) inertias in the world frame (`data.composite`) and world-frame motion
/// subspaces (`data.world_s`) of every body, after [`forward_kinematics`]. With inertias about
/// the world origin the subtree sums are plain additions.
pub(crate) fn composite_inertias(robot: &Robot, data: &mut Data) {
    for (i, b) in robot.bodies.iter().enumerate() {
        let m = &data.world_from_body[i];
        data.composite[i] = InertiaAtOrigin::from_inertia(m, &b.inertia);
        if i == 0 {
            base_columns(m, &mut data.world_s[..6]);
        } else {
            data.world_s[body_col(i)] = world_joint_column(m, &b.joint);
        }
    }
    for (i, b) in robot.bodies.iter().enumerate().skip(1).rev() {
        let p = b.parent.expect("only the base has no parent");
        let ci = data.composite[i];
        data.composite[p] += ci;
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
    let nv = robot.nv;
    let base = data.world_from_body[0];
    // Column-major nv x nv: entry (r, c) is ms[c * nv + r].
    let ms = data.mass_matrix.as_mut_slice();
    for (i, b) in robot.bodies.iter().enumerate().skip(1) {
        let c = body_col(i);
        let f = data.composite[i].mul_motion(&data.world_s[c]);
        ms[c * nv + c] = data.world_s[c].dot(&f);
        let mut j = b.parent;
        while let Some(a) = j {
            if a == 0 {
                for (d, x) in base_components(&base, &f).into_iter().enumerate() {
                    ms[c * nv + d] = x;
                    ms[d * nv + c] = x;
                }
                break;
            }
            let d = body_col(a);
            let x = data.world_s[d].dot(&f);
            ms[c * nv + d] = x;
            ms[d * nv + c] = x;
            j = robot.bodies[a].parent;
        }
    }
    // The 6 x 6 base block: the whole robot's inertia seen from the base.
    for c in 0..6 {
        let f = data.composite[0].mul_motion(&data.world_s[c]);
        // Upper triangle mirrored, so the block is exactly symmetric.
        for (d, x) in base_components(&base, &f)
            .into_iter()
            .enumerate()
            .take(c + 1)
        {
            ms[c * nv + d] = x;
            ms[d * nv + c] = x;
        }
    }
    &data.mass_matrix
}
