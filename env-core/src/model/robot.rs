//! The kinematic tree built from a URDF: links, moving bodies, actuated joints.

use std::collections::HashMap;

use nalgebra::{UnitQuaternion, Vector3};

use super::error::ModelError;
use super::spatial::{Inertia, Se3};
use super::urdf::{parse_urdf, Collision, JointKind, Limits, Shape, UrdfModel};

/// How a body moves relative to its parent body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BodyJoint {
    /// The floating base: 7 configuration and 6 velocity coordinates (see [`super`]).
    Free,
    /// Rotation about a unit axis of the joint frame.
    Revolute { axis: Vector3<f64> },
    /// Translation along a unit axis of the joint frame.
    Prismatic { axis: Vector3<f64> },
}

/// A rigid body of the tree: one moving joint and every link welded to its child by fixed joints.
#[derive(Clone, Debug)]
pub struct Body {
    /// Name of the moving joint (`root_joint` for the floating base).
    pub name: String,
    /// Parent body; `None` for the base, whose parent is the world.
    pub parent: Option<usize>,
    /// Pose of the joint frame in the parent body's frame.
    pub joint_placement: Se3,
    pub joint: BodyJoint,
    /// Inertia of all merged links, in the body frame.
    pub inertia: Inertia,
    /// Index of the link whose frame is the body frame.
    pub link: usize,
}

/// A URDF link; its frame is `placement` in the frame of body `body`.
#[derive(Clone, Debug)]
pub struct Link {
    pub name: String,
    pub body: usize,
    pub placement: Se3,
    /// The link's own inertia in its frame (`None` if massless).
    pub inertia: Option<Inertia>,
    /// Collision primitives, posed in the link frame.
    pub collisions: Vec<Collision>,
}

/// An actuated (non-fixed) joint. Joint `j` drives body `j + 1`, with configuration index
/// `7 + j` and velocity index `6 + j`.
#[derive(Clone, Debug)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    pub parent_link: usize,
    pub child_link: usize,
    pub limits: Limits,
}

/// The contact rectangle under a foot link: the bottom faces of its box collisions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sole {
    /// Corners in the link frame: heel-right, heel-left, toe-left, toe-right (x forward, y left).
    pub corners: [Vector3<f64>; 4],
    /// Distances from the link origin (the ankle) to the heel and toe edges, along x.
    pub ankle_to_heel: f64,
    pub ankle_to_toe: f64,
    /// Height of the link origin above the sole plane.
    pub ankle_height: f64,
}

/// A floating-base robot. See [`super`] for the configuration and velocity layout.
#[derive(Clone, Debug)]
pub struct Robot {
    pub name: String,
    pub links: Vec<Link>,
    /// In topological order: a parent's index is below its children's.
    pub bodies: Vec<Body>,
    pub joints: Vec<Joint>,
    pub nq: usize,
    pub nv: usize,
    /// The file the robot was loaded from, if any.
    pub urdf_path: Option<String>,
    link_index: HashMap<String, usize>,
    /// Joint indices in the order Pinocchio's URDF parser creates them.
    pinocchio_order: Vec<usize>,
}

/// Index of the first configuration coordinate of the actuated joints.
pub const BASE_NQ: usize = 7;
/// Index of the first velocity coordinate of the actuated joints.
pub const BASE_NV: usize = 6;

impl Robot {
    pub fn from_urdf_file(path: &str) -> Result<Robot, ModelError> {
        let text = std::fs::read_to_string(path).map_err(|e| ModelError::Io {
            path: path.to_string(),
            reason: e.to_string(),
        })?;
        let mut r = Robot::from_urdf_str(&text)?;
        r.urdf_path = Some(path.to_string());
        Ok(r)
    }

    /// Builds the tree with a floating base at the root link.
    pub fn from_urdf_str(text: &str) -> Result<Robot, ModelError> {
        Robot::from_urdf_model(parse_urdf(text)?)
    }

