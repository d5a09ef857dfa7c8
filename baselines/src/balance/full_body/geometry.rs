//! The humanoid as the controller sees it: foot links and the model ankle of each foot, joint
//! limits, the cylinder, and the simplified models' parameters lumped from the URDF.
//!
//! # Model ankle and COP plane (spec §1–2, §4)
//! * Flat feet: the flat-foot model's ankle lies on the sole line, so the model ankle is the real
//!   ankle (the `*_foot` origin) projected onto the sole, `ankle_height` below it. The COP plane is
//!   the sole plane, tangent to the cylinder.
//! * Geta feet: the tooth plates touch the cylinder at their inner edges, ±a_t from the middle of
//!   the two teeth (a_t = half the heel-to-toe length minus one tooth length). With the foot level
//!   those edges lie on a chord centred over the axis, so the geta model's hinge, at ρ =
//!   √(r0² − a_t²) + h_t from the axis (spec §2), is the point h_t above the middle of the teeth,
//!   (ankle_to_toe − ankle_to_heel)/2 ahead of the real ankle; h_t is the real ankle's height above
//!   the tooth plane. The COP plane is the tooth plane.
//!
//! # Lumped parameters ([`SimplifiedModels::derive`])
//! At the URDF's zero pose (standing straight, feet level): m1 and I1 are the mass and pitch inertia
//! (about the model ankle) of both feet, i.e. every body below the ankle-pitch joints; m2 is the rest
//! of the robot and I2 its pitch inertia about its own COM; l0 is the distance from the model ankle
//! to the whole-body COM in the sagittal plane (the measurement uses the whole-body COM, spec §4, so
//! the nominal length is measured the same way). The cylinder gives m0 = `cylinder_mass` and I0 its
//! axial inertia (solid: m r²/2, as the world's default). The frontal cart-pendulum has base mass
//! m1, pendulum mass m2 with the roll inertia of the body above the feet, and length the COM height
//! above the COP plane.
//!
//! # Flat feet: the foot-roll mode is reduced out ([`FLAT_HINGE`])
//! The flat-foot model (spec §1) has a foot-rocking mode ω = √(G1/I1) = 107 rad/s for this robot's
//! feet (I1 = 0.014 kg m²). At 2 ms no observer both resolves it and keeps the sampled loop stable,
//! so the slow observer left θ̂1 ringing undamped at that frequency, driven by the saturated LQR τ,
//! and (2.11)'s desired COP P0 + r0θ̂1 t(α) with it: the real sole rolled ±0.2 rad on the cylinder
//! and the robot fell within 0.75 s. The sagittal loop therefore runs the flat model's limit
//! I1 → 0 instead, which is exact for the slow modes: the θ1 row minus the θ2 row of the
//! linearization gives I1(θ̈0 + θ̈1) + G1 θ1 = −τ, so θ1 = −τ/G1 is slaved to the ankle torque,
//! and with θ2' = θ1 + θ2 (the link angle from the cylinder's radial line) the remaining rows are
//! the geta model's (spec §2) with ρ = r0 and h_t = 0: M1 = m0r0² + 4m1r0² + m2(2r0 + l0)², the
//! same M2, M3, G1. To first order the ankle stays on the circle at θ0 while the sole rolls
//! (a = c + r0 n(φ) − r0θ1 t(φ) = c + r0 n(θ0) + O(θ1²)). The COP offset is then (2.15) with
//! h_t = 0, s = −τ/f_n, the static foot balance G1θ1 = −τ with s = r0θ1.

use crate::control::ControlError;
use env_core::dynamics::{forward_kinematics, Data};
use env_core::model::humanoid::{self, Feet, FEET_LINKS, TOOTH_LENGTH};
use env_core::model::Robot;
use env_core::sim::models::{FrontalParams, GetaGeometry, SagittalParams};
use nalgebra::Vector3;

/// The rolling cylinder as the controller models it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CylinderParams {
    pub radius: f64,
    pub mass: f64,
    /// Inertia about the axis (kg m²).
    pub inertia: f64,
}

