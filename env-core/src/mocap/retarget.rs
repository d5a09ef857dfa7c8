//! Retargeting a [`Motion`] onto a [`Robot`]: a reference trajectory `q_ref(t)` in the robot's `q`
//! layout (see [`crate::model`]), with `v_ref`, `a_ref` and per-foot contact states.
//!
//! # Conventions
//! Mocap skeletons disagree on their rest poses and joint frames (the CMU skeletons rest in a
//! T-pose, the iClone dummy with its limbs pointing up and bone-aligned frames, the DeepMimic
//! humanoid standing), so no mocap joint rotation is copied. Instead every robot link is oriented
//! by **landmarks**, points the mocap's forward kinematics places exactly whatever its frames:
//! a [`JointMap`] pairs robot points (a link frame's point) with mocap joints, and
//! - a [`Segment::Frame`] orients a link by the triangle of landmarks `(a, b, c)`: the frame
//!   `F(a, b, c)` with first axis along `b − a` and third along `(b − a) × (c − a)`. The robot's own
//!   triangle in a calibration pose gives the constant `K = R_linkᵀ F` (link frame to triangle
//!   frame), so the link's target world orientation is `R = F_mocap K⁻¹`. Where the triangle
//!   degenerates (its angle at `a` below 6-11°, e.g. a straight knee), the target fades to the
//!   frame of `b − a` and an optional hint direction (the thigh's: ankle → toe, so a straight
//!   leg's twist follows the foot), and where that degenerates too (a straight arm) to the
//!   swing-only rotation: the link keeps its calibration orientation relative to its parent body,
//!   turned by the smallest rotation that points `b − a` along the mocap's. The frames must be
//!   rigid on the link for this to be exact: three landmarks per foot cannot see the ankle's roll
//!   about the ankle-toe line (a swinging foot rolls with its shank), and the thigh's twist is the
//!   knee's bend plane (or the foot's heading), as a human knee is a hinge.
//! - The joints between the parent body and the link are then solved from the relative rotation
//!   `M = R_parentᵀ R`: the root sets the base orientation; three revolute joints with orthogonal
//!   axes meeting at a point (the humanoid's waist, shoulders, hips, ankles) take the **Euler
//!   angles of `M` in the robot's own axis order**, `M = P R(a1,q1) R(a2,q2) R(a3,q3)` with `P` the
//!   joint placement's rotation, the same convention as the simulator's spherical joints
//!   ([`crate::sim::rapier::euler_angles`]; `q1`, `q3` in (−π, π], `q2` in [−π/2, π/2]).
//! - a [`Segment::Aim`] sets one revolute joint (knee, elbow): the angle about its axis that
//!   brings the link's bone `from → to` closest to the mocap's direction (the projection of both
//!   onto the plane normal to the axis).
//!
//! Segments are solved parents first, each against the orientation its parent actually reached.
//! Joint angles are unwrapped over time and then clipped to the URDF limits.
//!
//! # Root, scale and floor
//! The mocap positions are scaled by `s = robot leg length / mocap leg length` (hip-knee plus
//! knee-ankle of [`JointMap::leg`]) about the clip's floor point under the first frame's root: the
//! floor plane of [`Motion::contacts`] (estimated per clip) becomes z = 0 and the clip starts at
//! x = y = 0. The base is placed so the mean of the [`JointMap::root`] landmarks (points rigid on
//! the base link, e.g. the hip centres) sits on the scaled mocap mean. Planted feet (a face
//! contact, or an edge that is the only support) are then made level (their orientation keeps
//! only its heading, faded in and out over `flat_feet_time`; `level_feet` false keeps them), and
//! each frame in which the mocap has a foot down is shifted so the lowest sole corner of either
//! foot touches z = 0 (heights of the other frames are interpolated between them, and raised
//! where a sole would sink). Before all this the mocap's planted feet are held still by
//! [`Motion::correct_feet`]. A foot the mocap has planted that still stands above the floor (up
//! to `foot_reach`, 5 cm: the robot's legs are not the actor's, and DeepMimic's punch stood on
//! one foot with the other 1.7 cm up) is lowered onto it by its own leg (damped least squares on
//! the leg's joints, the foot's orientation kept; the drop tapers to 0 over `flat_feet_time`
//! around the planted frames, so the foot does not jump up when it lifts). The reference's contact states are then those
//! of the robot's own soles (`sole_contacts`): which corners are within 2 cm of the floor and
//! slower than 1 m/s.
//!
//! # Balance
//! With [`RetargetOptions::balance`] (the default) the frames then go through the balance filter
//! of [`super::balance`]: the pelvis moves horizontally (at most 10 cm) so that the centre of
//! pressure the motion demands stays 2 cm inside the support of its own soles, each foot held at
//! its world pose by its leg (a straight leg lowers the pelvis by up to 1 cm to reach). A frame
//! whose legs sit at their joint limits keeps its foot within a few mm of the pose; the frame is
//! raised if that would sink a sole. [`Reference::demands`] reports what each frame asks of the
//! ground.
//!
//! # Derivatives
//! `v_ref` and `a_ref` are the first two derivatives of a cubic least-squares fit over
//! `derivative_window` (0.2 s) of frames around each frame (Savitzky-Golay, [`super::smooth`]:
//! retargeted angles jitter, and central differences made that |a_ref| of 400-870 rad/s²), in the
//! `v` layout: the base's world position turned into the base frame (`R_kᵀ ṗ`, and `R_kᵀ p̈ − ω × v`
//! for the rate of those components, as the dynamics uses it), the base's rotation relative to
//! the frame's own (`log(R_kᵀ R_j)`, whose derivatives at `R_k` are the body angular velocity and
//! acceleration), and the unwrapped joint angles. Spherical triples take the Euler branch nearest
//! the previous frame (inside the limits), so an arm raised past the horizontal does not jump.
//! [`Reference::sample`] interpolates linearly (the base quaternion by slerp).

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

use super::balance::{self, BalanceOptions, Demand, Frames};
use super::contact::{ContactOptions, ContactState};
use super::correction::CorrectionOptions;
use super::error::MocapError;
use super::motion::Motion;
use super::quat;
use super::reach;
use super::smooth;
use crate::dynamics::{forward_kinematics, link_pose, Data};
use crate::model::humanoid::{ANKLE_HEIGHT, ANKLE_TO_TOE};
use crate::model::{BodyJoint, Robot, BASE_NQ, BASE_NV};
use crate::sim::rapier::{euler_angles, euler_rotation};

/// A robot point paired with a mocap joint.
#[derive(Clone, Debug, PartialEq)]
pub struct Landmark {
    /// The key segments use.
    pub name: String,
    /// Robot link and the point in its frame.
    pub link: String,
    pub point: Vector3<f64>,
    /// Mocap joint names that stand for it; the first the clip has is used (one per source
    /// skeleton family).
    pub mocap: Vec<String>,
}

/// How one robot link is oriented; see the module docs.
#[derive(Clone, Debug, PartialEq)]
pub enum Segment {
    /// Orientation of `link` from the landmark triangle `(a, b, c)`; solves the base (root link)
    /// or a spherical triple of revolute joints.
    Frame {
        link: String,
        a: String,
        b: String,
        c: String,
        /// A landmark pair `(from, to)` whose direction stands in for `c − a` where the triangle
        /// degenerates (the thigh's: ankle → toe, for a straight knee), before the swing-only
        /// fallback.
        hint: Option<(String, String)>,
    },
    /// Angle of the single revolute joint of `link` aiming its bone `from → to`.
    Aim {
        link: String,
        from: String,
        to: String,
    },
}

/// What maps a mocap skeleton onto a robot; [`JointMap::geta`] is the shipped humanoid's.
#[derive(Clone, Debug, PartialEq)]
pub struct JointMap {
    pub landmarks: Vec<Landmark>,
    /// Parents before children; the first orients the root link.
    pub segments: Vec<Segment>,
    /// Landmarks rigid on the base link that place it.
    pub root: Vec<String>,
    /// Hip, knee and ankle landmarks of one leg: the scale.
    pub leg: [String; 3],
    /// Robot foot links and the mocap foot (see [`super::Foot::name`]) each follows.
    pub feet: Vec<(String, String)>,
    /// Joint angles of the calibration pose (others at 0), where no triangle degenerates.
    pub calibration: Vec<(String, f64)>,
}

fn landmark(name: &str, link: &str, point: Vector3<f64>, mocap: [&str; 4]) -> Landmark {
    Landmark {
        name: name.into(),
        link: link.into(),
        point,
        mocap: mocap.iter().map(|s| s.to_string()).collect(),
    }
}

