//! Centre of mass, its Jacobian, and the centroidal momentum matrix.

use nalgebra::{DMatrix, Vector3};

use super::crba::composite_inertias;
use super::kinematics::forward_kinematics;
use super::{body_col, Data};
use crate::model::Robot;

/// Columns of body `i` in `v`.
#[inline]
fn cols(i: usize) -> std::ops::Range<usize> {
    let c0 = body_col(i);
    c0..c0 + if i == 0 { 6 } else { 1 }
}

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
/// Column of joint `j`: the velocity of the centre of mass of the subtree below `j`, scaled by the
/// subtree's share of the total mass.
pub fn com_jacobian<'d>(robot: &Robot, data: &'d mut Data, q: &[f64]) -> &'d DMatrix<f64> {
    forward_kinematics(robot, data, q);
    composite_inertias(robot, data);
    let total = data.composite[0].mass;
    for i in 0..robot.bodies.len() {
        let y = data.composite[i];
        let share = y.mass / total;
        for c in cols(i) {
            let s = data.world_s[c];
            let vel = (s.lin + s.ang.cross(&y.com)) * share;
            for r in 0..3 {
                data.com_jacobian[(r, c)] = vel[r];
            }
        }
    }
    &data.com_jacobian
}

/// The 6 x nv centroidal momentum matrix `A_G` (in `data.centroidal`): `A_G v` is the linear
/// momentum and the angular momentum about the centre of mass, in world axes.
pub fn centroidal_momentum_matrix<'d>(
    robot: &Robot,
    data: &'d mut Data,
    q: &[f64],
) -> &'d DMatrix<f64> {
    forward_kinematics(robot, data, q);
    composite_inertias(robot, data);
    let com = data.composite[0].com;
    for i in 0..robot.bodies.len() {
        let y = data.composite[i];
        for c in cols(i) {
            // Momentum of the subtree moving with this column, about the world origin.
            let h = y.mul_motion(&data.world_s[c]);
            let ang = h.ang - com.cross(&h.lin);
            for r in 0..3 {
                data.centroidal[(r, c)] = h.lin[r];
                data.centroidal[(r + 3, c)] = ang[r];
            }
        }
    }
    &data.centroidal
}