impl CylinderParams {
    /// A uniform solid cylinder (axial inertia m r²/2).
    pub fn solid(radius: f64, mass: f64) -> Result<Self, ControlError> {
        for (name, v) in [("cylinder_radius", radius), ("cylinder_mass", mass)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ControlError::InvalidValue {
                    name,
                    reason: format!("must be finite and > 0, got {v}"),
                });
            }
        }
        Ok(CylinderParams {
            radius,
            mass,
            inertia: 0.5 * mass * radius * radius,
        })
    }
}

/// The humanoid's feet and joints as the controller uses them.
#[derive(Clone, Debug)]
pub struct HumanoidGeometry {
    pub robot: Robot,
    pub feet: Feet,
    /// `l_foot`, `r_foot` link indices.
    pub foot_links: [usize; 2],
    /// Model ankle of each foot in its link frame (see the module doc).
    pub model_ankle: Vector3<f64>,
    /// The model ankle's projection onto the COP plane, in the foot link frame.
    pub plane_point: Vector3<f64>,
    /// Model ankle height above the COP plane (0 for flat feet, h_t for geta).
    pub h_t: f64,
    /// Half-spacing of the tooth contact edges (geta; 0 for flat feet).
    pub a_t: f64,
    /// The COP's range along the sole from `plane_point` (back, front): the outer tooth edges
    /// (geta) or the heel and toe (flat). A COP outside it tips the foot.
    pub support: [f64; 2],
    /// Joint indices (into `Robot::joints`) of the left and right ankle pitch and roll.
    pub ankle_pitch: [usize; 2],
    pub ankle_roll: [usize; 2],
    /// Per-joint effort limits and position limits, in `Robot::joints` order.
    pub effort: Vec<f64>,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
}

impl HumanoidGeometry {
    /// The shipped geta humanoid with `feet`.
    pub fn humanoid(feet: Feet) -> Self {
        Self::new(humanoid::humanoid(feet), feet).expect("the shipped humanoid has both feet")
    }

    /// A humanoid with the shipped robot's link and joint names (`l_foot`, `l_ankle_pitch`, ...).
    pub fn new(robot: Robot, feet: Feet) -> Result<Self, ControlError> {
        let link = |name: &str| {
            robot
                .link_index(name)
                .map_err(|e| ControlError::InvalidValue {
                    name: "robot",
                    reason: e.to_string(),
                })
        };
        let joint = |name: &str| {
            robot
                .joints
                .iter()
                .position(|j| j.name == name)
                .ok_or_else(|| ControlError::InvalidValue {
                    name: "robot",
                    reason: format!("has no joint {name:?}"),
                })
        };
        let foot_links = [link(FEET_LINKS[0])?, link(FEET_LINKS[1])?];
        let sole = robot
            .sole(foot_links[0])
            .ok_or_else(|| ControlError::InvalidValue {
                name: "robot",
                reason: "the foot link has no box collision, so it has no sole".into(),
            })?;
        let (model_ankle, plane_point, h_t, a_t, support) = match feet {
            Feet::Flat => {
                let p = Vector3::new(0.0, 0.0, -sole.ankle_height);
                (p, p, 0.0, 0.0, [-sole.ankle_to_heel, sole.ankle_to_toe])
            }
            Feet::Geta => {
                let mid = 0.5 * (sole.ankle_to_toe - sole.ankle_to_heel);
                let a_t = 0.5 * (sole.ankle_to_toe + sole.ankle_to_heel) - TOOTH_LENGTH;
                (
                    Vector3::new(mid, 0.0, 0.0),
                    Vector3::new(mid, 0.0, -sole.ankle_height),
                    sole.ankle_height,
                    a_t,
                    [-a_t, a_t],
                )
            }
        };
        let ankle_pitch = [joint("l_ankle_pitch")?, joint("r_ankle_pitch")?];
        let ankle_roll = [joint("l_ankle_roll")?, joint("r_ankle_roll")?];
        let effort = robot.joints.iter().map(|j| j.limits.effort).collect();
        let lower = robot.joints.iter().map(|j| j.limits.lower).collect();
        let upper = robot.joints.iter().map(|j| j.limits.upper).collect();
        Ok(HumanoidGeometry {
            robot,
            feet,
            foot_links,
            model_ankle,
            plane_point,
            h_t,
            a_t,
            support,
            ankle_pitch,
            ankle_roll,
            effort,
            lower,
            upper,
        })
    }