impl JointMap {
    /// The geta humanoid (either feet) from the CMU iClone and cgspeed BVH, CMU ASF/AMC and
    /// DeepMimic skeletons.
    pub fn geta() -> JointMap {
        let o = Vector3::zeros();
        let toe = Vector3::new(ANKLE_TO_TOE, 0.0, -ANKLE_HEIGHT);
        let mut landmarks = vec![landmark(
            "waist",
            "torso",
            o,
            ["CC_Base_Waist", "Spine", "upperback", "chest"],
        )];
        let mut segments = vec![
            Segment::Frame {
                link: "pelvis".into(),
                a: "r_hip".into(),
                b: "l_hip".into(),
                c: "waist".into(),
                hint: None,
            },
            Segment::Frame {
                link: "torso".into(),
                a: "r_shoulder".into(),
                b: "l_shoulder".into(),
                c: "waist".into(),
                hint: None,
            },
        ];
        for (s, cc, side, asf, dm) in [
            ("l", "L", "Left", "l", "left"),
            ("r", "R", "Right", "r", "right"),
        ] {
            let n = |x: &str| format!("{s}_{x}");
            let names = |c: &str, b: &str, a: &str, d: &str| {
                [
                    format!("CC_Base_{cc}_{c}"),
                    format!("{side}{b}"),
                    format!("{asf}{a}"),
                    format!("{dm}_{d}"),
                ]
            };
            for (key, link, point, m) in [
                ("hip", "thigh", o, names("Thigh", "UpLeg", "femur", "hip")),
                ("knee", "shank", o, names("Calf", "Leg", "tibia", "knee")),
                ("ankle", "foot", o, names("Foot", "Foot", "foot", "ankle")),
                (
                    "toe",
                    "foot",
                    toe,
                    names("MidToe1", "ToeBase_End", "toes_End", "toe"),
                ),
                (
                    "shoulder",
                    "upper_arm",
                    o,
                    names("Upperarm", "Arm", "humerus", "shoulder"),
                ),
                (
                    "elbow",
                    "forearm",
                    o,
                    names("Forearm", "ForeArm", "radius", "elbow"),
                ),
                ("wrist", "hand", o, names("Hand", "Hand", "wrist", "wrist")),
            ] {
                landmarks.push(Landmark {
                    name: n(key),
                    link: n(link),
                    point,
                    mocap: m.to_vec(),
                });
            }
            let frame =
                |link: &str, [a, b, c]: [&str; 3], hint: Option<(&str, &str)>| Segment::Frame {
                    link: n(link),
                    a: n(a),
                    b: n(b),
                    c: n(c),
                    hint: hint.map(|(f, t)| (n(f), n(t))),
                };
            let aim = |link: &str, from: &str, to: &str| Segment::Aim {
                link: n(link),
                from: n(from),
                to: n(to),
            };
            segments.extend([
                // The knee's bend plane; the foot's direction for a straight knee.
                frame("thigh", ["knee", "hip", "ankle"], Some(("ankle", "toe"))),
                aim("shank", "knee", "ankle"),
                frame("foot", ["ankle", "toe", "knee"], None),
                frame("upper_arm", ["elbow", "shoulder", "wrist"], None),
                aim("forearm", "elbow", "wrist"),
            ]);
        }
        JointMap {
            landmarks,
            segments,
            root: vec!["l_hip".into(), "r_hip".into()],
            leg: ["l_hip".into(), "l_knee".into(), "l_ankle".into()],
            feet: vec![
                ("l_foot".into(), "left".into()),
                ("r_foot".into(), "right".into()),
            ],
            calibration: vec![
                ("l_knee_pitch".into(), 0.6),
                ("r_knee_pitch".into(), 0.6),
                ("l_elbow_pitch".into(), -0.6),
                ("r_elbow_pitch".into(), -0.6),
            ],
        }
    }
}

/// Options of [`retarget`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RetargetOptions {
    pub contact: ContactOptions,
    /// Hold the mocap's planted feet first ([`Motion::correct_feet`]); `None` to skip.
    pub correction: Option<CorrectionOptions>,
    /// Make planted feet level (module docs, # Root, scale and floor; default true).
    pub level_feet: bool,
    /// Seconds over which a planted foot's levelling fades in and out (default 0.1).
    pub flat_feet_time: f64,
    /// Width (s) of the Savitzky-Golay window of `v_ref` and `a_ref` ([`super::smooth`]);
    /// 0 gives central differences (default 0.2).
    pub derivative_window: f64,
    /// The farthest (m) a foot the mocap has planted but the robot's leg leaves above the floor
    /// is lowered onto it by that leg (default 0.05; 0 for none, e.g. for a clip in the air).
    pub foot_reach: f64,
    /// The balance filter ([`super::balance`]) that moves the pelvis so the demanded centre of
    /// pressure stays in the support; `None` keeps the kinematic retarget as it is.
    pub balance: Option<BalanceOptions>,
}

impl Default for RetargetOptions {
    fn default() -> Self {
        RetargetOptions {
            contact: ContactOptions::default(),
            correction: Some(CorrectionOptions::default()),
            level_feet: true,
            flat_feet_time: 0.1,
            derivative_window: 0.2,
            foot_reach: 0.05,
            balance: Some(BalanceOptions::default()),
        }
    }
}

/// A retargeted reference trajectory; see the module docs.
#[derive(Clone, Debug)]
pub struct Reference {
    name: String,
    frame_time: f64,
    nq: usize,
    nv: usize,
    /// frames × nq, frames × nv, frames × nv.
    q: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    /// Robot foot links, and frames × feet contact states.
    feet: Vec<usize>,
    contacts: Vec<ContactState>,
    scale: f64,
    floor_height: f64,
    /// Half-width (frames) of the Savitzky-Golay window of `v` and `a`.
    window_half: usize,
}

impl Reference {
    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn frame_time(&self) -> f64 {
        self.frame_time
    }

    pub fn num_frames(&self) -> usize {
        self.q.len() / self.nq
    }

    /// `(num_frames − 1) × frame_time` (s).
    pub fn duration(&self) -> f64 {
        (self.num_frames() - 1) as f64 * self.frame_time
    }

    /// Mocap-to-robot length scale.
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// The clip's floor height in the mocap's (converted) frame, m.
    pub fn floor_height(&self) -> f64 {
        self.floor_height
    }

    /// Robot links of the feet whose contacts [`Reference::contacts`] reports.
    pub fn feet(&self) -> &[usize] {
        &self.feet
    }

    /// Frame `k`'s configuration, velocity and acceleration.
    pub fn frame(&self, k: usize) -> (&[f64], &[f64], &[f64]) {
        let (nq, nv) = (self.nq, self.nv);
        (
            &self.q[k * nq..(k + 1) * nq],
            &self.v[k * nv..(k + 1) * nv],
            &self.a[k * nv..(k + 1) * nv],
        )
    }

    fn locate(&self, t: f64) -> (usize, usize, f64) {
        let n = self.num_frames();
        if n == 1 || !t.is_finite() {
            return (0, 0, 0.0);
        }
        let u = (t / self.frame_time).clamp(0.0, (n - 1) as f64);
        let k = (u.floor() as usize).min(n - 2);
        (k, k + 1, u - k as f64)
    }

    /// `(q, v, a)` at time `t` (clamped to the clip), interpolated between frames.
    pub fn sample(&self, t: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let (mut q, mut v, mut a) = (vec![0.0; self.nq], vec![0.0; self.nv], vec![0.0; self.nv]);
        self.sample_into(t, &mut q, &mut v, &mut a);
        (q, v, a)
    }

    /// As [`Reference::sample`], into buffers of `nq`, `nv` and `nv` values.
    pub fn sample_into(&self, t: f64, q: &mut [f64], v: &mut [f64], a: &mut [f64]) {
        let (i, j, w) = self.locate(t);
        let (qa, va, aa) = self.frame(i);
        let (qb, vb, ab) = self.frame(j);
        let lerp = |out: &mut [f64], x: &[f64], y: &[f64]| {
            for ((o, x), y) in out.iter_mut().zip(x).zip(y) {
                *o = x + w * (y - x);
            }
        };
        lerp(q, qa, qb);
        lerp(v, va, vb);
        lerp(a, aa, ab);
        let r = quat::slerp(&base_rotation(qa), &base_rotation(qb), w);
        q[3..7].copy_from_slice(&[r.i, r.j, r.k, r.w]);
    }

