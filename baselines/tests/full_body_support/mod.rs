//! Poses of the humanoid on the cylinder built from a simplified-model configuration, and
//! observation rows in the `geta/CylinderBalance-v0` layout, for the full-body tests.
#![allow(dead_code)]

use baselines::balance::full_body::{
    FullBodyConfig, HumanoidGeometry, SimplifiedModels, SENSOR_OBS_DIM,
};
use env_core::dynamics::{center_of_mass, forward_kinematics, Data};
use env_core::model::humanoid::Feet;
use env_core::model::spatial::Se3;
use env_core::model::BASE_NQ;
use nalgebra::{Matrix2, Vector2, Vector3};

pub fn n(phi: f64) -> Vector3<f64> {
    Vector3::new(phi.sin(), 0.0, phi.cos())
}

pub fn t(phi: f64) -> Vector3<f64> {
    Vector3::new(phi.cos(), 0.0, -phi.sin())
}

/// A humanoid pose on the cylinder and the points where it touches it.
pub struct Pose {
    pub q: Vec<f64>,
    pub centre: Vector3<f64>,
    /// (foot, contact point) pairs on the cylinder surface.
    pub contacts: Vec<(usize, Vector3<f64>)>,
    pub com: Vector3<f64>,
}

pub fn foot_pose(g: &HumanoidGeometry, data: &Data, side: usize) -> Se3 {
    let l = &g.robot.links[g.foot_links[side]];
    data.world_from_body[l.body].compose(&l.placement)
}

fn joint(g: &HumanoidGeometry, name: &str) -> usize {
    g.robot.joints.iter().position(|j| j.name == name).unwrap()
}

/// Sets pelvis pitch β, both hips −κ/2, knees κ, ankles φ − β + κ/2 − κ (so the feet are at
/// inclination φ), base at the origin.
fn leg_pose(g: &HumanoidGeometry, phi: f64, beta: f64, kappa: f64) -> Vec<f64> {
    let mut q = g.robot.neutral();
    q[3..7].copy_from_slice(&[0.0, (0.5 * beta).sin(), 0.0, (0.5 * beta).cos()]);
    for side in ["l", "r"] {
        q[BASE_NQ + joint(g, &format!("{side}_hip_pitch"))] = -0.5 * kappa;
        q[BASE_NQ + joint(g, &format!("{side}_knee_pitch"))] = kappa;
        q[BASE_NQ + joint(g, &format!("{side}_ankle_pitch"))] = phi - beta - 0.5 * kappa;
    }
    q
}

/// The pose whose measured simplified configuration is `config` ([θ0, θ1, θ2, l] for flat feet,
/// [θ0, θ2, l] for geta), built from the model's geometry (spec §1–2) by Newton on the COM.
pub fn pose_from_configuration(
    g: &HumanoidGeometry,
    models: &SimplifiedModels,
    config: &[f64],
) -> Pose {
    let p = models.sagittal;
    let r0 = p.r0;
    let (theta0, theta1, theta2, l) = match g.feet {
        Feet::Flat => (config[0], config[1], config[2], config[3]),
        Feet::Geta => (config[0], 0.0, config[1], config[2]),
    };
    let phi = theta0 + theta1;
    let centre = Vector3::new(r0 * theta0, 0.0, r0);
    // The model ankle.
    let ankle = match g.feet {
        Feet::Flat => centre + n(phi) * r0 - t(phi) * (r0 * theta1),
        Feet::Geta => {
            let rho = (r0 * r0 - g.a_t * g.a_t).sqrt() + g.h_t;
            centre + n(theta0) * rho
        }
    };
    let delta = n(phi + theta2) * (p.l0 + l);
    let mut data = Data::new(&g.robot);
    let residual = |beta: f64, kappa: f64, data: &mut Data| {
        let q = leg_pose(g, phi, beta, kappa);
        let com = center_of_mass(&g.robot, data, &q);
        let a = foot_pose(g, data, 0).act_point(&g.model_ankle);
        Vector2::new(com.x - a.x - delta.x, com.z - a.z - delta.z)
    };
    let (mut beta, mut kappa) = (0.0, 0.2);
    let mut converged = false;
    for _ in 0..100 {
        let r = residual(beta, kappa, &mut data);
        if r.norm() < 1e-14 {
            converged = true;
            break;
        }
        let h = 1e-6;
        let db = (residual(beta + h, kappa, &mut data) - residual(beta - h, kappa, &mut data))
            / (2.0 * h);
        let dk = (residual(beta, kappa + h, &mut data) - residual(beta, kappa - h, &mut data))
            / (2.0 * h);
        let j = Matrix2::new(db.x, dk.x, db.y, dk.y);
        let mut step = j.try_inverse().unwrap() * r;
        // Damped: full Newton steps can jump to a deeply crouched branch.
        let len = step.norm();
        if len > 0.05 {
            step *= 0.05 / len;
        }
        beta -= step.x;
        kappa -= step.y;
    }
    assert!(
        converged,
        "no pose for {config:?} (beta {beta}, kappa {kappa})"
    );
    let mut q = leg_pose(g, phi, beta, kappa);
    forward_kinematics(&g.robot, &mut data, &q);
    let a_l = foot_pose(g, &data, 0).act_point(&g.model_ankle);
    let a_r = foot_pose(g, &data, 1).act_point(&g.model_ankle);
    q[0] += ankle.x - a_l.x;
    q[1] -= 0.5 * (a_l.y + a_r.y);
    q[2] += ankle.z - a_l.z;
    let com = center_of_mass(&g.robot, &mut data, &q);
    let mut contacts = Vec::new();
    for side in 0..2 {
        let pose = foot_pose(g, &data, side);
        let y = pose.translation.y;
        match g.feet {
            Feet::Flat => {
                let c = centre + n(phi) * r0;
                for dy in [-0.03, 0.03] {
                    contacts.push((side, Vector3::new(c.x, y + dy, c.z)));
                }
            }
            Feet::Geta => {
                let mid = pose.act_point(&g.plane_point);
                for s in [-g.a_t, g.a_t] {
                    for dy in [-0.03, 0.03] {
                        let p = mid + t(theta0) * s;
                        contacts.push((side, Vector3::new(p.x, y + dy, p.z)));
                    }
                }
            }
        }
    }
    Pose {
        q,
        centre,
        contacts,
        com,
    }
}

