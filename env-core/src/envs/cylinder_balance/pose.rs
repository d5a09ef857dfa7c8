//! The initial pose: the humanoid standing on top of the cylinder, facing +x, feet side by side
//! along the cylinder axis, in static balance (centre of mass above the contact).
//!
//! The posture is a slight crouch (knees 0.3 rad, elbows -0.2 rad) with the pelvis upright and the
//! soles level: ankle pitch = -(hip pitch + knee). The hip pitch is solved so that the whole-body
//! centre of mass lies straight above the contact: for flat feet the sole touches the cylinder's
//! top line directly under the ankle (the simplified flat model's upright equilibrium, contact
//! offset 0 on the sole); for geta feet the two teeth straddle the top, their inner edges resting
//! on the cylinder, so the centre of mass is put above the midpoint between the teeth.

use crate::dynamics::{center_of_mass, forward_kinematics, link_pose, Data};
use crate::env::EnvError;
use crate::model::humanoid::{Feet, TOOTH_LENGTH};
use crate::model::Robot;
use nalgebra::Vector3;

pub const KNEE_BEND: f64 = 0.3;
pub const ELBOW_BEND: f64 = -0.2;

fn joint(robot: &Robot, name: &str) -> Result<usize, EnvError> {
    robot
        .joints
        .iter()
        .position(|j| j.name == name)
        .ok_or_else(|| EnvError::config("robot", format!("has no joint {name:?}")))
}

/// Where the foot touches the cylinder, in the foot frame, and how high above the cylinder axis
/// that contact is when the sole is level.
pub fn foot_contact(
    robot: &Robot,
    feet: Feet,
    radius: f64,
) -> Result<(Vector3<f64>, f64), EnvError> {
    let foot = robot
        .link_index("l_foot")
        .map_err(|e| EnvError::config("robot", e.to_string()))?;
    let sole = robot
        .sole(foot)
        .ok_or_else(|| EnvError::config("robot", "l_foot has no box sole"))?;
    Ok(match feet {
        Feet::Flat => (Vector3::new(0.0, 0.0, -sole.ankle_height), radius),
        Feet::Geta => {
            // The teeth sit at the ends of the sole; their inner bottom edges are 2 d apart.
            let mid = 0.5 * (sole.ankle_to_toe - sole.ankle_to_heel);
            let d = 0.5 * (sole.ankle_to_toe + sole.ankle_to_heel) - TOOTH_LENGTH;
            if d >= radius {
                return Err(EnvError::config(
                    "cylinder_radius",
                    format!("must exceed the geta's inner tooth half-spacing {d} m"),
                ));
            }
            (
                Vector3::new(mid, 0.0, -sole.ankle_height),
                (radius * radius - d * d).sqrt(),
            )
        }
    })
}

/// The standing configuration (robot layout, `robot.nq` values) on a cylinder of `radius` whose
/// axis is the world y axis through (0, 0, radius).
pub fn standing_pose(robot: &Robot, feet: Feet, radius: f64) -> Result<Vec<f64>, EnvError> {
    let (contact, height) = foot_contact(robot, feet, radius)?;
    let idx = |n: &str| joint(robot, n).map(|j| crate::model::BASE_NQ + j);
    let pitch = [
        (
            idx("l_hip_pitch")?,
            idx("l_knee_pitch")?,
            idx("l_ankle_pitch")?,
        ),
        (
            idx("r_hip_pitch")?,
            idx("r_knee_pitch")?,
            idx("r_ankle_pitch")?,
        ),
    ];
    let foot = robot
        .link_index("l_foot")
        .map_err(|e| EnvError::config("robot", e.to_string()))?;
    let mut q = robot.neutral();
    for e in ["l_elbow_pitch", "r_elbow_pitch"] {
        q[idx(e)?] = ELBOW_BEND;
    }
    let mut data = Data::new(robot);
    // Horizontal offset of the centre of mass from the contact, for hip pitch h.
    let mut offset = |h: f64, q: &mut Vec<f64>| {
        for &(hip, knee, ankle) in &pitch {
            q[hip] = h;
            q[knee] = KNEE_BEND;
            q[ankle] = -(h + KNEE_BEND);
        }
        let com = center_of_mass(robot, &mut data, q);
        forward_kinematics(robot, &mut data, q);
        let c = link_pose(robot, &data, foot).act_point(&contact);
        (com.x - c.x, c)
    };
    // The offset grows monotonically as the hips extend (h from flexion -0.8 to extension 0.4).
    let (mut lo, mut hi) = (-0.8, 0.4);
    let (f_lo, _) = offset(lo, &mut q);
    let (f_hi, _) = offset(hi, &mut q);
    if f_lo.signum() == f_hi.signum() {
        return Err(EnvError::config(
            "robot",
            "no hip pitch in [-0.8, 0.4] puts the centre of mass above the feet",
        ));
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        let (f, _) = offset(mid, &mut q);
        if f.signum() == f_lo.signum() {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let (_, c) = offset(0.5 * (lo + hi), &mut q);
    // Put the contact on the cylinder: x = 0 (the top line), z = axis height + contact height.
    q[0] -= c.x;
    q[2] += radius + height - c.z;
    Ok(q)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::humanoid::humanoid;

    #[test]
    fn the_standing_pose_has_its_centre_of_mass_above_the_contact() {
        for feet in [Feet::Flat, Feet::Geta] {
            let robot = humanoid(feet);
            let q = standing_pose(&robot, feet, 0.254).unwrap();
            let mut data = Data::new(&robot);
            let com = center_of_mass(&robot, &mut data, &q);
            assert!(com.x.abs() < 1e-9, "{feet:?}: com x {}", com.x);
            assert!(com.y.abs() < 1e-9);
            let (contact, height) = foot_contact(&robot, feet, 0.254).unwrap();
            forward_kinematics(&robot, &mut data, &q);
            for name in ["l_foot", "r_foot"] {
                let f = link_pose(&robot, &data, robot.link_index(name).unwrap());
                let c = f.act_point(&contact);
                assert!(c.x.abs() < 1e-9 && (c.z - 0.254 - height).abs() < 1e-9);
                // Level soles.
                assert!((f.rotation - nalgebra::Matrix3::identity()).norm() < 1e-9);
            }
        }
    }
}
