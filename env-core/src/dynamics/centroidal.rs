//! Centre of mass, its Jacobian, and the centroidal momentum matrix.

use nalgebra::{DMatrix, Vector3};

use super::crba::composite_inertias;
use super::kinematics::{forward_kinematics, world_joint_column};
use super::{body_col, Data};
use crate::model::Robot;

/// The whole-body centre of mass in the world frame.
pub fn center_of_mass(robot: &Robot, data: &mut Data, q: &[f64]) -> Vector3<f64> {
    forward_kinematics(robot, data, q);
    let mut sum = Vector3::zeros();
    let mut mass = 0.0;
    for (i, b) in robot.bodies.iter().enumerate() {
        sum += data.world_from_body[i].act_point(&b.inertia.com) * b.inertia.mass;
        mass += b.inertia.mass;
    }
    sum / mass
}

/// The 3 x nv Jacobian of the centre of mass (world frame), in `data.com_jacobian`.
///
/// Column of joint `j` (Pinocchio's `jacobianCenterOfMass`): the velocity that `j` gives the
/// centre of mass `c_j` of the subtree below it, scaled by the subtree's share of the total mass,
/// `(m_j / m) w_j x (c_j - p_j)` for a revolute axis `w_j` through `p_j`. Only subtree masses and
/// first moments are needed (in `data.composite`, whose rotational parts are left stale).
pub fn com_jacobian<'d>(robot: &Robot, data: &'d mut Data, q: &[f64]) -> &'d DMatrix<f64> {
    forward_kinematics(robot, data, q);
    for (i, b) in robot.bodies.iter().enumerate() {
        let y = &mut data.composite[i];
        y.mass = b.inertia.mass;
        y.first_moment = data.world_from_body[i].act_point(&b.inertia.com) * b.inertia.mass;
    }
    for (i, b) in robot.bodies.iter().enumerate().skip(1).rev() {
        let p = b.parent.expect("only the base has no parent");
        let (m, h) = (data.composite[i].mass, data.composite[i].first_moment);
        data.composite[p].mass += m;
        data.composite[p].first_moment += h;
    }
    let total = data.composite[0].mass;
    // Column-major 3 x nv: column c is js[3c..3c + 3].
    let js = data.com_jacobian.as_mut_slice();
    let base = &data.world_from_body[0];
    let com_from_base = data.composite[0].first_moment / total - base.translation;
    for k in 0..3 {
        let e = base.rotation.column(k);
        js[3 * k..3 * k + 3].copy_from_slice(e.as_slice());
        js[3 * (k + 3)..3 * (k + 4)].copy_from_slice(e.cross(&com_from_base).as_slice());
    }
    for (i, b) in robot.bodies.iter().enumerate().skip(1) {
        let y = &data.composite[i];
        let s = world_joint_column(&data.world_from_body[i], &b.joint);
        // Velocity of the subtree's centre of mass, times its mass: m_j S.lin + S.ang x h_j.
        let col = (s.lin * y.mass + s.ang.cross(&y.first_moment)) / total;
        let c = body_col(i);
        js[3 * c..3 * c + 3].copy_from_slice(col.as_slice());
    }
    &data.com_jacobian
}

/// The 6 x nv centroidal momentum matrix `A_G` (in `data.centroidal`): `A_G v` is the linear
/// momentum and the angular momentum about the centre of mass, in world axes. Column of joint
/// `j` (Pinocchio's `ccrba`): the momentum `Y_j S_j` of the composite body below `j`.
pub fn centroidal_momentum_matrix<'d>(
    robot: &Robot,
    data: &'d mut Data,
    q: &[f64],
) -> &'d DMatrix<f64> {
    forward_kinematics(robot, data, q);
    composite_inertias(robot, data);
    let com = data.composite[0].com();
    let cs = data.centroidal.as_mut_slice();
    for i in 0..robot.bodies.len() {
        let y = &data.composite[i];
        let c0 = body_col(i);
        for c in c0..c0 + if i == 0 { 6 } else { 1 } {
            // Momentum of the subtree moving with this column, about the world origin, then
            // about the centre of mass.
            let h = y.mul_motion(&data.world_s[c]);
            let ang = h.ang - com.cross(&h.lin);
            cs[6 * c..6 * c + 3].copy_from_slice(h.lin.as_slice());
            cs[6 * c + 3..6 * c + 6].copy_from_slice(ang.as_slice());
        }
    }
    &data.centroidal
}
