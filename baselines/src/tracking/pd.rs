//! The PD law of the tracker (4.8)-(4.11): desired joint accelerations, and desired contact-link
//! accelerations by contact state, with edge and point contacts projected onto the accelerations
//! that keep the edge or vertex still. Link accelerations are [linear; angular] in the frame of
//! J_Ci = [J_v; J_ω]; vertex positions are relative to the link point. The velocity-product terms
//! are dropped as in the print (spec §8.1).

use nalgebra::{Matrix3, Vector3, Vector6};

use super::ContactError;

/// q̂̈ = q̈_ref + k_d(q̇_ref − q̇) + k_p(q_ref − q) (4.8), per coordinate.
pub fn joint_accel(
    q_ref: &[f64],
    qd_ref: &[f64],
    qdd_ref: &[f64],
    q: &[f64],
    qd: &[f64],
    kp: f64,
    kd: f64,
    out: &mut [f64],
) -> Result<(), ContactError> {
    let n = out.len();
    for (name, v) in [
        ("q_ref", q_ref),
        ("qd_ref", qd_ref),
        ("qdd_ref", qdd_ref),
        ("q", q),
        ("qd", qd),
    ] {
        if v.len() != n {
            return Err(ContactError::shape(
                name,
                format!("({n},)"),
                format!("({},)", v.len()),
            ));
        }
    }
    for i in 0..n {
        out[i] = qdd_ref[i] + kd * (qd_ref[i] - qd[i]) + kp * (q_ref[i] - q[i]);
    }
    Ok(())
}

/// `qdd` clipped to the joint stops `[lower, upper]` at horizon `h` (s): at most the constant
/// acceleration that brings the joint from `q`, `qd` to a stop at the horizon,
/// `q + q̇ h + ½ a h² = q_stop`, toward either end. The simulated joints stop at their ranges,
/// and (4.8) knows nothing of them.
pub fn stop_clip(qdd: f64, q: f64, qd: f64, lower: f64, upper: f64, h: f64) -> f64 {
    let at_horizon = |stop: f64| 2.0 * (stop - q - qd * h) / (h * h);
    qdd.clamp(at_horizon(lower), at_horizon(upper))
}

/// The desired contact state of a candidate link, with its contact vertices.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ContactState {
    /// Three or more vertices: the link must not accelerate.
    Face,
    /// Rotation about the edge p1–p2 only (4.10).
    Edge(Vector3<f64>, Vector3<f64>),
    /// Rotation about the vertex p1 only (4.11).
    Point(Vector3<f64>),
    /// In the air: plain PD (4.9).
    Free,
}

/// The link-space tracking terms of (4.9): r̈_ref, ṙ_ref − ṙ and the pose error r_ref − r (the
/// orientation part as a rotation vector, computed by the caller).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkError {
    pub acc_ref: Vector6<f64>,
    pub vel_error: Vector6<f64>,
    pub pose_error: Vector6<f64>,
}

/// r̂̈_i for the link's desired contact state (4.9)-(4.11).
pub fn link_accel(
    state: &ContactState,
    e: &LinkError,
    kp_c: f64,
    kd_c: f64,
) -> Result<Vector6<f64>, ContactError> {
    let pd = e.acc_ref + e.vel_error * kd_c + e.pose_error * kp_c;
    match state {
        ContactState::Face => Ok(Vector6::zeros()),
        ContactState::Free => Ok(pd),
        ContactState::Edge(p1, p2) => project_edge(p1, p2, &pd),
        ContactState::Point(p1) => Ok(project_point(p1, &pd)),
    }
}

/// S(SᵀS)⁻¹Sᵀ r0 with S = [[p1×](p1 − p2); p1 − p2] (4.10).
pub fn project_edge(
    p1: &Vector3<f64>,
    p2: &Vector3<f64>,
    r0: &Vector6<f64>,
) -> Result<Vector6<f64>, ContactError> {
    let axis = p1 - p2;
    if axis.norm() == 0.0 || !axis.norm().is_finite() {
        return Err(ContactError::value(
            "edge",
            format!(
                "the edge vertices must differ, got p1 = p2 = {:?}",
                p1.as_slice()
            ),
        ));
    }
    let lin = p1.cross(&axis);
    let s = Vector6::new(lin.x, lin.y, lin.z, axis.x, axis.y, axis.z);
    Ok(s * (s.dot(r0) / s.norm_squared()))
}

/// S(SᵀS)⁻¹Sᵀ r0 with S = [[p1×]; I₃] (4.11).
pub fn project_point(p1: &Vector3<f64>, r0: &Vector6<f64>) -> Vector6<f64> {
    let px = p1.cross_matrix();
    // SᵀS = [p1×]ᵀ[p1×] + I ⪰ I, so the inverse always exists.
    let sts = px.transpose() * px + Matrix3::identity();
    let st_r = px.transpose() * r0.fixed_rows::<3>(0) + r0.fixed_rows::<3>(3);
    let omega = sts.cholesky().map(|c| c.solve(&st_r)).unwrap_or(st_r);
    let lin = px * omega;
    Vector6::new(lin.x, lin.y, lin.z, omega.x, omega.y, omega.z)
}
