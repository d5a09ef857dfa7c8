//! A reduced-coordinate multibody built from a generic link/joint description, the shape a
//! URDF-derived kinematic tree maps onto.
//!
//! Conventions (URDF's): each link has a frame; a joint's frame is given in the parent link's
//! frame (`parent_to_joint`), the child link's frame coincides with the joint frame at zero joint
//! coordinates, and a revolute axis is a unit vector in the joint (= child) frame. Mass properties
//! are explicit (colliders get zero density), with the centre of mass and the inertia about it in
//! the link frame.

use rapier3d_f64::prelude::*;

use super::world::World;
use crate::env::{require_non_negative, require_positive, EnvError};

/// The joint joining a link to its parent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointSpec {
    /// One rotation about `axis` (unit, joint frame).
    Revolute { axis: Vector },
    /// Three rotations (a ball joint): what three revolute axes meeting at a point become.
    Spherical,
    /// No relative motion.
    Fixed,
}

/// A collision shape fixed to a link.
#[derive(Clone)]
pub struct ColliderSpec {
    pub shape: SharedShape,
    /// Pose of the shape in the link frame.
    pub pose: Pose,
    pub friction: f64,
}

/// One link and the joint to its parent.
#[derive(Clone)]
pub struct LinkSpec {
    pub name: String,
    /// Index of the parent link in [`MultibodySpec::links`] (earlier in the list); `None` for the
    /// root only.
    pub parent: Option<usize>,
    pub joint: JointSpec,
    /// Pose of the joint frame in the parent link's frame (ignored for the root).
    pub parent_to_joint: Pose,
    pub mass: f64,
    /// Centre of mass in the link frame.
    pub com: Vector,
    /// Inertia tensor about the centre of mass, link frame axes (symmetric positive definite).
    pub inertia: Matrix,
    pub colliders: Vec<ColliderSpec>,
}

/// A kinematic tree: `links[0]` is the root, every other link names an earlier parent.
#[derive(Clone, Default)]
pub struct MultibodySpec {
    pub links: Vec<LinkSpec>,
}

/// The rapier handles of a built multibody, in the order of [`MultibodySpec::links`].
#[derive(Clone, Debug)]
pub struct BuiltMultibody {
    pub bodies: Vec<RigidBodyHandle>,
    /// The joint to the parent (`None` for the root).
    pub joints: Vec<Option<MultibodyJointHandle>>,
}

impl MultibodySpec {
    pub fn validate(&self) -> Result<(), EnvError> {
        if self.links.is_empty() {
            return Err(EnvError::config(
                "links",
                "must hold at least the root link",
            ));
        }
        for (i, l) in self.links.iter().enumerate() {
            let field = |f: &str| format!("links[{i}] ({}).{f}", l.name);
            match (i, l.parent) {
                (0, None) => {}
                (0, Some(_)) => {
                    return Err(EnvError::config(&field("parent"), "the root has none"))
                }
                (_, Some(p)) if p < i => {}
                _ => {
                    return Err(EnvError::config(
                        &field("parent"),
                        "must be the index of an earlier link",
                    ))
                }
            }
            require_positive(&field("mass"), l.mass)?;
            if !l.com.is_finite() {
                return Err(EnvError::config(&field("com"), "must be finite"));
            }
            let m = l.inertia;
            let max_abs = |a: Matrix| a.to_cols_array().iter().fold(0.0f64, |x, v| x.max(v.abs()));
            let symmetric = max_abs(m - m.transpose()) <= 1e-9 * max_abs(m);
            let (d1, d2, d3) = (
                m.x_axis.x,
                m.x_axis.x * m.y_axis.y - m.x_axis.y * m.y_axis.x,
                m.determinant(),
            );
            if !(m.is_finite() && symmetric && d1 > 0.0 && d2 > 0.0 && d3 > 0.0) {
                return Err(EnvError::config(
                    &field("inertia"),
                    "must be symmetric positive definite",
                ));
            }
            if let JointSpec::Revolute { axis } = l.joint {
                let unit = (axis.length() - 1.0).abs() < 1e-9;
                if !unit {
                    return Err(EnvError::config(
                        &field("joint.axis"),
                        "must be a unit vector",
                    ));
                }
            }
            for c in &l.colliders {
                require_non_negative(&field("colliders.friction"), c.friction)?;
            }
        }
        Ok(())
    }

    /// Builds the multibody in `world` with the root link frame at `root_pose`; a fixed root is
    /// welded to the world, a free one gets rapier's 6-DOF free joint. Joint coordinates start at
    /// zero (pose the robot with [`World::displace_multibody`]); DOF damping is zero.
    pub fn build(
        &self,
        world: &mut World,
        root_pose: Pose,
        fixed_root: bool,
    ) -> Result<BuiltMultibody, EnvError> {
        self.validate()?;
        let mut poses: Vec<Pose> = Vec::with_capacity(self.links.len());
        let mut bodies = Vec::with_capacity(self.links.len());
        for (i, l) in self.links.iter().enumerate() {
            // Place each body at its zero-coordinate pose so the build needs no correction.
            let pose = match l.parent {
                None => root_pose,
                Some(p) => poses[p] * l.parent_to_joint,
            };
            poses.push(pose);
            let builder = if i == 0 && fixed_root {
                RigidBodyBuilder::fixed()
            } else {
                RigidBodyBuilder::dynamic()
            };
            let body = world.physics.insert_body(
                builder
                    .pose(pose)
                    .additional_mass_properties(MassProperties::with_inertia_matrix(
                        l.com, l.mass, l.inertia,
                    ))
                    .can_sleep(false),
            );
            for c in &l.colliders {
                let collider = ColliderBuilder::new(c.shape.clone())
                    .position(c.pose)
                    .density(0.0)
                    .friction(c.friction);
                world.physics.insert_collider(collider, Some(body));
            }
            bodies.push(body);
        }
        let mut joints = vec![None];
        for (i, l) in self.links.iter().enumerate().skip(1) {
            let parent = bodies[l.parent.unwrap_or(0)];
            let joint: GenericJoint = match l.joint {
                JointSpec::Revolute { axis } => {
                    // Rapier's revolute axis is the joint frames' x: rotate x onto the axis in both
                    // frames, so that at zero the child sits at `parent_to_joint` exactly.
                    let f = Pose::from_rotation(Rotation::from_rotation_arc(Vector::X, axis));
                    GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
                        .local_frame1(l.parent_to_joint * f)
                        .local_frame2(f)
                        .contacts_enabled(false)
                        .build()
                }
                JointSpec::Spherical => {
                    GenericJointBuilder::new(JointAxesMask::LOCKED_SPHERICAL_AXES)
                        .local_frame1(l.parent_to_joint)
                        .contacts_enabled(false)
                        .build()
                }
                JointSpec::Fixed => GenericJointBuilder::new(JointAxesMask::LOCKED_FIXED_AXES)
                    .local_frame1(l.parent_to_joint)
                    .contacts_enabled(false)
                    .build(),
            };
            let handle = world
                .insert_multibody_joint(parent, bodies[i], joint)
                .map_err(|_| {
                    EnvError::config(
                        &format!("links[{i}] ({}).joint", l.name),
                        "rapier refused the joint",
                    )
                })?;
            joints.push(Some(handle));
        }
        Ok(BuiltMultibody { bodies, joints })
    }
}
