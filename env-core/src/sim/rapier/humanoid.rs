//! A [`Robot`] (the shipped humanoid, flat or geta feet) as a rapier reduced-coordinate multibody,
//! and the map between rapier's joint coordinates and the robot's `q`/`v` layout (see
//! [`crate::model`]).
//!
//! # Modelling choices
//! - **Spherical joints.** Three revolute joints whose axes are mutually orthogonal and meet at a
//!   point (identity origins between them, the two intermediate links massive only at the pivot,
//!   without collisions and with one child each) become one rapier spherical joint: the humanoid's
//!   waist, shoulders, hips and ankles (7 spherical + 4 revolute joints, 11 rapier links instead of
//!   25, see `shared/notes/rapier.md` for why). The intermediate links' mass is merged into the
//!   child link. Their centres of mass sit at the pivot, so the translational dynamics are exact;
//!   the difference is their rotational inertia (isotropic, 2e-5 to 8e-5 kg m² in the shipped
//!   URDF) turning with the child instead of with the intermediate link, under 1e-3 of any child's
//!   inertia about its joint. The joint's three URDF angles are the Euler angles of its relative
//!   rotation in the URDF's axis order, `R = R(a1, q1) R(a2, q2) R(a3, q3)`; their rates solve the
//!   3x3 system `ω_rel = A q̇`, `A = [a1, R(a1,q1) a2, R(a1,q1) R(a2,q2) a3]`, singular at
//!   `cos q2 = 0` (gimbal lock of the middle axis, outside the hip, ankle and waist ranges).
//! - **Torques** are torque pairs (see [`super::actuation`]). For a revolute joint `τ a`; for a
//!   spherical joint the torque vector `T` whose generalized forces on the three Euler angles are the
//!   three joint torques, `Aᵀ T = τ`, i.e. `T = A⁻ᵀ τ`. (`Σ τ_j a_j` is that only while the axes
//!   are orthogonal, `q2 = 0`; away from it, it gives the Euler angles the forces `Aᵀ A τ`.) Each
//!   joint torque is clipped to its URDF effort limit times [`HumanoidConfig::torque_limit_scale`].
//! - **Joint limits**: every URDF range is a stop. Rapier enforces the revolute joints' (knees,
//!   elbows) on their coordinates. A spherical joint's own coordinates are its integrated angular
//!   velocity, so its three ranges are put on its Euler angles instead, as constraints on the rows
//!   of `A⁻¹` (the vendored rapier's `EulerLimits`, `vendor/README.md`). Both kinds are rapier's
//!   soft velocity-level stops: a joint driven into one overshoots by a little, which
//!   [`Humanoid::limit_violation`] reports.
//! - **Self-collision** is off (the multibody's self-contacts are disabled); each link keeps the
//!   URDF's collision primitives (box, sphere, capsule, cylinder) for contacts with the world.
//! - **Damping**: rapier's default 0.1 per DOF is zeroed; [`HumanoidConfig::joint_damping`] sets an
//!   optional viscous joint damping (N m s/rad, implicit in rapier's solver) on every joint DOF.
//! - **Root body frame at the pelvis centre of mass.** Rapier 0.36.1 integrates a free root's
//!   linear DOFs as the velocity of the root body's frame origin (`MultibodyJoint::integrate`
//!   adds them to the translation coordinates) while its Jacobians, and so its mass matrix and
//!   every link velocity, take them as the root's centre-of-mass velocity (the root link gets no
//!   `shift23`). The two agree only if that origin is the centre of mass, so the root body's frame
//!   is the URDF pelvis frame moved to the pelvis centre of mass (same axes);
//!   [`Humanoid::base_pose`], [`Humanoid::state`] and [`Humanoid::set_state`] map back to the
//!   URDF frame. Non-root links are not affected: their DOFs are joint rates, and their Jacobians
//!   shift from the parent's centre of mass to the joint and on to their own centre of mass.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use rapier3d_f64::prelude::*;

use super::multibody::{BuiltMultibody, ColliderSpec, JointSpec, LinkSpec, MultibodySpec};
use super::world::World;
use crate::env::{require_non_negative, require_positive, EnvError};
use crate::model::spatial::{Inertia, Se3};
use crate::model::{BodyJoint, JointKind, Robot, Shape, BASE_NQ, BASE_NV};

/// Options of the simulated humanoid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HumanoidConfig {
    /// Factor on every link's mass and inertia (model error of the simulated robot only).
    pub mass_scale: f64,
    /// Coulomb friction of the robot's colliders.
    pub friction: f64,
    /// Viscous damping on every joint DOF (N m s/rad); 0 for none.
    pub joint_damping: f64,
    /// Factor on the URDF effort limits the torques are clipped to.
    pub torque_limit_scale: f64,
}

impl Default for HumanoidConfig {
    fn default() -> Self {
        Self {
            mass_scale: 1.0,
            friction: 1.0,
            joint_damping: 0.0,
            torque_limit_scale: 1.0,
        }
    }
}

impl HumanoidConfig {
    pub fn validate(&self) -> Result<(), EnvError> {
        require_positive("mass_scale", self.mass_scale)?;
        require_non_negative("friction", self.friction)?;
        require_non_negative("joint_damping", self.joint_damping)?;
        require_positive("torque_limit_scale", self.torque_limit_scale)
    }
}

/// How one rapier joint drives the robot's joints.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RapierJoint {
    /// Robot joint `joint` about the unit `axis` of the joint frame.
    Revolute { joint: usize, axis: Vector3<f64> },
    /// Robot joints `joints` (in chain order) about the orthonormal `axes` of the joint frame.
    Spherical {
        joints: [usize; 3],
        axes: [Vector3<f64>; 3],
    },
}

/// One non-root rapier link and the joint to its parent link.
#[derive(Clone, Copy, Debug)]
struct Group {
    /// Index into the built links, and of the parent link.
    link: usize,
    parent: usize,
    joint: RapierJoint,
    /// Offset of this joint's DOFs in the multibody's generalized velocity.
    dof: usize,
    /// Orientation of the URDF joint frame in the parent link's frame (the frame of the axes).
    joint_frame: Rotation,
}