    pub fn from_urdf_model(m: UrdfModel) -> Result<Robot, ModelError> {
        let mut link_index = HashMap::new();
        for (i, l) in m.links.iter().enumerate() {
            if link_index.insert(l.name.clone(), i).is_some() {
                return Err(ModelError::DuplicateName {
                    kind: "link",
                    name: l.name.clone(),
                });
            }
        }
        let mut parent_joint: Vec<Option<usize>> = vec![None; m.links.len()];
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); m.links.len()];
        let mut joint_names = HashMap::new();
        for (j, jt) in m.joints.iter().enumerate() {
            if joint_names.insert(jt.name.clone(), j).is_some() {
                return Err(ModelError::DuplicateName {
                    kind: "joint",
                    name: jt.name.clone(),
                });
            }
            let find = |name: &str| {
                link_index
                    .get(name)
                    .copied()
                    .ok_or_else(|| ModelError::MissingLink {
                        joint: jt.name.clone(),
                        link: name.to_string(),
                    })
            };
            let p = find(&jt.parent)?;
            let c = find(&jt.child)?;
            if let Some(other) = parent_joint[c] {
                return Err(ModelError::NotATree {
                    reason: format!(
                        "link {:?} is the child of both joints {:?} and {:?}",
                        jt.child, m.joints[other].name, jt.name
                    ),
                });
            }
            parent_joint[c] = Some(j);
            children[p].push(j);
        }
        let roots: Vec<usize> = (0..m.links.len())
            .filter(|&l| parent_joint[l].is_none())
            .collect();
        let root = match roots.as_slice() {
            [r] => *r,
            [] => {
                return Err(ModelError::NotATree {
                    reason: if m.links.is_empty() {
                        "the robot has no <link>".into()
                    } else {
                        "every link has a parent joint, so the joints form a cycle".into()
                    },
                })
            }
            many => {
                let names: Vec<&str> = many.iter().map(|&l| m.links[l].name.as_str()).collect();
                return Err(ModelError::NotATree {
                    reason: format!("several root links {names:?}; exactly one is required"),
                });
            }
        };

        let mut links: Vec<Option<Link>> = vec![None; m.links.len()];
        let mut bodies = vec![Body {
            name: "root_joint".into(),
            parent: None,
            joint_placement: Se3::identity(),
            joint: BodyJoint::Free,
            inertia: Inertia::ZERO,
            link: root,
        }];
        let mut joints = Vec::new();
        // Depth-first in document order, so joints appear as a reader of the file expects.
        let mut stack = vec![(root, 0usize, Se3::identity())];
        while let Some((l, body, placement)) = stack.pop() {
            let ul = &m.links[l];
            if let Some(i) = ul.inertia {
                bodies[body].inertia = bodies[body].inertia.add(&placement.act_inertia(&i));
            }
            links[l] = Some(Link {
                name: ul.name.clone(),
                body,
                placement,
                inertia: ul.inertia,
                collisions: ul.collisions.clone(),
            });
            let mut next = Vec::new();
            for &j in &children[l] {
                let jt = &m.joints[j];
                let c = link_index[&jt.child];
                let at = placement.compose(&jt.origin);
                if jt.kind == JointKind::Fixed {
                    next.push((c, body, at));
                    continue;
                }
                let joint = match jt.kind {
                    JointKind::Prismatic => BodyJoint::Prismatic { axis: jt.axis },
                    _ => BodyJoint::Revolute { axis: jt.axis },
                };
                joints.push(Joint {
                    name: jt.name.clone(),
                    kind: jt.kind,
                    parent_link: l,
                    child_link: c,
                    limits: jt.limits,
                });
                bodies.push(Body {
                    name: jt.name.clone(),
                    parent: Some(body),
                    joint_placement: at,
                    joint,
                    inertia: Inertia::ZERO,
                    link: c,
                });
                next.push((c, bodies.len() - 1, Se3::identity()));
            }
            // Reverse so the first child in the document is expanded first.
            stack.extend(next.into_iter().rev());
        }
        let unreached: Vec<&str> = links
            .iter()
            .zip(&m.links)
            .filter(|(l, _)| l.is_none())
            .map(|(_, u)| u.name.as_str())
            .collect();
        if !unreached.is_empty() {
            return Err(ModelError::NotATree {
                reason: format!(
                    "links {unreached:?} are not reachable from the root link {:?}: their joints form a cycle",
                    m.links[root].name
                ),
            });
        }
        let links: Vec<Link> = links.into_iter().map(Option::unwrap).collect();
        let pinocchio_order = pinocchio_order(&m, &children, root, &joints);
        let nv = BASE_NV + joints.len();
        Ok(Robot {
            name: m.name,
            links,
            bodies,
            nq: BASE_NQ + joints.len(),
            nv,
            joints,
            urdf_path: None,
            link_index,
            pinocchio_order,
        })
    }

    pub fn link_index(&self, name: &str) -> Result<usize, ModelError> {
        self.link_index
            .get(name)
            .copied()
            .ok_or_else(|| ModelError::UnknownLink {
                name: name.to_string(),
            })
    }

    pub fn joint_names(&self) -> impl Iterator<Item = &str> {
        self.joints.iter().map(|j| j.name.as_str())
    }

    pub fn total_mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.inertia.mass).sum()
    }

    /// The neutral configuration: base at the origin, identity orientation, joints at zero.
    pub fn neutral(&self) -> Vec<f64> {
        let mut q = vec![0.0; self.nq];
        q[6] = 1.0;
        q
    }

    /// Joint indices in the order `pinocchio.buildModelFromUrdf` creates them (depth-first, the
    /// children of a link sorted by joint name, as urdfdom stores them).
    pub fn pinocchio_joint_order(&self) -> &[usize] {
        &self.pinocchio_order
    }

    /// Size of Pinocchio's configuration vector (continuous joints take (cos, sin)).
    pub fn pinocchio_nq(&self) -> usize {
        BASE_NQ
            + self
                .joints
                .iter()
                .map(|j| {
                    if j.kind == JointKind::Continuous {
                        2
                    } else {
                        1
                    }
                })
                .sum::<usize>()
    }

    /// Writes `q` in Pinocchio's layout into `out` (length [`Robot::pinocchio_nq`]).
    pub fn q_to_pinocchio(&self, q: &[f64], out: &mut [f64]) {
        out[..BASE_NQ].copy_from_slice(&q[..BASE_NQ]);
        let mut k = BASE_NQ;
        for &j in &self.pinocchio_order {
            let x = q[BASE_NQ + j];
            if self.joints[j].kind == JointKind::Continuous {
                out[k] = x.cos();
                out[k + 1] = x.sin();
                k += 2;
            } else {
                out[k] = x;
                k += 1;
            }
        }
    }

    /// Writes `v` in Pinocchio's layout into `out`. The base twist needs no change: both use the
    /// base-frame twist, linear part first.
    pub fn v_to_pinocchio(&self, v: &[f64], out: &mut [f64]) {
        out[..BASE_NV].copy_from_slice(&v[..BASE_NV]);
        for (k, &j) in self.pinocchio_order.iter().enumerate() {
            out[BASE_NV + k] = v[BASE_NV + j];
        }
    }

    /// The sole of a foot link from the bottom faces of its box collisions, or `None` if the link
    /// has no box. With several boxes (geta tooth plates) it spans the lowest ones.
    pub fn sole(&self, link: usize) -> Option<Sole> {
        let mut corners = Vec::new();
        for c in &self.links[link].collisions {
            if let Shape::Box { size } = c.shape {
                for k in 0..8 {
                    let s = Vector3::new(
                        if k & 1 == 0 { -0.5 } else { 0.5 },
                        if k & 2 == 0 { -0.5 } else { 0.5 },
                        if k & 4 == 0 { -0.5 } else { 0.5 },
                    );
                    corners.push(c.origin.act_point(&size.component_mul(&s)));
                }
            }
        }
        let zmin = corners.iter().map(|c| c.z).fold(f64::INFINITY, f64::min);
        if !zmin.is_finite() {
            return None;
        }
        let low: Vec<&Vector3<f64>> = corners.iter().filter(|c| c.z < zmin + 1e-9).collect();
        let xmin = low.iter().map(|c| c.x).fold(f64::INFINITY, f64::min);
        let xmax = low.iter().map(|c| c.x).fold(f64::NEG_INFINITY, f64::max);
        let ymin = low.iter().map(|c| c.y).fold(f64::INFINITY, f64::min);
        let ymax = low.iter().map(|c| c.y).fold(f64::NEG_INFINITY, f64::max);
        Some(Sole {
            corners: [
                Vector3::new(xmin, ymin, zmin),
                Vector3::new(xmin, ymax, zmin),
                Vector3::new(xmax, ymax, zmin),
                Vector3::new(xmax, ymin, zmin),
            ],
            ankle_to_heel: -xmin,
            ankle_to_toe: xmax,
            ankle_height: -zmin,
        })
    }

    /// Normalises the base quaternion of `q` in place; an all-zero quaternion becomes the identity.
    pub fn normalize(&self, q: &mut [f64]) {
        let n = (q[3] * q[3] + q[4] * q[4] + q[5] * q[5] + q[6] * q[6]).sqrt();
        if n > 0.0 {
            q[3..7].iter_mut().for_each(|x| *x /= n);
        } else {
            q[3..7].copy_from_slice(&[0.0, 0.0, 0.0, 1.0]);
        }
    }

    /// `q ⊕ v dt`: the configuration reached by moving with constant generalized velocity `v` for
    /// `dt` (the base twist is integrated exactly on SE(3)), written into `out`.
    pub fn integrate(&self, q: &[f64], v: &[f64], dt: f64, out: &mut [f64]) {
        let base = Se3::from_quat_xyzw(Vector3::new(q[0], q[1], q[2]), [q[3], q[4], q[5], q[6]]);
        let step = se3_exp(
            &(Vector3::new(v[0], v[1], v[2]) * dt),
            &(Vector3::new(v[3], v[4], v[5]) * dt),
        );
        let m = base.compose(&step);
        let r = UnitQuaternion::from_matrix(&m.rotation);
        out[..3].copy_from_slice(m.translation.as_slice());
        out[3..7].copy_from_slice(&[r.i, r.j, r.k, r.w]);
        for j in 0..self.joints.len() {
            out[BASE_NQ + j] = q[BASE_NQ + j] + v[BASE_NV + j] * dt;
        }
    }
}