    pub fn num_joints(&self) -> usize {
        self.robot.joints.len()
    }

    /// Bodies at or below the ankle-pitch joints (the feet group of the simplified models).
    fn is_foot_body(&self, mut body: usize) -> bool {
        let roots = [self.ankle_pitch[0] + 1, self.ankle_pitch[1] + 1];
        loop {
            if roots.contains(&body) {
                return true;
            }
            match self.robot.bodies[body].parent {
                Some(p) => body = p,
                None => return false,
            }
        }
    }
}

/// The geta-model geometry of the flat-foot model's I1 → 0 limit (see the module doc): the hinge on
/// the sole line at the cylinder surface, ρ = r0, and the COP plane through it.
pub const FLAT_HINGE: GetaGeometry = GetaGeometry { a_t: 0.0, h_t: 0.0 };

/// Parameters of the three simplified models, lumped from the humanoid (see the module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimplifiedModels {
    pub sagittal: SagittalParams,
    /// The tooth geometry (geta feet only).
    pub geta: Option<GetaGeometry>,
    pub frontal: FrontalParams,
}

impl SimplifiedModels {
    /// The geta-model geometry the sagittal loop runs on: the teeth (geta) or [`FLAT_HINGE`] (flat).
    pub fn sagittal_hinge(&self) -> GetaGeometry {
        self.geta.unwrap_or(FLAT_HINGE)
    }

    pub fn derive(geometry: &HumanoidGeometry, cylinder: &CylinderParams, g: f64) -> Self {
        let robot = &geometry.robot;
        let mut data = Data::new(robot);
        forward_kinematics(robot, &mut data, &robot.neutral());
        let foot = &robot.links[geometry.foot_links[0]];
        let foot_pose = data.world_from_body[foot.body].compose(&foot.placement);
        let ankle = foot_pose.act_point(&geometry.model_ankle);
        let plane = foot_pose.act_point(&geometry.plane_point);

        let (mut m1, mut m2) = (0.0, 0.0);
        let (mut c_all, mut c_up) = (Vector3::zeros(), Vector3::zeros());
        for (i, b) in robot.bodies.iter().enumerate() {
            let c = data.world_from_body[i].act_point(&b.inertia.com);
            c_all += c * b.inertia.mass;
            if geometry.is_foot_body(i) {
                m1 += b.inertia.mass;
            } else {
                m2 += b.inertia.mass;
                c_up += c * b.inertia.mass;
            }
        }
        c_all /= m1 + m2;
        c_up /= m2;
        // Pitch (about y) and roll (about x) inertias about the given points.
        let (mut i1, mut i2, mut i_roll) = (0.0, 0.0, 0.0);
        for (i, b) in robot.bodies.iter().enumerate() {
            let pose = &data.world_from_body[i];
            let rot = pose.rotation * b.inertia.inertia_com * pose.rotation.transpose();
            let c = pose.act_point(&b.inertia.com);
            let m = b.inertia.mass;
            if geometry.is_foot_body(i) {
                let d = c - ankle;
                i1 += rot[(1, 1)] + m * (d.x * d.x + d.z * d.z);
            } else {
                let d = c - c_up;
                i2 += rot[(1, 1)] + m * (d.x * d.x + d.z * d.z);
                i_roll += rot[(0, 0)] + m * (d.y * d.y + d.z * d.z);
            }
        }
        let delta = c_all - ankle;
        let l0 = (delta.x * delta.x + delta.z * delta.z).sqrt();
        let sagittal = SagittalParams {
            m0: cylinder.mass,
            i0: cylinder.inertia,
            m1,
            i1,
            m2,
            i2,
            r0: cylinder.radius,
            l0,
            g,
        };
        let geta = (geometry.feet == Feet::Geta).then_some(GetaGeometry {
            a_t: geometry.a_t,
            h_t: geometry.h_t,
        });
        let frontal = FrontalParams {
            m_b: m1,
            m_p: m2,
            i_p: i_roll,
            l0: c_all.z - plane.z,
            g,
        };
        SimplifiedModels {
            sagittal,
            geta,
            frontal,
        }
    }
}