/// The humanoid in a [`World`]: handles, the joint map and the actuation.
#[derive(Clone, Debug)]
pub struct Humanoid {
    pub built: BuiltMultibody,
    groups: Vec<Group>,
    /// For each robot joint: (group, index within the group).
    joint_group: Vec<(usize, usize)>,
    /// For each robot link: (built link, pose of the link frame in the built link's frame).
    link_frames: Vec<(usize, Pose)>,
    merged: Vec<bool>,
    limits: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// Scaled total mass of the simulated robot (kg).
    mass: f64,
    /// Pose of the URDF root link frame in the root body's frame (a translation by minus the
    /// pelvis centre of mass, see the module doc).
    base_in_body: Pose,
}

fn vec_glam(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

fn mat_glam(m: &Matrix3<f64>) -> Matrix {
    Matrix::from_cols(
        vec_glam(&m.column(0).into_owned()),
        vec_glam(&m.column(1).into_owned()),
        vec_glam(&m.column(2).into_owned()),
    )
}

fn rot_na(r: Rotation) -> UnitQuaternion<f64> {
    UnitQuaternion::new_normalize(nalgebra::Quaternion::new(r.w, r.x, r.y, r.z))
}

fn rot_glam(q: &UnitQuaternion<f64>) -> Rotation {
    Rotation::from_xyzw(q.i, q.j, q.k, q.w)
}

/// A rigid transform of the model as a rapier pose.
pub fn se3_to_pose(m: &Se3) -> Pose {
    let q = UnitQuaternion::from_matrix(&m.rotation);
    Pose::from_parts(vec_glam(&m.translation), rot_glam(&q))
}

fn is_identity(m: &Se3) -> bool {
    m.translation.norm() < 1e-12 && (m.rotation - Matrix3::identity()).norm() < 1e-12
}

/// `R(a1, q1) R(a2, q2) R(a3, q3)` for orthonormal axes.
pub fn euler_rotation(axes: &[Vector3<f64>; 3], q: &[f64; 3]) -> UnitQuaternion<f64> {
    let r =
        |k: usize| UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_unchecked(axes[k]), q[k]);
    r(0) * r(1) * r(2)
}

/// The Euler angles of `r` about the orthonormal `axes`: `r = R(a1,q1) R(a2,q2) R(a3,q3)`, with
/// `q1`, `q3` in (-π, π] and `q2` in [-π/2, π/2] (the middle axis is the one that locks).
pub fn euler_angles(axes: &[Vector3<f64>; 3], r: &UnitQuaternion<f64>) -> [f64; 3] {
    // In the basis B = [a1, a2, s a3] (a rotation, s = ±1) the product is Rx(q1) Ry(q2) Rz(s q3).
    let s = axes[0].cross(&axes[1]).dot(&axes[2]).signum();
    let b = Matrix3::from_columns(&[axes[0], axes[1], axes[2] * s]);
    let m = b.transpose() * r.to_rotation_matrix().matrix() * b;
    let q1 = (-m[(1, 2)]).atan2(m[(2, 2)]);
    let q2 = m[(0, 2)].clamp(-1.0, 1.0).asin();
    let q3 = (-m[(0, 1)]).atan2(m[(0, 0)]);
    [q1, q2, s * q3]
}

/// The columns of `A`: the joint frame axes of the three rotations at angles `q`.
fn euler_axes(axes: &[Vector3<f64>; 3], q: &[f64; 3]) -> Matrix3<f64> {
    let r1 = UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_unchecked(axes[0]), q[0]);
    let r2 = UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_unchecked(axes[1]), q[1]);
    Matrix3::from_columns(&[axes[0], r1 * axes[1], r1 * (r2 * axes[2])])
}

/// The robot body indices `[b, c, d]` of a spherical triple starting at body `b`, if it is one.
fn spherical_triple(robot: &Robot, children: &[Vec<usize>], b: usize) -> Option<[usize; 3]> {
    let revolute_axis = |i: usize| match robot.bodies[i].joint {
        BodyJoint::Revolute { axis } => Some(axis),
        _ => None,
    };
    let plain_middle = |i: usize| {
        let link = &robot.links[robot.bodies[i].link];
        children[i].len() == 1
            && link.collisions.is_empty()
            && robot.links.iter().filter(|l| l.body == i).count() == 1
            && link.inertia.is_none_or(|m| m.com.norm() < 1e-9)
    };
    let a1 = revolute_axis(b)?;
    if !plain_middle(b) {
        return None;
    }
    let c = children[b][0];
    let a2 = revolute_axis(c)?;
    if !plain_middle(c) || !is_identity(&robot.bodies[c].joint_placement) {
        return None;
    }
    let d = children[c][0];
    let a3 = revolute_axis(d)?;
    if !is_identity(&robot.bodies[d].joint_placement) {
        return None;
    }
    let orthogonal =
        a1.dot(&a2).abs() < 1e-9 && a2.dot(&a3).abs() < 1e-9 && a1.dot(&a3).abs() < 1e-9;
    orthogonal.then_some([b, c, d])
}

/// Rounding of the URDF boxes' edges (m).
pub const EDGE_RADIUS: f64 = 0.002;

fn collider_shape(shape: &Shape) -> (SharedShape, Pose) {
    match *shape {
        Shape::Box { size } => {
            // Edges rounded by 2 mm (outer size kept): a sharp box edge resting on the cylinder
            // (the geta teeth) flips between contact normals and makes the contact force chatter.
            let r = EDGE_RADIUS.min(0.25 * size.min());
            let h = 0.5 * size - nalgebra::Vector3::repeat(r);
            (SharedShape::round_cuboid(h.x, h.y, h.z, r), Pose::IDENTITY)
        }
        Shape::Sphere { radius } => (SharedShape::ball(radius), Pose::IDENTITY),
        Shape::Capsule { radius, length } => {
            (SharedShape::capsule_z(0.5 * length, radius), Pose::IDENTITY)
        }
        // Parry's cylinder runs along its local y; the URDF's along z.
        Shape::Cylinder { radius, length } => (
            SharedShape::cylinder(0.5 * length, radius),
            Pose::from_rotation(Rotation::from_rotation_arc(Vector::Y, Vector::Z)),
        ),
    }
}