    /// What each frame asks of the ground ([`super::balance`], # Demanded centre of pressure),
    /// with the support made of the sole corners lower than `support_height` (m). `robot` must be
    /// the one this reference was retargeted onto.
    pub fn demands(&self, robot: &Robot, support_height: f64) -> Result<Vec<Demand>, MocapError> {
        if robot.nq != self.nq || robot.nv != self.nv {
            return Err(MocapError::argument(
                "robot",
                format!(
                    "must be the reference's robot (nq {}, nv {}), got nq {}, nv {}",
                    self.nq, self.nv, robot.nq, robot.nv
                ),
            ));
        }
        let soles = self
            .feet
            .iter()
            .map(|&f| {
                robot.sole(f).map(|s| s.corners).ok_or_else(|| {
                    MocapError::argument("robot", format!("link {f} has no box sole"))
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let frames = Frames {
            robot,
            dt: self.frame_time,
            half: self.window_half,
            feet: &self.feet,
            soles: &soles,
        };
        Ok(balance::demands(&frames, &self.q, support_height))
    }

    /// Contact state of each foot of [`Reference::feet`] at time `t` (the nearest frame).
    pub fn contacts(&self, t: f64) -> &[ContactState] {
        let (i, j, w) = self.locate(t);
        let k = if w < 0.5 { i } else { j };
        let nf = self.feet.len();
        &self.contacts[k * nf..(k + 1) * nf]
    }
}

/// How close to the floor (m) a sole corner of the retargeted robot must be to touch.
pub const SOLE_TOUCH_HEIGHT: f64 = 0.02;

/// The fastest (m/s) a touching sole corner may move: a foot pivoting on its ball (a punch's
/// rear foot) still bears weight, a swing foot skimming the floor (~3 m/s) does not.
pub const SOLE_TOUCH_SPEED: f64 = 1.0;

/// Contact states of the robot's retargeted soles (`corners`: frames × feet): a corner touches
/// when it is within [`SOLE_TOUCH_HEIGHT`] of the floor and slower than [`SOLE_TOUCH_SPEED`]
/// (central differences); 3-4 touching corners make a face, 2 an edge, 1 a point. The tracker
/// forces these contacts at the robot's actual vertices, so they must be the robot's: the
/// mocap's own states called a foot rolling on its toes "none" (DeepMimic punch: both feet in the
/// air) and a foot 2.3 cm above the floor "face" (CMU 05_12).
fn sole_contacts(corners: &[[Vector3<f64>; 4]], feet: usize, dt: f64) -> Vec<ContactState> {
    touching(corners, feet, dt, SOLE_TOUCH_HEIGHT)
        .iter()
        .map(|t| match t.iter().filter(|&&c| c).count() {
            0 => ContactState::None,
            1 => ContactState::Point,
            2 => ContactState::Edge,
            _ => ContactState::Face,
        })
        .collect()
}

/// Which sole corners (`corners`: frames × feet) touch the floor: those lower than `height` and
/// slower than [`SOLE_TOUCH_SPEED`] (central differences).
pub(super) fn touching(
    corners: &[[Vector3<f64>; 4]],
    feet: usize,
    dt: f64,
    height: f64,
) -> Vec<[bool; 4]> {
    let nf = corners.len() / feet.max(1);
    let mut out = Vec::with_capacity(corners.len());
    for k in 0..nf {
        let (a, b) = (k.saturating_sub(1), (k + 1).min(nf.saturating_sub(1)));
        for f in 0..feet {
            out.push(std::array::from_fn(|c| {
                let p = corners[k * feet + f][c];
                let speed = if a == b {
                    0.0
                } else {
                    (corners[b * feet + f][c] - corners[a * feet + f][c]).norm()
                        / (dt * (b - a) as f64)
                };
                p.z < height && speed < SOLE_TOUCH_SPEED
            }));
        }
    }
    out
}

/// The Euler angles of `m` about `axes` ([`euler_angles`]) on the better of their two branches,
/// `(q1, q2, q3)` and `(q1 + π, π − q2, q3 + π)`: inside the joints' limits first, then nearest the
/// previous frame's angles. The principal branch alone keeps `q2` in [−π/2, π/2], so a shoulder
/// raised past the vertical (DeepMimic's punch) jumped to the other branch and into the limits.
fn euler_branch(
    robot: &Robot,
    joints: &[usize; 3],
    axes: &[Vector3<f64>; 3],
    m: &UnitQuaternion<f64>,
    last: Option<[f64; 3]>,
) -> [f64; 3] {
    use std::f64::consts::{PI, TAU};
    let wrap = |x: f64| x - TAU * ((x + PI) / TAU).floor();
    let e = euler_angles(axes, m);
    let alt = [wrap(e[0] + PI), wrap(PI - e[1]), wrap(e[2] + PI)];
    let cost = |c: &[f64; 3]| {
        let mut outside = 0.0;
        let mut distance = 0.0;
        for i in 0..3 {
            let l = robot.joints[joints[i]].limits;
            let (lo, hi) = (l.lower.min(l.upper), l.upper.max(l.lower));
            outside += (lo - c[i]).max(0.0) + (c[i] - hi).max(0.0);
            if let Some(p) = last {
                distance += wrap(c[i] - p[i]).abs();
            }
        }
        (outside, distance)
    };
    // Both branches are the same rotation; the check guards the axes' orthogonality assumption.
    let same = euler_rotation(axes, &alt).angle_to(m) < 1e-9;
    let (ce, ca) = (cost(&e), cost(&alt));
    if same && (ca.0 + 1e-9 < ce.0 || ((ca.0 - ce.0).abs() <= 1e-9 && ca.1 < ce.1)) {
        alt
    } else {
        e
    }
}

/// `v_ref`, `a_ref` of the frames `qs` (`nq` each) by cubic fits over `2 half + 1` frames: the
/// base's world position and its rotation relative to the frame's own (`log(R_kᵀ R_j)`, whose
/// first two derivatives at `R_k` are the body angular velocity and acceleration), and each
/// joint angle. The base's linear part is turned into the base frame, `v = R_kᵀ ṗ` and
/// `a = R_kᵀ p̈ − ω × v` (the rate of the base-frame components, as the dynamics uses it).
pub(super) fn derivatives(
    qs: &[f64],
    nq: usize,
    nv: usize,
    dt: f64,
    half: usize,
) -> (Vec<f64>, Vec<f64>) {
    let nf = qs.len() / nq;
    let frame = |k: usize| &qs[k * nq..(k + 1) * nq];
    let mut vs = vec![0.0; nf * nv];
    let mut acc = vec![0.0; nf * nv];
    if nf < 2 {
        return (vs, acc);
    }
    // Central differences (half = 0) are the 3-point fit.
    for (k, w) in smooth::windows(nf, half.max(1), dt).iter().enumerate() {
        let r = base_rotation(frame(k));
        let position = |j: usize| Vector3::from_column_slice(&frame(j)[..3]);
        let turn = |j: usize| quat::log(&(r.inverse() * base_rotation(frame(j))));
        let omega = w.apply_vec(1, turn);
        let lin = r.inverse() * w.apply_vec(1, position);
        let lin_acc = r.inverse() * w.apply_vec(2, position) - omega.cross(&lin);
        let v = &mut vs[k * nv..(k + 1) * nv];
        v[..3].copy_from_slice(lin.as_slice());
        v[3..6].copy_from_slice(omega.as_slice());
        let a = &mut acc[k * nv..(k + 1) * nv];
        a[..3].copy_from_slice(lin_acc.as_slice());
        a[3..6].copy_from_slice(w.apply_vec(2, turn).as_slice());
        for j in 0..nv - BASE_NV {
            let angle = |i: usize| frame(i)[BASE_NQ + j];
            vs[k * nv + BASE_NV + j] = w.apply(1, angle);
            acc[k * nv + BASE_NV + j] = w.apply(2, angle);
        }
    }
    (vs, acc)
}

fn base_rotation(q: &[f64]) -> UnitQuaternion<f64> {
    UnitQuaternion::new_normalize(nalgebra::Quaternion::new(q[6], q[3], q[4], q[5]))
}

/// The frame of triangle `(a, b, c)` and the sine of its angle at `a` (how well the frame is
/// defined: 0 when the three points are collinear).
fn triangle_frame(a: &Vector3<f64>, b: &Vector3<f64>, c: &Vector3<f64>) -> (Matrix3<f64>, f64) {
    plane_frame(&(b - a), &(c - a))
}

/// The frame with first axis along `u` and third along `u × w`, and the sine of their angle.
fn plane_frame(u: &Vector3<f64>, w: &Vector3<f64>) -> (Matrix3<f64>, f64) {
    let e1 = u.normalize();
    let n = e1.cross(w);
    let sin_a = n.norm() / w.norm().max(1e-12);
    // A straight limb spans no plane: any normal to u will do, but not z for a vertical u.
    let e3 = if n.norm() > 1e-12 {
        n.normalize()
    } else if e1.z.abs() < 0.9 {
        e1.cross(&Vector3::z()).normalize()
    } else {
        e1.cross(&Vector3::x()).normalize()
    };
    (Matrix3::from_columns(&[e1, e3.cross(&e1), e3]), sin_a)
}

/// `a` slerped toward `b` by `alpha`, and `a` itself at 0: a degenerate frame's `b` is arbitrary.
fn fade(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>, alpha: f64) -> UnitQuaternion<f64> {
    if alpha > 0.0 {
        quat::slerp(a, b, alpha)
    } else {
        *a
    }
}

fn rot(m: &Matrix3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*m))
}

/// A robot-side segment, resolved (a dozen per robot: the variants' sizes do not matter).
#[allow(clippy::large_enum_variant)]
enum Solved {
    Root {
        k: UnitQuaternion<f64>,
        tri: [usize; 3],
        placement: UnitQuaternion<f64>,
    },
    Spherical {
        link: usize,
        tri: [usize; 3],
        k: UnitQuaternion<f64>,
        /// The hint pair and its frame's constant, as `k` for the triangle.
        hint: Option<([usize; 2], UnitQuaternion<f64>)>,
        /// Calibration orientation of the link relative to the parent body, and the bone `b − a`
        /// in the link frame (the swing-only fallback).
        rel: UnitQuaternion<f64>,
        bone: Vector3<f64>,
        /// Parent body of the triple, the first joint's placement rotation, joints and axes.
        parent: usize,
        placement: UnitQuaternion<f64>,
        joints: [usize; 3],
        axes: [Vector3<f64>; 3],
        /// Index into the feet (levelled when planted).
        foot: Option<usize>,
    },
    Aim {
        from: usize,
        to: usize,
        parent: usize,
        placement: UnitQuaternion<f64>,
        joint: usize,
        axis: Vector3<f64>,
        bone: Vector3<f64>,
    },
}

fn revolute_axis(robot: &Robot, body: usize) -> Option<Vector3<f64>> {
    match robot.bodies[body].joint {
        BodyJoint::Revolute { axis } => Some(axis),
        _ => None,
    }
}

fn world_rot(data: &Data, body: usize) -> UnitQuaternion<f64> {
    rot(&data.world_from_body[body].rotation)
}

/// Retargets `motion` onto `robot` with `map`; see the module docs.
pub fn retarget(
    motion: &Motion,
    robot: &Robot,
    map: &JointMap,
    options: &RetargetOptions,
) -> Result<Reference, MocapError> {
    let source = motion.name().to_string();
    let err = |m: String| MocapError::new(&source, None, m);
    if !(options.foot_reach.is_finite() && options.foot_reach >= 0.0) {
        return Err(MocapError::argument(
            "foot_reach",
            format!("must be >= 0 m, got {}", options.foot_reach),
        ));
    }
    if !(options.derivative_window.is_finite() && options.derivative_window >= 0.0) {
        return Err(MocapError::argument(
            "derivative_window",
            format!("must be >= 0 s, got {}", options.derivative_window),
        ));
    }
    if !(options.flat_feet_time.is_finite() && options.flat_feet_time >= 0.0) {
        return Err(MocapError::argument(
            "flat_feet_time",
            format!("must be >= 0 s, got {}", options.flat_feet_time),
        ));
    }
    // Resolve names on both sides, collecting everything missing.
    let skeleton = motion.skeleton();
    let mut missing_mocap = Vec::new();
    let mut missing_links = Vec::new();
    let mut marks = Vec::with_capacity(map.landmarks.len());
    for l in &map.landmarks {
        let m = l.mocap.iter().find_map(|n| skeleton.index(n));
        if m.is_none() {
            missing_mocap.push(format!("{} (one of {})", l.name, l.mocap.join(", ")));
        }
        let link = robot.link_index(&l.link).ok();
        if link.is_none() {
            missing_links.push(l.link.clone());
        }
        marks.push((m.unwrap_or(0), link.unwrap_or(0)));
    }
    if !missing_links.is_empty() {
        return Err(err(format!(
            "the robot {:?} lacks the links of the joint map: {}",
            robot.name,
            missing_links.join(", ")
        )));
    }
    if !missing_mocap.is_empty() {
        return Err(err(format!(
            "the clip lacks joints the robot's joint map needs: {}",
            missing_mocap.join("; ")
        )));
    }
    let mark = |name: &str| {
        map.landmarks
            .iter()
            .position(|l| l.name == name)
            .ok_or_else(|| err(format!("joint map: no landmark {name:?}")))
    };
    let link_of = |name: &str| {
        robot
            .link_index(name)
            .map_err(|_| err(format!("joint map: the robot has no link {name:?}")))
    };

    // Contacts, floor and the corrected motion.
    let contacts = motion.contacts(&options.contact)?;
    let corrected;
    let motion = match &options.correction {
        Some(c) => {
            corrected = motion.correct_feet(&contacts, c)?;
            &corrected
        }
        None => motion,
    };
    let mut feet = Vec::new();
    for (link, mocap_foot) in &map.feet {
        let f = contacts
            .feet
            .iter()
            .position(|f| &f.name == mocap_foot)
            .ok_or_else(|| err(format!("the clip has no foot {mocap_foot:?}")))?;
        feet.push((link_of(link)?, f));
    }

    // The robot in its calibration pose.
    let mut q_cal = robot.neutral();
    for (name, angle) in &map.calibration {
        let j = robot
            .joints
            .iter()
            .position(|j| &j.name == name)
            .ok_or_else(|| err(format!("joint map calibration: no joint {name:?}")))?;
        q_cal[BASE_NQ + j] = *angle;
    }
    let mut data = Data::new(robot);
    forward_kinematics(robot, &mut data, &q_cal);
    let robot_point = |data: &Data, i: usize| {
        let l = &robot.links[marks[i].1];
        data.world_from_body[l.body].act_point(&l.placement.act_point(&map.landmarks[i].point))
    };
    let cal: Vec<Vector3<f64>> = (0..marks.len()).map(|i| robot_point(&data, i)).collect();
    let leg = [mark(&map.leg[0])?, mark(&map.leg[1])?, mark(&map.leg[2])?];
    let robot_leg = (cal[leg[1]] - cal[leg[0]]).norm() + (cal[leg[2]] - cal[leg[1]]).norm();

    let mut solved = Vec::with_capacity(map.segments.len());
    for (s, seg) in map.segments.iter().enumerate() {
        match seg {
            Segment::Frame {
                link,
                a,
                b,
                c,
                hint,
            } => {
                let li = link_of(link)?;
                let l = &robot.links[li];
                let placement = rot(&l.placement.rotation);
                let tri = [mark(a)?, mark(b)?, mark(c)?];
                let (f, _) = triangle_frame(&cal[tri[0]], &cal[tri[1]], &cal[tri[2]]);
                let r_link = world_rot(&data, l.body) * placement;
                let k = r_link.inverse() * rot(&f);
                if s == 0 {
                    if l.body != 0 {
                        return Err(err(format!(
                            "joint map: the first segment must orient the root link, not {link:?}"
                        )));
                    }
                    solved.push(Solved::Root { k, tri, placement });
                    continue;
                }
                let b3 = l.body;
                let chain = robot.bodies[b3]
                    .parent
                    .and_then(|b2| robot.bodies[b2].parent.map(|b1| (b1, b2)));
                let spherical = chain.and_then(|(b1, b2)| {
                    let axes = [
                        revolute_axis(robot, b1)?,
                        revolute_axis(robot, b2)?,
                        revolute_axis(robot, b3)?,
                    ];
                    let ident = |b: usize| {
                        (robot.bodies[b].joint_placement.rotation - Matrix3::identity()).norm()
                            < 1e-9
                    };
                    let orthogonal = axes[0].dot(&axes[1]).abs() < 1e-9
                        && axes[1].dot(&axes[2]).abs() < 1e-9
                        && axes[0].dot(&axes[2]).abs() < 1e-9;
                    (ident(b2) && ident(b3) && orthogonal).then_some((b1, b2, axes))
                });
                let Some((b1, b2, axes)) = spherical else {
                    return Err(err(format!(
                        "joint map: link {link:?} is not below three orthogonal revolute joints meeting at a point"
                    )));
                };
                let parent = robot.bodies[b1].parent.unwrap_or(0);
                let bone = r_link.inverse() * (cal[tri[1]] - cal[tri[0]]).normalize();
                let hint = match hint {
                    Some((from, to)) => {
                        let h = [mark(from)?, mark(to)?];
                        let (f, _) =
                            plane_frame(&(cal[tri[1]] - cal[tri[0]]), &(cal[h[1]] - cal[h[0]]));
                        Some((h, r_link.inverse() * rot(&f)))
                    }
                    None => None,
                };
                solved.push(Solved::Spherical {
                    link: li,
                    tri,
                    k,
                    hint,
                    rel: world_rot(&data, parent).inverse() * r_link,
                    bone,
                    parent,
                    placement: rot(&robot.bodies[b1].joint_placement.rotation),
                    joints: [b1 - 1, b2 - 1, b3 - 1],
                    axes,
                    foot: feet.iter().position(|&(f, _)| f == li),
                })
            }
            Segment::Aim { link, from, to } => {
                let l = &robot.links[link_of(link)?];
                let b = l.body;
                let axis = revolute_axis(robot, b).ok_or_else(|| {
                    err(format!(
                        "joint map: link {link:?} is not moved by a revolute joint"
                    ))
                })?;
                let (from, to) = (mark(from)?, mark(to)?);
                let bone = world_rot(&data, b).inverse() * (cal[to] - cal[from]);
                solved.push(Solved::Aim {
                    from,
                    to,
                    parent: robot.bodies[b].parent.unwrap_or(0),
                    placement: rot(&robot.bodies[b].joint_placement.rotation),
                    joint: b - 1,
                    axis,
                    bone,
                });
            }
        }
    }
    let root_marks: Vec<usize> = map.root.iter().map(|r| mark(r)).collect::<Result<_, _>>()?;
    if root_marks.is_empty() {
        return Err(err("joint map: no root landmarks".into()));
    }
    // Root landmarks in the base frame.
    let base_cal = &data.world_from_body[0];
    let root_local = root_marks
        .iter()
        .map(|&i| base_cal.inverse().act_point(&cal[i]))
        .sum::<Vector3<f64>>()
        / root_marks.len() as f64;

    // Mocap landmark positions, scaled about the floor point under the first root position.
    let (nf, nj) = (motion.num_frames(), motion.num_joints());
    let pos = motion.frame_positions();
    let bone =
        |k: usize, x: usize, y: usize| (pos[k * nj + marks[y].0] - pos[k * nj + marks[x].0]).norm();
    let mocap_leg = bone(0, leg[0], leg[1]) + bone(0, leg[1], leg[2]);
    if mocap_leg < 1e-6 {
        return Err(err("the clip's leg has zero length".into()));
    }
    let scale = robot_leg / mocap_leg;
    let start = root_marks
        .iter()
        .map(|&i| pos[marks[i].0])
        .sum::<Vector3<f64>>()
        / root_marks.len() as f64;
    let floor = contacts.floor;
    let scaled = |k: usize, i: usize| {
        let p = pos[k * nj + marks[i].0];
        Vector3::new(p.x - start.x, p.y - start.y, p.z - floor.height_at(&p)) * scale
    };

    // How level each planted foot is made, per frame: its face contacts, blurred over the fade.
    let half = (options.flat_feet_time / motion.frame_time()).round() as isize;
    // A foot on an edge that is the only support is levelled too: no one stands on a heel edge
    // alone (cmu_05_12's stance foot pitched 9° up for 0.7 s while the other foot
    // was in the air), and a robot cannot balance on one.
    let planted = |k: usize, f: usize| {
        let state = contacts.state(k, f);
        let alone =
            (0..contacts.num_feet()).all(|o| o == f || contacts.state(k, o) == ContactState::None);
        let level = state == ContactState::Face || (state == ContactState::Edge && alone);
        (options.level_feet && level) as u8 as f64
    };
    let level: Vec<Vec<f64>> = feet
        .iter()
        .map(|&(_, f)| {
            (0..nf as isize)
                .map(|k| {
                    let (mut s, mut w) = (0.0, 0.0);
                    for d in -half..=half {
                        let kk = (k + d).clamp(0, nf as isize - 1) as usize;
                        let wt = (half + 1 - d.abs()) as f64;
                        s += wt * planted(kk, f);
                        w += wt;
                    }
                    s / w
                })
                .collect()
        })
        .collect();

    let (nq, nv) = (robot.nq, robot.nv);
    let mut qs = vec![0.0; nf * nq];
    for k in 0..nf {
        let previous = (k > 0).then(|| qs[(k - 1) * nq..k * nq].to_vec());
        let q = &mut qs[k * nq..(k + 1) * nq];
        q.copy_from_slice(&robot.neutral());
        let p = |i: usize| scaled(k, i);
        for s in &solved {
            forward_kinematics(robot, &mut data, q);
            match s {
                Solved::Root {
                    k: kr,
                    tri,
                    placement,
                } => {
                    let (f, _) = triangle_frame(&p(tri[0]), &p(tri[1]), &p(tri[2]));
                    let r_base = rot(&f) * kr.inverse() * placement.inverse();
                    let mean = root_marks.iter().map(|&i| p(i)).sum::<Vector3<f64>>()
                        / root_marks.len() as f64;
                    let origin = mean - r_base * root_local;
                    q[..3].copy_from_slice(origin.as_slice());
                    q[3..7].copy_from_slice(&[r_base.i, r_base.j, r_base.k, r_base.w]);
                }
                Solved::Spherical {
                    link,
                    tri,
                    k: kl,
                    hint,
                    rel,
                    bone,
                    parent,
                    placement,
                    joints,
                    axes,
                    foot,
                } => {
                    let (f, sin_a) = triangle_frame(&p(tri[0]), &p(tri[1]), &p(tri[2]));
                    let r_parent = world_rot(&data, *parent);
                    let tri_target = rot(&f) * kl.inverse();
                    // Swing-only: calibration orientation relative to the parent, bone aimed.
                    let swing0 = r_parent * rel;
                    let d = (p(tri[1]) - p(tri[0])).normalize();
                    let arc = UnitQuaternion::rotation_between(&(swing0 * bone), &d)
                        .unwrap_or_else(UnitQuaternion::identity);
                    // Fade from the triangle to the hint's frame, then to the swing-only.
                    let ramp = |sin: f64| ((sin - 0.1) / 0.1).clamp(0.0, 1.0);
                    let mut target = arc * swing0;
                    if let Some((h, kh)) = hint {
                        let (fh, sin_h) =
                            plane_frame(&(p(tri[1]) - p(tri[0])), &(p(h[1]) - p(h[0])));
                        target = fade(&target, &(rot(&fh) * kh.inverse()), ramp(sin_h));
                    }
                    let mut target = fade(&target, &tri_target, ramp(sin_a));
                    if let Some(fi) = foot {
                        let x = target * Vector3::x();
                        let heading =
                            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), x.y.atan2(x.x));
                        target = quat::slerp(&target, &heading, level[*fi][k]);
                    }
                    let l = &robot.links[*link];
                    let body_target = target * rot(&l.placement.rotation).inverse();
                    let m = placement.inverse() * r_parent.inverse() * body_target;
                    let last = previous.as_ref().map(|p| joints.map(|j| p[BASE_NQ + j]));
                    let e = euler_branch(robot, joints, axes, &m, last);
                    for (j, x) in joints.iter().zip(e) {
                        q[BASE_NQ + j] = x;
                    }
                }
                Solved::Aim {
                    from,
                    to,
                    parent,
                    placement,
                    joint,
                    axis,
                    bone,
                } => {
                    let frame = world_rot(&data, *parent) * placement;
                    let d = frame.inverse() * (p(*to) - p(*from));
                    let u = bone;
                    let y = axis.dot(&u.cross(&d));
                    let x = u.dot(&d) - axis.dot(u) * axis.dot(&d);
                    q[BASE_NQ + joint] = y.atan2(x);
                }
            }
        }
    }
    if let Some(i) = qs.iter().position(|x| !x.is_finite()) {
        let (k, c) = (i / nq, i % nq);
        let coordinate = if c < BASE_NQ {
            format!("root coordinate {c}")
        } else {
            format!("joint {:?}", robot.joints[c - BASE_NQ].name)
        };
        return Err(err(format!(
            "frame {k}: the mocap's landmarks leave {coordinate} undefined (coincident markers?)"
        )));
    }
    // Continuous, then within the limits.
    for j in 0..robot.joints.len() {
        let c = BASE_NQ + j;
        for k in 1..nf {
            let prev = qs[(k - 1) * nq + c];
            let x = &mut qs[k * nq + c];
            *x -= std::f64::consts::TAU * ((*x - prev) / std::f64::consts::TAU).round();
        }
        let l = robot.joints[j].limits;
        for k in 0..nf {
            let x = &mut qs[k * nq + c];
            *x = x.clamp(l.lower.min(l.upper), l.upper.max(l.lower));
        }
    }
    // Planted soles on z = 0.
    let soles: Vec<[Vector3<f64>; 4]> = feet
        .iter()
        .map(|&(link, _)| {
            robot.sole(link).map(|s| s.corners).ok_or_else(|| {
                err(format!(
                    "robot foot {:?} has no box sole",
                    robot.links[link].name
                ))
            })
        })
        .collect::<Result<_, _>>()?;
    // Sole corners of every frame (before the shift), frames × feet.
    let mut corners: Vec<[Vector3<f64>; 4]> = Vec::with_capacity(nf * feet.len());
    let mut shift: Vec<Option<f64>> = vec![None; nf];
    for (k, sh) in shift.iter_mut().enumerate() {
        let q = &qs[k * nq..(k + 1) * nq];
        forward_kinematics(robot, &mut data, q);
        let mut lowest = f64::INFINITY;
        for (fi, &(link, _)) in feet.iter().enumerate() {
            let l = &robot.links[link];
            let pose = data.world_from_body[l.body].compose(&l.placement);
            let world = soles[fi].map(|c| pose.act_point(&c));
            lowest = world.iter().fold(lowest, |m, c| m.min(c.z));
            corners.push(world);
        }
        // Either foot's lowest corner: the one in contact may not be the lower (a retargeted
        // swing foot reached 7 cm into the floor, a "planted" one hovered 2 cm above).
        if feet
            .iter()
            .any(|&(_, f)| contacts.state(k, f) != ContactState::None)
        {
            *sh = Some(-lowest);
        }
    }
    let known: Vec<usize> = (0..nf).filter(|&k| shift[k].is_some()).collect();
    for k in 0..nf {
        let dz = match (
            known.iter().rev().find(|&&i| i <= k),
            known.iter().find(|&&i| i >= k),
        ) {
            (Some(&a), Some(&b)) if a != b => {
                let w = (k - a) as f64 / (b - a) as f64;
                shift[a].unwrap_or(0.0) * (1.0 - w) + shift[b].unwrap_or(0.0) * w
            }
            (Some(&a), _) => shift[a].unwrap_or(0.0),
            (None, Some(&b)) => shift[b].unwrap_or(0.0),
            (None, None) => 0.0,
        };
        // Interpolated or held heights must not sink a sole into the floor either.
        let lowest = corners[k * feet.len()..(k + 1) * feet.len()]
            .iter()
            .flatten()
            .fold(f64::INFINITY, |m, c| m.min(c.z));
        let dz = if lowest.is_finite() {
            dz.max(-lowest)
        } else {
            dz
        };
        qs[k * nq + 2] += dz;
        for c in &mut corners[k * feet.len()..(k + 1) * feet.len()] {
            for p in c.iter_mut() {
                p.z += dz;
            }
        }
    }