/// Exponential map of a twist (linear part `u`, angular part `w`) to a rigid transform.
fn se3_exp(u: &Vector3<f64>, w: &Vector3<f64>) -> Se3 {
    let t = w.norm();
    let r = UnitQuaternion::from_scaled_axis(*w);
    let k = super::spatial::skew(w);
    let (a, b) = if t < 1e-6 {
        (0.5 - t * t / 24.0, 1.0 / 6.0 - t * t / 120.0)
    } else {
        ((1.0 - t.cos()) / (t * t), (t - t.sin()) / (t * t * t))
    };
    let vmat = nalgebra::Matrix3::identity() + k * a + k * k * b;
    Se3::new(*r.to_rotation_matrix().matrix(), vmat * u)
}

fn pinocchio_order(
    m: &UrdfModel,
    children: &[Vec<usize>],
    root: usize,
    joints: &[Joint],
) -> Vec<usize> {
    let index: HashMap<&str, usize> = joints
        .iter()
        .enumerate()
        .map(|(i, j)| (j.name.as_str(), i))
        .collect();
    let link_of: HashMap<&str, usize> = m
        .links
        .iter()
        .enumerate()
        .map(|(i, l)| (l.name.as_str(), i))
        .collect();
    let mut order = Vec::with_capacity(joints.len());
    // Pre-order: a link's parent joint is created before the joints below it.
    let mut stack = vec![(root, None::<usize>)];
    while let Some((l, via)) = stack.pop() {
        if let Some(&i) = via.and_then(|j| index.get(m.joints[j].name.as_str())) {
            order.push(i);
        }
        let mut kids = children[l].clone();
        kids.sort_by(|&a, &b| m.joints[a].name.as_bytes().cmp(m.joints[b].name.as_bytes()));
        stack.extend(
            kids.iter()
                .rev()
                .map(|&j| (link_of[m.joints[j].child.as_str()], Some(j))),
        );
    }
    order
}