impl Humanoid {
    /// Builds `robot` into `world` at configuration `q` (the robot's layout, `robot.nq` values), at
    /// rest.
    pub fn build(
        world: &mut World,
        robot: &Robot,
        config: &HumanoidConfig,
        q: &[f64],
    ) -> Result<Humanoid, EnvError> {
        config.validate()?;
        if q.len() != robot.nq || q.iter().any(|v| !v.is_finite()) {
            return Err(EnvError::config(
                "q",
                format!(
                    "must be {} finite numbers (robot.nq), got {}",
                    robot.nq,
                    q.len()
                ),
            ));
        }
        let nb = robot.bodies.len();
        let mut children = vec![Vec::new(); nb];
        for (i, b) in robot.bodies.iter().enumerate().skip(1) {
            children[b.parent.unwrap_or(0)].push(i);
        }
        // Robot body -> built link whose frame is that body's frame (None for merged middles).
        let mut built_of_body: Vec<Option<usize>> = vec![None; nb];
        // Robot body -> (built link, pose of the body frame in it), middles included.
        let mut host: Vec<(usize, Se3)> = vec![(0, Se3::identity()); nb];
        let mut inertias: Vec<Inertia> = vec![robot.bodies[0].inertia];
        let mut specs: Vec<(Option<usize>, JointSpec, Se3, String)> = vec![(
            None,
            JointSpec::Fixed,
            Se3::identity(),
            robot.links[robot.bodies[0].link].name.clone(),
        )];
        let mut kinds: Vec<Option<RapierJoint>> = vec![None];
        built_of_body[0] = Some(0);
        let mut consumed = vec![false; nb];
        let mut middle = vec![false; nb];
        for b in 1..nb {
            if consumed[b] {
                continue;
            }
            let body = &robot.bodies[b];
            let p = body.parent.unwrap_or(0);
            let parent_link = built_of_body[p].ok_or_else(|| {
                EnvError::config(
                    "robot",
                    format!("body {} hangs off a merged link", body.name),
                )
            })?;
            let link = specs.len();
            let name = robot.links[body.link].name.clone();
            if let Some([b1, b2, b3]) = spherical_triple(robot, &children, b) {
                consumed[b2] = true;
                consumed[b3] = true;
                middle[b1] = true;
                middle[b2] = true;
                let axis = |i: usize| match robot.bodies[i].joint {
                    BodyJoint::Revolute { axis } => axis,
                    _ => unreachable!("checked by spherical_triple"),
                };
                // All three frames coincide at the pivot (identity origins), so the middles'
                // inertias add in the child's frame as they are.
                let merged = robot.bodies[b3]
                    .inertia
                    .add(&robot.bodies[b1].inertia)
                    .add(&robot.bodies[b2].inertia);
                inertias.push(merged);
                specs.push((
                    Some(parent_link),
                    JointSpec::Spherical,
                    body.joint_placement,
                    robot.links[robot.bodies[b3].link].name.clone(),
                ));
                kinds.push(Some(RapierJoint::Spherical {
                    joints: [b1 - 1, b2 - 1, b3 - 1],
                    axes: [axis(b1), axis(b2), axis(b3)],
                }));
                for i in [b1, b2, b3] {
                    host[i] = (link, Se3::identity());
                }
                built_of_body[b3] = Some(link);
            } else {
                let axis = match body.joint {
                    BodyJoint::Revolute { axis } => axis,
                    _ => {
                        return Err(EnvError::config(
                            "robot",
                            format!("joint {}: only revolute joints are supported", body.name),
                        ))
                    }
                };
                inertias.push(body.inertia);
                specs.push((
                    Some(parent_link),
                    JointSpec::Revolute {
                        axis: vec_glam(&axis),
                    },
                    body.joint_placement,
                    name,
                ));
                kinds.push(Some(RapierJoint::Revolute { joint: b - 1, axis }));
                host[b] = (link, Se3::identity());
                built_of_body[b] = Some(link);
            }
        }

        let s = config.mass_scale;
        let mut links: Vec<LinkSpec> = specs
            .iter()
            .zip(&inertias)
            .map(|((parent, joint, placement, name), inertia)| LinkSpec {
                name: name.clone(),
                parent: *parent,
                joint: *joint,
                parent_to_joint: se3_to_pose(placement),
                mass: inertia.mass * s,
                com: vec_glam(&inertia.com),
                inertia: mat_glam(&(inertia.inertia_com * s)),
                colliders: Vec::new(),
            })
            .collect();
        // The root body's frame sits at the pelvis centre of mass (see the module doc): what was
        // given in the URDF pelvis frame moves by minus that offset.
        let base_in_body = Pose::from_translation(-links[0].com);
        links[0].com = Vector::ZERO;
        let in_body = |built: usize, pose: Pose| {
            if built == 0 {
                base_in_body * pose
            } else {
                pose
            }
        };
        for l in links.iter_mut().filter(|l| l.parent == Some(0)) {
            l.parent_to_joint = base_in_body * l.parent_to_joint;
        }
        let mut link_frames = Vec::with_capacity(robot.links.len());
        for l in &robot.links {
            let (built, in_host) = host[l.body];
            let frame = in_host.compose(&l.placement);
            for c in &l.collisions {
                let (shape, local) = collider_shape(&c.shape);
                links[built].colliders.push(ColliderSpec {
                    shape,
                    pose: in_body(built, se3_to_pose(&frame.compose(&c.origin))) * local,
                    friction: config.friction,
                });
            }
            link_frames.push((built, in_body(built, se3_to_pose(&frame))));
        }

        let base_pose = Pose::from_parts(
            Vector::new(q[0], q[1], q[2]),
            Rotation::from_xyzw(q[3], q[4], q[5], q[6]).normalize(),
        );
        let root_pose = base_pose * base_in_body.inverse();
        let spec = MultibodySpec { links };
        let built = spec.build(world, root_pose, false)?;
        let root_joint =
            built.joints[1].ok_or_else(|| EnvError::config("robot", "has no joint"))?;
        // The first forward kinematics makes the root a free joint (6 DOFs).
        let ndofs = {
            let dofs = 6 + kinds
                .iter()
                .flatten()
                .map(|k| match k {
                    RapierJoint::Revolute { .. } => 1,
                    RapierJoint::Spherical { .. } => 3,
                })
                .sum::<usize>();
            world.displace_multibody(root_joint, &vec![0.0; dofs])?;
            dofs
        };
        let mut groups = Vec::with_capacity(kinds.len() - 1);
        let mut dof = 6;
        for (link, kind) in kinds.iter().enumerate() {
            let Some(joint) = *kind else { continue };
            groups.push(Group {
                link,
                parent: specs[link].0.unwrap_or(0),
                joint,
                dof,
                joint_frame: se3_to_pose(&specs[link].2).rotation,
            });
            dof += match joint {
                RapierJoint::Revolute { .. } => 1,
                RapierJoint::Spherical { .. } => 3,
            };
        }
        debug_assert_eq!(dof, ndofs);
        let mut joint_group = vec![(0, 0); robot.joints.len()];
        for (g, group) in groups.iter().enumerate() {
            match group.joint {
                RapierJoint::Revolute { joint, .. } => joint_group[joint] = (g, 0),
                RapierJoint::Spherical { joints, .. } => {
                    for (k, j) in joints.iter().enumerate() {
                        joint_group[*j] = (g, k);
                    }
                }
            }
        }
        let limits = robot
            .joints
            .iter()
            .map(|j| j.limits.effort * config.torque_limit_scale)
            .collect::<Vec<_>>();
        if let Some(j) = limits.iter().position(|l| !(l.is_finite() && *l > 0.0)) {
            return Err(EnvError::config(
                "robot",
                format!(
                    "joint {} needs a finite effort limit > 0",
                    robot.joints[j].name
                ),
            ));
        }
        let humanoid = Humanoid {
            built,
            groups,
            joint_group,
            link_frames,
            merged: robot.links.iter().map(|l| middle[l.body]).collect(),
            lower: robot.joints.iter().map(|j| j.limits.lower).collect(),
            upper: robot.joints.iter().map(|j| j.limits.upper).collect(),
            limits,
            mass: robot.total_mass() * s,
            base_in_body,
        };
        humanoid.configure_multibody(world, robot, config)?;
        humanoid.set_joint_positions(world, &q[BASE_NQ..])?;
        // The contacts found so far are those of the colliders at the build's zero-joint pose
        // (straight legs: the soles 9.5 mm, the geta teeth 27 mm into the cylinder), which kicked
        // the first step with ~5x the robot's weight: collide them where the bodies now are.
        humanoid.sync_colliders(world);
        world.refresh();
        Ok(humanoid)
    }