    // Planted feet reach the floor (module docs, # Root, scale and floor), the drop tapered
    // over `flat_feet_time` on either side so a foot leaving the floor rises smoothly.
    let taper = (options.flat_feet_time / motion.frame_time()).round() as usize + 1;
    for (fi, &(link, f)) in feet.iter().enumerate() {
        let chain = reach::chain(robot, link);
        let low = |c: &[Vector3<f64>; 4]| c.iter().fold(f64::INFINITY, |m, p| m.min(p.z));
        let planted: Vec<f64> = (0..nf)
            .map(|k| {
                let h = low(&corners[k * feet.len() + fi]);
                let reach =
                    contacts.state(k, f) != ContactState::None && h > 0.0 && h < options.foot_reach;
                if reach {
                    h
                } else {
                    0.0
                }
            })
            .collect();
        for k in 0..nf {
            let drop = (k.saturating_sub(taper)..(k + taper + 1).min(nf))
                .map(|j| planted[j] * (1.0 - k.abs_diff(j) as f64 / taper as f64))
                .fold(0.0, f64::max);
            let c = &mut corners[k * feet.len() + fi];
            let drop = drop.min(low(c));
            if drop <= 0.0 {
                continue;
            }
            let q = &mut qs[k * nq..(k + 1) * nq];
            forward_kinematics(robot, &mut data, q);
            let mut goal = link_pose(robot, &data, link);
            goal.translation.z -= drop;
            reach::place_link(robot, &mut data, q, link, &goal, &chain);
            let pose = link_pose(robot, &data, link);
            *c = soles[fi].map(|p| pose.act_point(&p));
        }
    }