/// An observation row: pose `q`, rates `v` (base twist in the pelvis frame), and per-contact world
/// forces on the feet.
pub fn observation(
    g: &HumanoidGeometry,
    q: &[f64],
    v: &[f64],
    contacts: &[(usize, Vector3<f64>)],
    forces: &[Vector3<f64>],
) -> Vec<f64> {
    let mut data = Data::new(&g.robot);
    forward_kinematics(&g.robot, &mut data, q);
    let nj = g.robot.joints.len();
    let mut row = vec![0.0; SENSOR_OBS_DIM];
    row[..4].copy_from_slice(&q[3..7]);
    row[4..7].copy_from_slice(&v[3..6]);
    row[10..10 + nj].copy_from_slice(&q[BASE_NQ..]);
    row[10 + nj..10 + 2 * nj].copy_from_slice(&v[6..]);
    for side in 0..2 {
        let pose = foot_pose(g, &data, side);
        let (mut f, mut m) = (Vector3::zeros(), Vector3::zeros());
        for ((s, p), force) in contacts.iter().zip(forces) {
            if *s == side {
                f += force;
                m += (p - pose.translation).cross(force);
            }
        }
        let rt = pose.rotation.transpose();
        let k = 10 + 2 * nj + 6 * side;
        row[k..k + 3].copy_from_slice((rt * f).as_slice());
        row[k + 3..k + 6].copy_from_slice((rt * m).as_slice());
    }
    row
}

/// A static stance on the cylinder (COM over the axis) with each contact carrying an equal share of
/// the weight, as an observation row; `privileged` appends the true pelvis and cylinder states.
pub fn static_observation(
    g: &HumanoidGeometry,
    models: &SimplifiedModels,
    privileged: bool,
) -> (Pose, Vec<f64>) {
    let config: &[f64] = match g.feet {
        Feet::Flat => &[0.0, 0.0, 0.0, -0.01],
        Feet::Geta => &[0.0, 0.0, -0.01],
    };
    let pose = pose_from_configuration(g, models, config);
    let weight = g.robot.total_mass() * 9.81;
    let k = pose.contacts.len() as f64;
    let forces = vec![Vector3::new(0.0, 0.0, weight / k); pose.contacts.len()];
    let v = vec![0.0; g.robot.nv];
    let mut row = observation(g, &pose.q, &v, &pose.contacts, &forces);
    if privileged {
        row.extend_from_slice(&pose.q[..3]);
        row.extend_from_slice(&[0.0; 3]);
        row.extend_from_slice(pose.centre.as_slice());
        row.extend_from_slice(&[0.0, 0.0, 0.0, 1.0]);
        row.extend_from_slice(&[0.0; 6]);
    }
    (pose, row)
}

/// Torque-mapping weights under which y* itself is unique to rounding: with the defaults the
/// internal wrenches between the feet (which move nothing) are fixed only by the 1e-8
/// regulariser, cond(H) reaches ~1e17 and y* is defined only along the motion it produces.
pub fn conditioned_config() -> FullBodyConfig {
    FullBodyConfig {
        w_contact: 10.0,
        w_floor: 10.0,
        w_tau: 1.0,
        w_force: 1e-3,
        w_moment: 1e-2,
        ..FullBodyConfig::default()
    }
}