    /// Damping, self-contacts and the joint limits.
    fn configure_multibody(
        &self,
        world: &mut World,
        robot: &Robot,
        config: &HumanoidConfig,
    ) -> Result<(), EnvError> {
        let handle =
            self.built.joints[1].ok_or_else(|| EnvError::config("robot", "has no joint"))?;
        let (mb, _) = world
            .physics
            .multibody_joints
            .get_mut(handle)
            .ok_or_else(|| EnvError::config("robot", "multibody missing"))?;
        mb.set_self_contacts_enabled(false);
        let damping = mb.damping_mut();
        damping.fill(config.joint_damping);
        for k in 0..6 {
            damping[k] = 0.0;
        }
        let range = |j: usize| {
            let l = robot.joints[j].limits;
            (robot.joints[j].kind == JointKind::Revolute
                && l.lower.is_finite()
                && l.upper.is_finite())
            .then_some([l.lower, l.upper])
        };
        for g in &self.groups {
            let Some(link) = mb.link_mut(g.link) else {
                continue;
            };
            match g.joint {
                RapierJoint::Revolute { joint, .. } => {
                    if let Some(r) = range(joint) {
                        link.joint.data.set_limits(JointAxis::AngX, r);
                    }
                }
                RapierJoint::Spherical { joints, axes } => {
                    // An unlimited joint of the three keeps an open range.
                    let open = [f64::MIN, f64::MAX];
                    let limits = joints.map(|j| range(j).unwrap_or(open));
                    link.joint.set_euler_limits(Some(EulerLimits {
                        axes: axes.map(|a| vec_glam(&a)),
                        limits,
                    }));
                }
            }
        }
        Ok(())
    }

    /// Sets rapier's implicit viscous damping (N m s/rad) per robot joint. A spherical joint's DOFs
    /// are the relative angular velocity along the joint frame's axes: each takes the damping of
    /// the robot joint whose axis it is.
    pub fn set_joint_damping(&self, world: &mut World, kd: &[f64]) -> Result<(), EnvError> {
        if kd.len() != self.num_joints() || kd.iter().any(|d| !(d.is_finite() && *d >= 0.0)) {
            return Err(EnvError::config(
                "joint damping",
                format!("must be {} finite numbers >= 0", self.num_joints()),
            ));
        }
        let (mb, _) = world
            .physics
            .multibody_joints
            .get_mut(self.root_joint())
            .ok_or_else(|| EnvError::config("robot", "multibody missing"))?;
        let damping = mb.damping_mut();
        for g in &self.groups {
            match g.joint {
                RapierJoint::Revolute { joint, .. } => damping[g.dof] = kd[joint],
                RapierJoint::Spherical { joints, axes } => {
                    for e in 0..3 {
                        let k = (0..3)
                            .max_by(|&a, &b| axes[a][e].abs().total_cmp(&axes[b][e].abs()))
                            .unwrap_or(0);
                        damping[g.dof + e] = kd[joints[k]];
                    }
                }
            }
        }
        Ok(())
    }