    let dt = motion.frame_time();
    let window_half = (options.derivative_window / (2.0 * dt)).round() as usize;
    if let Some(b) = &options.balance {
        let frames = Frames {
            robot,
            dt,
            half: window_half,
            feet: &feet.iter().map(|&(l, _)| l).collect::<Vec<_>>(),
            soles: &soles,
        };
        balance::balance(&frames, &mut qs, b);
        for (k, q) in qs.chunks_exact_mut(nq).enumerate() {
            forward_kinematics(robot, &mut data, q);
            let frame = &mut corners[k * feet.len()..(k + 1) * feet.len()];
            for ((c, &(link, _)), sole) in frame.iter_mut().zip(&feet).zip(&soles) {
                let pose = link_pose(robot, &data, link);
                *c = sole.map(|p| pose.act_point(&p));
            }
            // A leg held at its limits leaves its foot a few mm off; it must not sink.
            let sink = -frame.iter().flatten().fold(0.0f64, |m, c| m.min(c.z));
            q[2] += sink;
            frame.iter_mut().flatten().for_each(|c| c.z += sink);
        }
    }

    // Smoothed derivatives (module docs, # Derivatives).
    let (vs, acc) = derivatives(&qs, nq, nv, dt, window_half);
    let states = sole_contacts(&corners, feet.len(), dt);
    Ok(Reference {
        name: source.clone(),
        frame_time: dt,
        nq,
        nv,
        q: qs,
        v: vs,
        a: acc,
        feet: feet.iter().map(|&(l, _)| l).collect(),
        contacts: states,
        scale,
        floor_height: contacts.floor_height,
        window_half,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mocap::{Joint, JointDof, Skeleton};
    use crate::model::humanoid::{humanoid, Feet, ANKLE_TO_HEEL};

    /// (mocap joint, robot link, mocap parent, point in the link frame): a DeepMimic-named
    /// skeleton whose joints sit on the robot's own landmarks.
    fn robot_skeleton() -> Vec<(
        &'static str,
        &'static str,
        Option<&'static str>,
        Vector3<f64>,
    )> {
        let o = Vector3::zeros();
        let mut v = vec![
            ("root", "pelvis", None, o),
            ("chest", "torso", Some("root"), o),
        ];
        for (s, side) in [("l", "left"), ("r", "right")] {
            let leak = |x: String| -> &'static str { Box::leak(x.into_boxed_str()) };
            let n = |x: &str| leak(format!("{side}_{x}"));
            let l = |x: &str| leak(format!("{s}_{x}"));
            v.extend([
                (n("hip"), l("thigh"), Some("root"), o),
                (n("knee"), l("shank"), Some(n("hip")), o),
                (n("ankle"), l("foot"), Some(n("knee")), o),
                (
                    n("heel"),
                    l("foot"),
                    Some(n("ankle")),
                    Vector3::new(-ANKLE_TO_HEEL, 0.0, -ANKLE_HEIGHT),
                ),
                (
                    n("toe"),
                    l("foot"),
                    Some(n("ankle")),
                    Vector3::new(ANKLE_TO_TOE, 0.0, -ANKLE_HEIGHT),
                ),
                (n("shoulder"), l("upper_arm"), Some("chest"), o),
                (n("elbow"), l("forearm"), Some(n("shoulder")), o),
                (n("wrist"), l("hand"), Some(n("elbow")), o),
            ]);
        }
        v
    }

    /// The robot's own motion `q(t)` as a mocap clip: each joint at its landmark, rotated as the
    /// robot link.
    fn robot_motion(robot: &Robot, qs: &[Vec<f64>], dt: f64) -> Motion {
        let joints = robot_skeleton();
        let index = |n: &str| joints.iter().position(|j| j.0 == n).unwrap();
        let mut data = Data::new(robot);
        let world = |data: &Data, j: usize| {
            let (_, link, _, point) = joints[j];
            let pose = link_pose(robot, data, robot.link_index(link).unwrap());
            (pose.act_point(&point), rot(&pose.rotation))
        };
        forward_kinematics(robot, &mut data, &robot.neutral());
        let skeleton = Skeleton {
            joints: joints
                .iter()
                .enumerate()
                .map(|(j, &(name, _, parent, _))| {
                    let (p, _) = world(&data, j);
                    let parent = parent.map(index);
                    let offset = parent.map_or(p, |pi| p - world(&data, pi).0);
                    Joint {
                        name: name.into(),
                        parent,
                        offset,
                        dof: if parent.is_none() {
                            JointDof::Free
                        } else {
                            JointDof::Fixed
                        },
                    }
                })
                .collect(),
        };
        let (mut roots, mut rots) = (Vec::new(), Vec::new());
        for q in qs {
            forward_kinematics(robot, &mut data, q);
            let (root, _) = world(&data, 0);
            roots.push(root - skeleton.joints[0].offset);
            for (j, &(_, _, parent, _)) in joints.iter().enumerate() {
                let (_, r) = world(&data, j);
                rots.push(match parent {
                    None => r,
                    Some(p) => world(&data, index(p)).1.inverse() * r,
                });
            }
        }
        Motion::new("robot", skeleton, dt, roots, rots).unwrap()
    }

    /// Options for a clip in the air: no floor for a foot to reach, stand level or balance on (the
    /// clip's fitted floor lies under its lowest markers, which a slow sole touches now and then).
    fn in_the_air() -> RetargetOptions {
        RetargetOptions {
            correction: None,
            foot_reach: 0.0,
            level_feet: false,
            balance: None,
            ..RetargetOptions::default()
        }
    }

    fn joint(robot: &Robot, name: &str) -> usize {
        BASE_NQ + robot.joints.iter().position(|j| j.name == name).unwrap()
    }

    /// Regression: a limb held exactly straight spans no triangle, and the vertical leg's fallback
    /// frame (bone × z) was zero, so every joint below it came out NaN without an error.
    #[test]
    fn a_straight_vertical_leg_retargets_to_finite_angles() {
        let robot = humanoid(Feet::Flat);
        let qs: Vec<Vec<f64>> = (0..30)
            .map(|_| {
                let mut q = robot.neutral();
                q[2] = 1.5;
                q
            })
            .collect();
        let options = in_the_air();
        let motion = robot_motion(&robot, &qs, 1.0 / 60.0);
        let reference = retarget(&motion, &robot, &JointMap::geta(), &options).unwrap();
        for k in 0..reference.num_frames() {
            let (q, v, a) = reference.frame(k);
            assert!(
                q.iter().chain(v).chain(a).all(|x| x.is_finite()),
                "frame {k}"
            );
            for name in ["l_hip_pitch", "l_knee_pitch", "r_hip_pitch", "r_knee_pitch"] {
                let x = q[joint(&robot, name)];
                assert!(x.abs() < 1e-6, "frame {k}: {name} = {x}");
            }
        }
    }

    #[test]
    fn the_robots_own_motion_retargets_to_its_joint_angles() {
        let robot = humanoid(Feet::Flat);
        let dt = 1.0 / 60.0;
        // Every joint but the ankles' roll and yaw (which three landmarks per foot cannot see),
        // the elbows bent so the arm triangles stay well defined; the base flies at 1 m/s so
        // no foot is ever planted.
        let moving: Vec<(&str, f64, f64)> = vec![
            ("waist_pitch", 0.1, 0.2),
            ("waist_roll", -0.05, 0.1),
            ("waist_yaw", 0.1, 0.3),
            ("l_hip_pitch", -0.3, 0.4),
            ("l_hip_roll", 0.1, 0.1),
            ("l_hip_yaw", 0.05, 0.2),
            ("l_knee_pitch", 0.7, 0.4),
            ("l_ankle_pitch", -0.2, 0.3),
            ("r_hip_pitch", -0.1, -0.4),
            ("r_hip_roll", -0.1, 0.15),
            ("r_hip_yaw", -0.1, 0.2),
            ("r_knee_pitch", 0.5, 0.3),
            ("r_ankle_pitch", 0.1, -0.2),
            ("l_shoulder_pitch", -0.3, 0.5),
            ("l_shoulder_roll", 0.4, 0.3),
            ("l_shoulder_yaw", 0.2, 0.4),
            ("l_elbow_pitch", -0.9, 0.3),
            ("r_shoulder_pitch", 0.2, -0.4),
            ("r_shoulder_roll", -0.5, 0.2),
            ("r_shoulder_yaw", -0.1, 0.3),
            ("r_elbow_pitch", -1.0, 0.2),
        ];
        let qs: Vec<Vec<f64>> = (0..240)
            .map(|k| {
                let t = k as f64 * dt;
                let mut q = robot.neutral();
                q[0] = t;
                q[2] = 1.5;
                let r = UnitQuaternion::from_euler_angles(0.1 * t.sin(), 0.05, 0.3 * t);
                q[3..7].copy_from_slice(&[r.i, r.j, r.k, r.w]);
                for (i, (name, mid, amp)) in moving.iter().enumerate() {
                    q[joint(&robot, name)] = mid + amp * (3.0 * t + i as f64).sin();
                }
                q
            })
            .collect();
        let motion = robot_motion(&robot, &qs, dt);
        let options = in_the_air();
        let reference = retarget(&motion, &robot, &JointMap::geta(), &options).unwrap();
        assert!((reference.scale() - 1.0).abs() < 1e-12);
        assert_eq!(reference.num_frames(), qs.len());
        assert!(reference
            .contacts(1.0)
            .iter()
            .all(|&c| c == ContactState::None));
        let (mut worst, mut worst_turn) = (0.0f64, 0.0f64);
        for (k, q) in qs.iter().enumerate() {
            let (r, _, _) = reference.frame(k);
            for j in BASE_NQ..robot.nq {
                worst = worst.max((r[j] - q[j]).abs());
            }
            let turn = base_rotation(r).angle_to(&base_rotation(q));
            worst_turn = worst_turn.max(turn);
        }
        // The floor plane fitted to this flying clip's lowest markers tilts by ~1e-4 rad, which
        // shears the heights by as much; any convention error shows at 1e-2 rad and more.
        assert!(worst < 2e-4, "joint angles off by up to {worst} rad");
        assert!(
            worst_turn < 2e-4,
            "base orientation off by up to {worst_turn} rad"
        );
    }

    #[test]
    fn the_demanded_cop_of_a_swaying_pose_is_the_cart_tables() {
        // A fixed pose translated as x = A sin(ωt): its momentum is m ẋ and its angular momentum
        // about the COM zero, so the ground must push at p_x = c_x + c_z A ω² sin(ωt) / g.
        let robot = humanoid(Feet::Flat);
        let (dt, amp, omega) = (1.0 / 60.0, 0.05, std::f64::consts::PI);
        let qs: Vec<Vec<f64>> = (0..240)
            .map(|k| {
                let mut q = robot.neutral();
                q[0] = amp * (omega * k as f64 * dt).sin();
                q[2] = 1.0;
                // Bent limbs: a straight one's landmarks are collinear.
                for (name, angle) in [
                    ("knee_pitch", 0.4),
                    ("elbow_pitch", -0.5),
                    ("hip_roll", 0.1),
                ] {
                    for side in ["l", "r"] {
                        q[joint(&robot, &format!("{side}_{name}"))] = angle;
                    }
                }
                q
            })
            .collect();
        let options = RetargetOptions {
            correction: None,
            foot_reach: 0.0,
            balance: None,
            ..RetargetOptions::default()
        };
        let reference = retarget(
            &robot_motion(&robot, &qs, dt),
            &robot,
            &JointMap::geta(),
            &options,
        )
        .unwrap();
        let demands = reference.demands(&robot, 0.005).unwrap();
        let mut worst: f64 = 0.0;
        // The Savitzky-Golay fits of the ends are one-sided; the inner frames are the test.
        for (k, d) in demands.iter().enumerate().take(230).skip(10) {
            let sway = d.com.z * amp * omega * omega * (omega * k as f64 * dt).sin() / 9.81;
            let cop = d.cop.expect("a swaying pose needs an upward force");
            worst = worst
                .max((cop.x - d.com.x - sway).abs())
                .max((cop.y - d.com.y).abs());
            assert!(
                (d.normal_force - 1.0).abs() < 1e-6,
                "f_z / m g = {}",
                d.normal_force
            );
        }
        // Of a 4 cm sway; the 0.2 s cubic fit of a 0.5 Hz sine is good to ~0.1%.
        assert!(worst < 1e-4, "COP off the cart-table's by up to {worst} m");
    }

    /// The robot flying (no foot planted) with joint `i` of `moving` at `mid + amp sin(3t + i)`.
    fn sine_motion(robot: &Robot, moving: &[(&str, f64, f64)], n: usize, dt: f64) -> Vec<Vec<f64>> {
        (0..n)
            .map(|k| {
                let t = k as f64 * dt;
                let mut q = robot.neutral();
                q[0] = t;
                q[2] = 1.5;
                for (i, (name, mid, amp)) in moving.iter().enumerate() {
                    q[joint(robot, name)] = mid + amp * (3.0 * t + i as f64).sin();
                }
                q
            })
            .collect()
    }

    #[test]
    fn velocities_and_accelerations_are_the_analytic_derivatives_of_a_smooth_motion() {
        // The 0.2 s cubic fit attenuates a 3 rad/s sine's acceleration by ~4% (9 · 0.4 rad/s²
        // amplitude here); a wrong frame, sign or scale would be off by the whole amplitude.
        let robot = humanoid(Feet::Flat);
        let dt = 1.0 / 60.0;
        let moving = [
            ("l_hip_pitch", -0.3, 0.4),
            ("l_knee_pitch", 0.7, 0.4),
            ("r_hip_roll", -0.1, 0.15),
            ("r_knee_pitch", 0.6, 0.3),
            ("l_shoulder_pitch", -0.3, 0.5),
            ("l_elbow_pitch", -0.9, 0.3),
        ];
        let qs = sine_motion(&robot, &moving, 180, dt);
        let options = in_the_air();
        let motion = robot_motion(&robot, &qs, dt);
        let r = retarget(&motion, &robot, &JointMap::geta(), &options).unwrap();
        let (mut worst_v, mut worst_a, mut worst_base) = (0.0f64, 0.0f64, 0.0f64);
        let mut worst_frame = (0, Vec::new(), Vec::new());
        for k in 0..r.num_frames() {
            let t = k as f64 * dt;
            let (_, v, a) = r.frame(k);
            for (i, (name, _, amp)) in moving.iter().enumerate() {
                let iv = joint(&robot, name) - 1;
                let phase = 3.0 * t + i as f64;
                worst_v = worst_v.max((v[iv] - 3.0 * amp * phase.cos()).abs());
                worst_a = worst_a.max((a[iv] + 9.0 * amp * phase.sin()).abs());
            }
            // The base flies at 1 m/s along x without turning (its height follows the floor
            // shift of swinging feet the mocap calls planted, so z is left out).
            let base = (v[0] - 1.0).abs()
                + v[1].abs()
                + [a[0], a[1], v[3], v[4], v[5], a[3], a[4], a[5]]
                    .iter()
                    .map(|x| x.abs())
                    .sum::<f64>();
            if base > worst_base {
                worst_base = base;
                worst_frame = (k, v[..6].to_vec(), a[..6].to_vec());
            }
        }
        assert!(worst_v < 0.02, "joint rates off by up to {worst_v} rad/s");
        assert!(
            worst_a < 0.3,
            "joint accelerations off by up to {worst_a} rad/s²"
        );
        assert!(
            worst_base < 0.01,
            "base rates off by up to {worst_base}: {worst_frame:?}"
        );
    }

    #[test]
    fn an_arm_raised_past_the_horizontal_keeps_its_euler_branch() {
        // The shoulder's roll is the middle Euler axis: past ±π/2 the principal angles put the
        // pitch π away (into its limit); the branch nearest the previous frame follows the arm.
        let robot = humanoid(Feet::Flat);
        let dt = 1.0 / 60.0;
        let moving = [
            ("l_shoulder_roll", 1.6, 0.5),
            ("l_shoulder_pitch", -0.3, 0.2),
            ("l_elbow_pitch", -1.0, 0.2),
        ];
        let qs = sine_motion(&robot, &moving, 120, dt);
        let options = in_the_air();
        let motion = robot_motion(&robot, &qs, dt);
        let r = retarget(&motion, &robot, &JointMap::geta(), &options).unwrap();
        let (roll, pitch) = (
            joint(&robot, "l_shoulder_roll"),
            joint(&robot, "l_shoulder_pitch"),
        );
        let mut past = 0;
        for (k, q) in qs.iter().enumerate() {
            // Near the lock (roll = π/2) pitch and yaw trade off; compare away from it.
            if (q[roll] - std::f64::consts::FRAC_PI_2).abs() < 0.15 {
                continue;
            }
            past += usize::from(q[roll] > std::f64::consts::FRAC_PI_2);
            let (rq, _, _) = r.frame(k);
            assert!(
                (rq[pitch] - q[pitch]).abs() < 1e-3 && (rq[roll] - q[roll]).abs() < 1e-3,
                "frame {k}: pitch {} roll {} for {} {}",
                rq[pitch],
                rq[roll],
                q[pitch],
                q[roll]
            );
        }
        assert!(past > 20, "only {past} frames past the horizontal");
    }

    #[test]
    fn every_shipped_clip_retargets_onto_both_feet_with_planted_soles_on_the_floor() {
        for feet in [Feet::Flat, Feet::Geta] {
            let robot = humanoid(feet);
            let mut data = Data::new(&robot);
            for name in crate::mocap::clips::names() {
                let motion = crate::mocap::clips::load(name).unwrap();
                let r = retarget(
                    &motion,
                    &robot,
                    &JointMap::geta(),
                    &RetargetOptions::default(),
                )
                .unwrap_or_else(|e| panic!("{name}: {e}"));
                assert!(r.duration() > 0.5, "{name}");
                let mut planted = 0;
                for k in 0..r.num_frames() {
                    let (q, _, _) = r.frame(k);
                    assert!(q.iter().all(|x| x.is_finite()));
                    for (j, joint) in robot.joints.iter().enumerate() {
                        let x = q[BASE_NQ + j];
                        assert!(x >= joint.limits.lower - 1e-12 && x <= joint.limits.upper + 1e-12);
                    }
                    forward_kinematics(&robot, &mut data, q);
                    let states = r.contacts(k as f64 * r.frame_time());
                    let mut lowest = f64::INFINITY;
                    for (f, &link) in r.feet().iter().enumerate() {
                        let pose = link_pose(&robot, &data, link);
                        let foot = robot
                            .sole(link)
                            .unwrap()
                            .corners
                            .iter()
                            .map(|c| pose.act_point(c).z)
                            .fold(f64::INFINITY, f64::min);
                        lowest = lowest.min(foot);
                        if states[f] != ContactState::None {
                            assert!(
                                foot < SOLE_TOUCH_HEIGHT,
                                "{name} frame {k}: planted at {foot}"
                            );
                            planted += 1;
                        }
                    }
                    // A foot in contact stands on the floor, and neither sinks into it.
                    if states.iter().any(|&s| s != ContactState::None) {
                        // Exactly on it where the mocap has a foot down; frames between take
                        // interpolated heights, raised where a sole would sink (to 1 mm, as
                        // rapier's contacts sink: a foot lowered by its leg against a joint limit
                        // stops a little off).
                        assert!(
                            lowest > -1e-3 && lowest < SOLE_TOUCH_HEIGHT,
                            "{name} frame {k}: lowest sole at {lowest}"
                        );
                    }
                }
                assert!(planted > 0, "{name}: no planted foot");
            }
        }
    }

    #[test]
    fn a_planted_foot_the_robot_cannot_reach_is_lowered_by_its_leg() {
        // DeepMimic's punch starts on both feet; with the robot's proportions the right sole
        // hung 1.7 cm above the floor (so the robot started on one foot).
        let robot = humanoid(Feet::Flat);
        let motion = crate::mocap::clips::load("deepmimic_punch").unwrap();
        let r = retarget(
            &motion,
            &robot,
            &JointMap::geta(),
            &RetargetOptions::default(),
        )
        .unwrap();
        let mut data = Data::new(&robot);
        let (q, _, _) = r.frame(0);
        forward_kinematics(&robot, &mut data, q);
        assert_eq!(r.contacts(0.0), &[ContactState::Face, ContactState::Face]);
        for &link in r.feet() {
            let pose = link_pose(&robot, &data, link);
            for c in robot.sole(link).unwrap().corners {
                let z = pose.act_point(&c).z;
                assert!(z.abs() < 1e-3, "{}: corner at {z}", robot.links[link].name);
            }
        }
    }

    #[test]
    fn a_clip_without_the_mapped_joints_names_them() {
        let robot = humanoid(Feet::Flat);
        let motion = crate::mocap::clips::load("deepmimic_punch").unwrap();
        let mut map = JointMap::geta();
        map.landmarks[0].mocap = vec!["spine_base".into()];
        let e = retarget(&motion, &robot, &map, &RetargetOptions::default()).unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains("lacks joints") && text.contains("waist (one of spine_base)"),
            "{text}"
        );
        map = JointMap::geta();
        map.landmarks[1].link = "l_hoof".into();
        let e = retarget(&motion, &robot, &map, &RetargetOptions::default()).unwrap_err();
        assert!(e.to_string().contains("l_hoof"), "{e}");
    }
}
