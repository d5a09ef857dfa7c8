//! Typed readings of one `geta/CylinderBalance-v0` observation row (the env's documented layout).
//!
//! `observe="sensors"` (72 entries): [0:4] pelvis orientation (x, y, z, w), pelvis → world;
//! [4:7] pelvis angular velocity and [7:10] specific force, pelvis frame; [10:35] joint angles and
//! [35:60] joint rates in `Robot::joints` order; [60:66] and [66:72] the left and right ankle
//! force/torque: force then moment exerted on the foot by what it touches, in the foot link frame,
//! moment about the foot link origin (the ankle). `observe="privileged"` appends 19: pelvis position
//! and linear velocity (world), cylinder centre (world), orientation (x, y, z, w), linear and
//! angular velocity (world).

use crate::control::ControlError;
use nalgebra::{UnitQuaternion, Vector3};

/// Joints of the humanoid (the layout's fixed size).
pub const NUM_JOINTS: usize = 25;
pub const SENSOR_OBS_DIM: usize = 10 + 2 * NUM_JOINTS + 12;
pub const PRIVILEGED_OBS_DIM: usize = SENSOR_OBS_DIM + 19;

/// The privileged part: true pelvis and cylinder states.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Privileged {
    pub pelvis_position: Vector3<f64>,
    pub pelvis_velocity: Vector3<f64>,
    pub cylinder_centre: Vector3<f64>,
    pub cylinder_orientation: [f64; 4],
    pub cylinder_velocity: Vector3<f64>,
    pub cylinder_angular_velocity: Vector3<f64>,
}

/// One observation row, parsed.
#[derive(Clone, Debug, PartialEq)]
pub struct Observation {
    /// Pelvis orientation (x, y, z, w), normalised.
    pub pelvis_quat: [f64; 4],
    pub gyro: Vector3<f64>,
    pub specific_force: Vector3<f64>,
    pub q: [f64; NUM_JOINTS],
    pub qd: [f64; NUM_JOINTS],
    /// Ankle force and moment (about the ankle), foot frame: left, right.
    pub ft_force: [Vector3<f64>; 2],
    pub ft_moment: [Vector3<f64>; 2],
    pub privileged: Option<Privileged>,
}

impl Default for Observation {
    fn default() -> Self {
        Observation {
            pelvis_quat: [0.0, 0.0, 0.0, 1.0],
            gyro: Vector3::zeros(),
            specific_force: Vector3::zeros(),
            q: [0.0; NUM_JOINTS],
            qd: [0.0; NUM_JOINTS],
            ft_force: [Vector3::zeros(); 2],
            ft_moment: [Vector3::zeros(); 2],
            privileged: None,
        }
    }
}

fn v3(row: &[f64], i: usize) -> Vector3<f64> {
    Vector3::new(row[i], row[i + 1], row[i + 2])
}

impl Observation {
    /// Parses `row` (72 or 91 entries) in place. Errors name the row length or the non-finite entry.
    pub fn parse(&mut self, row: &[f64]) -> Result<(), ControlError> {
        if row.len() != SENSOR_OBS_DIM && row.len() != PRIVILEGED_OBS_DIM {
            return Err(ControlError::Shape {
                name: "obs",
                expected: format!(
                    "({SENSOR_OBS_DIM},) for observe=\"sensors\" or ({PRIVILEGED_OBS_DIM},) for \
                     observe=\"privileged\""
                ),
                got: (row.len(), 1),
            });
        }
        if let Some(i) = row.iter().position(|v| !v.is_finite()) {
            return Err(ControlError::InvalidValue {
                name: "obs",
                reason: format!("entry {i} is {}; observations must be finite", row[i]),
            });
        }
        // float32 observations leave the quaternion unit only to ~1e-7: normalise, reject garbage.
        if (row[0] * row[0] + row[1] * row[1] + row[2] * row[2] + row[3] * row[3]) < 0.25 {
            return Err(ControlError::InvalidValue {
                name: "obs",
                reason: "the pelvis quaternion [0:4] is not a unit quaternion".into(),
            });
        }
        let quat = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            row[3], row[0], row[1], row[2],
        ));
        self.pelvis_quat = [quat.i, quat.j, quat.k, quat.w];
        self.gyro = v3(row, 4);
        self.specific_force = v3(row, 7);
        self.q.copy_from_slice(&row[10..10 + NUM_JOINTS]);
        self.qd
            .copy_from_slice(&row[10 + NUM_JOINTS..10 + 2 * NUM_JOINTS]);
        let ft = 10 + 2 * NUM_JOINTS;
        for side in 0..2 {
            self.ft_force[side] = v3(row, ft + 6 * side);
            self.ft_moment[side] = v3(row, ft + 6 * side + 3);
        }
        self.privileged = (row.len() == PRIVILEGED_OBS_DIM).then(|| {
            let p = SENSOR_OBS_DIM;
            Privileged {
                pelvis_position: v3(row, p),
                pelvis_velocity: v3(row, p + 3),
                cylinder_centre: v3(row, p + 6),
                cylinder_orientation: [row[p + 9], row[p + 10], row[p + 11], row[p + 12]],
                cylinder_velocity: v3(row, p + 13),
                cylinder_angular_velocity: v3(row, p + 16),
            }
        });
        Ok(())
    }
}