    /// Sets the joint angles (robot joint order) of a humanoid at rest with all-zero rapier joint
    /// coordinates, i.e. right after [`Humanoid::build`]'s multibody build.
    fn set_joint_positions(&self, world: &mut World, q: &[f64]) -> Result<(), EnvError> {
        let handle = self.root_joint();
        let mut disp = vec![0.0; self.ndofs()];
        for g in &self.groups {
            match g.joint {
                RapierJoint::Revolute { joint, .. } => disp[g.dof] = q[joint],
                RapierJoint::Spherical { joints, axes } => {
                    let r = euler_rotation(&axes, &[q[joints[0]], q[joints[1]], q[joints[2]]]);
                    // A spherical joint's rotation starts at the identity and moves by exp(disp).
                    let w = r.scaled_axis();
                    disp[g.dof..g.dof + 3].copy_from_slice(w.as_slice());
                }
            }
        }
        world.displace_multibody(handle, &disp)
    }

    fn root_joint(&self) -> MultibodyJointHandle {
        self.built.joints[1].expect("a humanoid has joints")
    }

    /// Number of rapier DOFs (6 for the free root plus 1 or 3 per joint).
    pub fn ndofs(&self) -> usize {
        self.groups.last().map_or(6, |g| {
            g.dof
                + match g.joint {
                    RapierJoint::Revolute { .. } => 1,
                    RapierJoint::Spherical { .. } => 3,
                }
        })
    }

    /// The rapier joints, one per non-root link.
    pub fn rapier_joints(&self) -> impl Iterator<Item = &RapierJoint> {
        self.groups.iter().map(|g| &g.joint)
    }

    pub fn num_joints(&self) -> usize {
        self.joint_group.len()
    }

    /// Effort limits the torques are clipped to (URDF effort x torque_limit_scale).
    pub fn torque_limits(&self) -> &[f64] {
        &self.limits
    }

    /// The simulated robot's total mass (kg), mass_scale included.
    pub fn mass(&self) -> f64 {
        self.mass
    }

    /// The rapier body of the root link; its frame is the URDF root link frame moved to the root's
    /// centre of mass (see the module doc and [`Humanoid::base_pose`]).
    pub fn root_body(&self) -> RigidBodyHandle {
        self.built.bodies[0]
    }

    /// The rapier body carrying robot link `link`, and the link frame's pose in that body's frame.
    pub fn link_body(&self, link: usize) -> (RigidBodyHandle, Pose) {
        let (b, pose) = self.link_frames[link];
        (self.built.bodies[b], pose)
    }

    /// Whether robot link `link` is a middle link of a spherical joint, merged into its child (its
    /// frame is not simulated: [`Humanoid::link_pose`] gives the child's).
    pub fn is_merged_link(&self, link: usize) -> bool {
        self.merged[link]
    }

    /// World pose of robot link `link`.
    pub fn link_pose(&self, world: &World, link: usize) -> Pose {
        let (b, local) = self.link_body(link);
        world.physics.bodies[b].position() * local
    }

    fn multibody<'w>(&self, world: &'w World) -> &'w Multibody {
        let (mb, _) = world
            .physics
            .multibody_joints
            .get(self.root_joint())
            .expect("the humanoid's multibody is in its world");
        mb
    }

    /// World (linear velocity of the centre of mass, angular velocity) of built link `link`, from the
    /// generalized velocities (a link body's own velocity lags a step in rapier 0.36.1).
    fn link_twist(mb: &Multibody, link: usize) -> (Vector, Vector) {
        let j = mb.body_jacobian(link);
        let v = mb.generalized_velocity();
        let mut out = [0.0; 6];
        for (r, o) in out.iter_mut().enumerate() {
            *o = (0..v.len()).map(|c| j[(r, c)] * v[c]).sum();
        }
        (
            Vector::new(out[0], out[1], out[2]),
            Vector::new(out[3], out[4], out[5]),
        )
    }

    /// World velocity of the point `local` (body frame) of `body` (a humanoid body), and the body's
    /// angular velocity.
    pub fn point_velocity(
        &self,
        world: &World,
        body: RigidBodyHandle,
        local: Vector,
    ) -> (Vector, Vector) {
        let mb = self.multibody(world);
        let link = self
            .built
            .bodies
            .iter()
            .position(|&b| b == body)
            .expect("a body of this humanoid");
        let (v_com, w) = Self::link_twist(mb, link);
        let rb = &world.physics.bodies[body];
        let p = rb.position().transform_point(local);
        (v_com + w.cross(p - rb.center_of_mass()), w)
    }

    /// The joint's relative rotation (URDF joint frame to child; the identity for a revolute
    /// joint, whose angle is read separately) and the world orientation of the URDF joint frame.
    fn joint_rotations(&self, world: &World, g: &Group) -> (UnitQuaternion<f64>, Rotation) {
        let parent = world.physics.bodies[self.built.bodies[g.parent]].rotation();
        let rel = match g.joint {
            RapierJoint::Revolute { .. } => UnitQuaternion::identity(),
            RapierJoint::Spherical { .. } => {
                let mb = self.multibody(world);
                // Rapier's spherical joint frames are the URDF joint frame and the child frame.
                rot_na(
                    mb.link(g.link)
                        .expect("link of the humanoid")
                        .joint
                        .joint_rot(),
                )
            }
        };
        (rel, *parent * g.joint_frame)
    }

    /// Joint angles and rates in the robot's joint order (`q[7..]`, `v[6..]`).
    pub fn joint_state(&self, world: &World, q: &mut [f64], qd: &mut [f64]) {
        let mb = self.multibody(world);
        let v = mb.generalized_velocity();
        for g in &self.groups {
            let link = mb.link(g.link).expect("link of the humanoid");
            match g.joint {
                RapierJoint::Revolute { joint, .. } => {
                    q[joint] = link.joint.coords()[3];
                    qd[joint] = v[g.dof];
                }
                RapierJoint::Spherical { joints, axes } => {
                    let r = rot_na(link.joint.joint_rot());
                    let e = euler_angles(&axes, &r);
                    // Rapier's spherical DOFs are the relative angular velocity in the joint frame.
                    let w = Vector3::new(v[g.dof], v[g.dof + 1], v[g.dof + 2]);
                    let rates = euler_axes(&axes, &e)
                        .try_inverse()
                        .map_or(Vector3::zeros(), |a| a * w);
                    for k in 0..3 {
                        q[joints[k]] = e[k];
                        qd[joints[k]] = rates[k];
                    }
                }
            }
        }
    }

    /// World pose of the URDF root link frame (the base of the robot's `q`).
    pub fn base_pose(&self, world: &World) -> Pose {
        world.physics.bodies[self.root_body()].position() * self.base_in_body
    }

    /// World (linear velocity of the URDF root link frame's origin, angular velocity) of the base.
    pub fn base_velocity(&self, world: &World) -> (Vector, Vector) {
        self.point_velocity(world, self.root_body(), self.base_in_body.translation)
    }

    /// The full state in the robot's layout (`robot.nq`, `robot.nv` values): base pose of the root
    /// link frame, base velocity of its origin in the base frame, joints.
    pub fn state(&self, world: &World, q: &mut [f64], v: &mut [f64]) {
        let pose = self.base_pose(world);
        q[0..3].copy_from_slice(&pose.translation.to_array());
        let r = pose.rotation;
        q[3..7].copy_from_slice(&[r.x, r.y, r.z, r.w]);
        let (lin, ang) = self.base_velocity(world);
        let inv = r.inverse();
        v[0..3].copy_from_slice(&(inv * lin).to_array());
        v[3..6].copy_from_slice(&(inv * ang).to_array());
        let (qj, vj) = (&mut q[BASE_NQ..], &mut v[BASE_NV..]);
        self.joint_state(world, qj, vj);
    }

    /// Sets the full state in the robot's layout (the inverse of [`Humanoid::state`]):
    /// base pose, base twist (origin velocity and angular velocity, both in the base frame) and
    /// joints, by moving the multibody's coordinates there (no integration; contacts refreshed
    /// without a time step). For reference state initialization and controllers' tests.
    ///
    /// Build the humanoid at (or near) `q`: moving it out of the floor leaves the build's contact
    /// impulses behind, which kick the first step.
    pub fn set_state(&self, world: &mut World, q: &[f64], v: &[f64]) -> Result<(), EnvError> {
        let (nq, nv) = (BASE_NQ + self.num_joints(), BASE_NV + self.num_joints());
        if q.len() != nq || v.len() != nv {
            return Err(EnvError::config(
                "state",
                format!(
                    "expected q of {nq} and v of {nv} values, got {} and {}",
                    q.len(),
                    v.len()
                ),
            ));
        }
        if let Some(i) = q.iter().chain(v).position(|x| !x.is_finite()) {
            return Err(EnvError::config(
                "state",
                format!("entry {i} of (q, v) is not finite"),
            ));
        }
        let quat = nalgebra::Quaternion::new(q[6], q[3], q[4], q[5]);
        if quat.norm() < 1e-9 {
            return Err(EnvError::config("q", "base quaternion q[3..7] is zero"));
        }
        let base = UnitQuaternion::from_quaternion(quat);
        let mut disp = vec![0.0; self.ndofs()];
        {
            let mb = self.multibody(world);
            let root = mb.link(0).expect("root link").joint;
            let c = root.coords();
            // The root's coordinates are its body frame's, at the pelvis centre of mass.
            let body = Pose::from_parts(Vector::new(q[0], q[1], q[2]), rot_glam(&base))
                * self.base_in_body.inverse();
            for k in 0..3 {
                disp[k] = body.translation[k] - c[k];
            }
            // A free or spherical joint's rotation moves by exp(disp) * rotation.
            let turn = (base * rot_na(root.joint_rot()).inverse()).scaled_axis();
            disp[3..6].copy_from_slice(turn.as_slice());
            for g in &self.groups {
                let link = mb.link(g.link).expect("link of the humanoid");
                match g.joint {
                    RapierJoint::Revolute { joint, .. } => {
                        disp[g.dof] = q[BASE_NQ + joint] - link.joint.coords()[3]
                    }
                    RapierJoint::Spherical { joints, axes } => {
                        let e = joints.map(|j| q[BASE_NQ + j]);
                        let r =
                            euler_rotation(&axes, &e) * rot_na(link.joint.joint_rot()).inverse();
                        disp[g.dof..g.dof + 3].copy_from_slice(r.scaled_axis().as_slice());
                    }
                }
            }
        }
        world.displace_multibody(self.root_joint(), &disp)?;
        // Root: its free DOFs are the velocity of the pelvis centre of mass (the root body's
        // origin) and the angular velocity, world axes.
        let r = rot_glam(&base);
        let w = r * Vector::new(v[3], v[4], v[5]);
        let lin = r * Vector::new(v[0], v[1], v[2]) - w.cross(r * self.base_in_body.translation);
        {
            let (mb, _) = world
                .physics
                .multibody_joints
                .get_mut(self.root_joint())
                .ok_or_else(|| EnvError::config("robot", "multibody missing"))?;
            let mut gv = mb.generalized_velocity_mut();
            for k in 0..3 {
                gv[k] = lin[k];
                gv[3 + k] = w[k];
            }
        }
        self.set_joint_rates(world, &v[BASE_NV..])?;
        self.sync_colliders(world);
        Ok(())
    }

    /// Moves the colliders to their bodies' poses: rapier moves a collider with its body only in a
    /// step, so after a direct state change the next step would collide (and a render would draw)
    /// the colliders where they were.
    fn sync_colliders(&self, world: &mut World) {
        for &h in &self.built.bodies {
            let pose = *world.physics.bodies[h].position();
            for &ch in world.physics.bodies[h].colliders() {
                if let Some(co) = world.physics.colliders.get_mut(ch) {
                    if let Some(local) = co.position_wrt_parent().copied() {
                        co.set_position(pose * local);
                    }
                }
            }
        }
    }

    /// Sets the joint rates (robot joint order), keeping everything else; for tests and resets.
    pub fn set_joint_rates(&self, world: &mut World, qd: &[f64]) -> Result<(), EnvError> {
        if qd.len() != self.num_joints() || qd.iter().any(|v| !v.is_finite()) {
            return Err(EnvError::config(
                "joint rates",
                format!("must be {} finite numbers", self.num_joints()),
            ));
        }
        let mut qj = vec![0.0; self.num_joints()];
        let mut scratch = vec![0.0; self.num_joints()];
        self.joint_state(world, &mut qj, &mut scratch);
        let handle = self.root_joint();
        let (mb, _) = world
            .physics
            .multibody_joints
            .get_mut(handle)
            .ok_or_else(|| EnvError::config("robot", "multibody missing"))?;
        let mut v = mb.generalized_velocity_mut();
        for g in &self.groups {
            match g.joint {
                RapierJoint::Revolute { joint, .. } => v[g.dof] = qd[joint],
                RapierJoint::Spherical { joints, axes } => {
                    let e = [qj[joints[0]], qj[joints[1]], qj[joints[2]]];
                    let rates = Vector3::new(qd[joints[0]], qd[joints[1]], qd[joints[2]]);
                    let w = euler_axes(&axes, &e) * rates;
                    for k in 0..3 {
                        v[g.dof + k] = w[k];
                    }
                }
            }
        }
        mb.forward_kinematics(&world.physics.bodies, false);
        mb.update_rigid_bodies(&mut world.physics.bodies, true);
        Ok(())
    }

    /// Clips `tau` (robot joint order, N m) to the effort limits into `applied` and adds the torque
    /// pairs to the links. Call before each [`World::step`] (which clears user forces).
    pub fn apply_torques(
        &self,
        world: &mut World,
        tau: &[f64],
        applied: &mut [f64],
    ) -> Result<(), EnvError> {
        let n = self.num_joints();
        if tau.len() != n || applied.len() != n {
            return Err(EnvError::config(
                "torques",
                format!(
                    "expected {n} values (and as many outputs), got {} and {}",
                    tau.len(),
                    applied.len()
                ),
            ));
        }
        if let Some(i) = tau.iter().position(|t| !t.is_finite()) {
            return Err(EnvError::config(
                "torques",
                format!("torques[{i}] = {} is not finite", tau[i]),
            ));
        }
        for ((t, a), l) in tau.iter().zip(applied.iter_mut()).zip(&self.limits) {
            *a = t.clamp(-l, *l);
        }
        for g in &self.groups {
            let (rel, frame) = self.joint_rotations(world, g);
            let local = match g.joint {
                RapierJoint::Revolute { joint, axis } => axis * applied[joint],
                RapierJoint::Spherical { joints, axes } => {
                    let e = euler_angles(&axes, &rel);
                    let tau3 =
                        Vector3::new(applied[joints[0]], applied[joints[1]], applied[joints[2]]);
                    euler_axes(&axes, &e)
                        .transpose()
                        .try_inverse()
                        .map_or(Vector3::zeros(), |a_inv_t| a_inv_t * tau3)
                }
            };
            let torque = frame * vec_glam(&local);
            super::apply_torque_pair(
                &mut world.physics.bodies,
                self.built.bodies[g.parent],
                self.built.bodies[g.link],
                torque,
            );
        }
        Ok(())
    }

    /// How far (rad) the joint angles `q` (robot joint order) are outside their URDF ranges, summed.
    pub fn limit_violation(&self, q: &[f64]) -> f64 {
        q.iter()
            .zip(self.lower.iter().zip(&self.upper))
            .map(|(&x, (&lo, &hi))| (lo - x).max(0.0) + (x - hi).max(0.0))
            .sum()
    }

    /// Which group and slot robot joint `j` is in (for tests).
    pub fn joint_slot(&self, j: usize) -> (usize, usize) {
        self.joint_group[j]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_angles_invert_euler_rotation_for_any_axis_order() {
        let orders = [
            [Vector3::y(), Vector3::x(), Vector3::z()],
            [Vector3::x(), Vector3::z(), -Vector3::y()],
            [Vector3::z(), Vector3::y(), Vector3::x()],
        ];
        for axes in &orders {
            for q in [[0.3, -0.2, 0.7], [-1.2, 0.9, -2.5], [0.0, 1.4, 0.1]] {
                let r = euler_rotation(axes, &q);
                let e = euler_angles(axes, &r);
                for k in 0..3 {
                    assert!((e[k] - q[k]).abs() < 1e-12, "{axes:?} {q:?} -> {e:?}");
                }
            }
        }
    }

    /// The multibody mass matrix rapier factorizes (built by the vendored crate's sparse assembly
    /// and factorized lazily, `vendor/README.md`) against the links' own kinetic energy: with link
    /// velocities `v_i = J_i v` (centre of mass, world axes) and momenta `h_i = (m v_i, I_i ω_i)`,
    /// `M v = Σ J_iᵀ h_i`, so `M⁻¹ Σ J_iᵀ h_i` must give `v` back and `½ vᵀ M v` the links' energy.
    /// A geta humanoid floating without gravity, in its neutral pose but for the joint angles
    /// `bend`.
    fn floating(bend: &[(usize, f64)]) -> (Robot, World, Humanoid) {
        use crate::model::humanoid::{humanoid, Feet};
        use crate::sim::rapier::WorldConfig;
        let robot = humanoid(Feet::Geta);
        let mut q = robot.neutral();
        q[2] = 5.0;
        for &(j, angle) in bend {
            q[7 + j] = angle;
        }
        let mut world = World::new(&WorldConfig {
            gravity: 0.0,
            cylinder: None,
            ..WorldConfig::default()
        })
        .unwrap();
        let h = Humanoid::build(&mut world, &robot, &HumanoidConfig::default(), &q).unwrap();
        (robot, world, h)
    }

    /// Regression: rapier limited only the revolute joints, so on cmu_05_12's toe stands the
    /// tracker turned the left ankle's yaw to 2.1 rad against its ±0.4 rad range. Each Euler angle
    /// of a spherical joint, driven by its full effort for 1 s, now stops at its range.
    #[test]
    fn spherical_joints_stop_at_the_ranges_of_their_euler_angles() {
        for name in ["l_ankle_yaw", "l_ankle_roll", "r_hip_roll", "waist_pitch"] {
            for sign in [1.0, -1.0] {
                let (robot, mut world, h) = floating(&[]);
                let j = robot.joints.iter().position(|jt| jt.name == name).unwrap();
                let (lo, hi) = (robot.joints[j].limits.lower, robot.joints[j].limits.upper);
                let stop = if sign > 0.0 { hi } else { lo };
                let mut tau = vec![0.0; h.num_joints()];
                tau[j] = sign * h.torque_limits()[j];
                let mut applied = tau.clone();
                let (mut q, mut qd) = (vec![0.0; h.num_joints()], vec![0.0; h.num_joints()]);
                let mut furthest = 0.0f64;
                for _ in 0..(1.0 / world.dt()).round() as usize {
                    h.apply_torques(&mut world, &tau, &mut applied).unwrap();
                    world.step();
                    h.joint_state(&world, &mut q, &mut qd);
                    furthest = furthest.max(sign * (q[j] - stop));
                }
                eprintln!(
                    "{name} driven {sign:+}: overshoot {furthest:.4} rad, rests at {:.4} against {stop:.3}",
                    q[j]
                );
                assert!(furthest < 0.02, "{name} went {furthest} rad past {stop}");
                assert!(
                    (q[j] - stop).abs() < 0.01,
                    "{name} rests at {}, not at {stop}",
                    q[j]
                );
                assert!(h.limit_violation(&q) < 0.02, "{}", h.limit_violation(&q));
            }
        }
    }

    /// The stops are inert inside the ranges: a bent robot moving inside them steps exactly as it
    /// does with the Euler limits removed.
    #[test]
    fn spherical_joints_inside_their_ranges_move_as_without_stops() {
        let bent = {
            let robot = crate::model::humanoid::humanoid(crate::model::humanoid::Feet::Geta);
            let at = |n: &str, q: f64| (robot.joints.iter().position(|j| j.name == n).unwrap(), q);
            [
                at("l_knee_pitch", 0.5),
                at("r_knee_pitch", 0.5),
                at("l_elbow_pitch", -0.5),
                at("r_elbow_pitch", -0.5),
            ]
        };
        let run = |stops: bool| {
            // Straight knees and elbows would sit on their stops.
            let (_, mut world, h) = floating(&bent);
            if !stops {
                let (mb, _) = world
                    .physics
                    .multibody_joints
                    .get_mut(h.root_joint())
                    .unwrap();
                for g in &h.groups {
                    mb.link_mut(g.link).unwrap().joint.set_euler_limits(None);
                }
            }
            let n = h.num_joints();
            let tau: Vec<f64> = (0..n)
                .map(|j| 0.002 * h.torque_limits()[j] * if j % 2 == 0 { 1.0 } else { -1.0 })
                .collect();
            let mut applied = tau.clone();
            let (mut q, mut qd) = (vec![0.0; n], vec![0.0; n]);
            for _ in 0..30 {
                h.apply_torques(&mut world, &tau, &mut applied).unwrap();
                world.step();
            }
            h.joint_state(&world, &mut q, &mut qd);
            assert!(h.limit_violation(&q) == 0.0, "left the ranges: {q:?}");
            (q, qd)
        };
        let (with, without) = (run(true), run(false));
        assert_eq!(with, without);
    }

    /// A bent humanoid in the air, all 31 rapier DOFs moving.
    #[test]
    fn rapier_mass_matrix_gives_the_links_momenta_and_kinetic_energy() {
        use crate::model::humanoid::{humanoid, Feet};
        use crate::sim::rapier::world_inertia;
        let bend: Vec<(usize, f64)> = humanoid(Feet::Geta)
            .joints
            .iter()
            .enumerate()
            .map(|(j, joint)| {
                let (lo, hi) = (joint.limits.lower, joint.limits.upper);
                (
                    j,
                    lo + (0.2 + 0.6 * ((j * 7) % 11) as f64 / 10.0) * (hi - lo),
                )
            })
            .collect();
        let (_, mut world, h) = floating(&bend);
        let n = h.ndofs();
        assert_eq!(n, 31);
        let v = nalgebra::DVector::from_fn(n, |i, _| ((i * 37 % 17) as f64 / 8.0 - 1.0) * 0.7);
        let physics = &mut world.physics;
        let (mb, _) = physics.multibody_joints.get_mut(h.root_joint()).unwrap();
        mb.generalized_velocity_mut().copy_from(&v);
        // Reassembles the mass matrix at the current configuration (dt = 0: M + armature, and
        // the armature is zero).
        mb.dof_inverse_inertia(&physics.bodies);
        let (mut energy, mut momentum) = (0.0, nalgebra::DVector::zeros(n));
        for link in mb.links() {
            let rb = &physics.bodies[link.rigid_body_handle()];
            let j = mb.body_jacobian(link.link_id());
            let vi = j * &v;
            let (lin, ang) = (vi.fixed_rows::<3>(0), vi.fixed_rows::<3>(3));
            let i_w = world_inertia(rb);
            let i_w = Matrix3::from_fn(|r, c| i_w.col(c)[r]);
            let hi = nalgebra::Vector6::from_iterator(
                (lin * rb.mass()).iter().chain((i_w * ang).iter()).copied(),
            );
            energy += 0.5 * vi.dot(&hi);
            momentum += j.transpose() * hi;
        }
        let mut back = momentum.clone();
        mb.inv_augmented_mass().solve_mut(&mut back);
        let v_err = (&back - &v).amax() / v.amax();
        let e_err = (0.5 * momentum.dot(&back) - energy).abs() / energy;
        eprintln!(
            "M^-1 M v vs v: {v_err:.1e} (relative); kinetic energy {energy:.4} J, {e_err:.1e}"
        );
        assert!(v_err < 1e-11, "{v_err}");
        assert!(e_err < 1e-12, "{e_err}");
    }

    #[test]
    fn euler_axes_give_the_relative_angular_velocity() {
        let axes = [Vector3::y(), Vector3::x(), Vector3::z()];
        let (q, qd) = ([0.4, -0.3, 0.8], [1.1, -0.7, 0.5]);
        let h = 1e-6;
        let q2 = [q[0] + h * qd[0], q[1] + h * qd[1], q[2] + h * qd[2]];
        let dr = euler_rotation(&axes, &q2) * euler_rotation(&axes, &q).inverse();
        let w_fd = dr.scaled_axis() / h;
        let w = euler_axes(&axes, &q) * Vector3::from(qd);
        assert!((w - w_fd).norm() < 1e-5, "{w} vs {w_fd}");
    }
}
