//! A small URDF reader (roxmltree) into a flat description of links and joints.
//!
//! Own parser rather than urdf-rs, whose nalgebra differs from ours. Only what dynamics and
//! collision need is read: `<inertial>`, `<collision>` primitives, joint origins, axes and limits.
//! Visuals and meshes are ignored. A `spherical` joint (used by the DeepMimic humanoid, not part of
//! the URDF standard) is expanded here into three revolute joints about the joint frame's x, y and
//! z axes, named `<joint>_x`, `<joint>_y`, `<joint>_z`, joined by massless links `<joint>_x_link`
//! and `<joint>_y_link`; its rotation is therefore `Rx(q0) Ry(q1) Rz(q2)`.

use nalgebra::{Matrix3, Vector3};
use roxmltree::Node;

use super::error::ModelError;
use super::spatial::{Inertia, Se3};

/// A collision primitive, in the frame given by its `origin`.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// Full edge lengths.
    Box {
        size: Vector3<f64>,
    },
    Sphere {
        radius: f64,
    },
    /// Along the local z axis; `length` excludes the hemispherical caps.
    Capsule {
        radius: f64,
        length: f64,
    },
    /// Along the local z axis.
    Cylinder {
        radius: f64,
        length: f64,
    },
}

#[derive(Clone, Debug, PartialEq)]
pub struct Collision {
    /// Pose of the shape in its link's frame.
    pub origin: Se3,
    pub shape: Shape,
}

#[derive(Clone, Debug, PartialEq)]
pub struct UrdfLink {
    pub name: String,
    /// `None` for a link without `<inertial>` (massless).
    pub inertia: Option<Inertia>,
    pub collisions: Vec<Collision>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    Revolute,
    /// A revolute joint without position limits.
    Continuous,
    Prismatic,
    Fixed,
}

/// Position, velocity and effort limits; absent limits are infinite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    pub lower: f64,
    pub upper: f64,
    pub effort: f64,
    pub velocity: f64,
}

impl Limits {
    pub const NONE: Limits = Limits {
        lower: f64::NEG_INFINITY,
        upper: f64::INFINITY,
        effort: f64::INFINITY,
        velocity: f64::INFINITY,
    };
}

#[derive(Clone, Debug, PartialEq)]
pub struct UrdfJoint {
    pub name: String,
    pub kind: JointKind,
    pub parent: String,
    pub child: String,
    /// Pose of the joint frame (= child link frame at zero position) in the parent link frame.
    pub origin: Se3,
    /// Unit axis in the joint frame.
    pub axis: Vector3<f64>,
    pub limits: Limits,
}

#[derive(Clone, Debug, PartialEq)]
pub struct UrdfModel {
    pub name: String,
    pub links: Vec<UrdfLink>,
    /// In document order (spherical joints already expanded).
    pub joints: Vec<UrdfJoint>,
}

fn element_name(n: &Node) -> String {
    match n.attribute("name") {
        Some(name) => format!("<{} name={name:?}>", n.tag_name().name()),
        None => format!("<{}>", n.tag_name().name()),
    }
}

fn parse_floats<const N: usize>(
    owner: &str,
    attr: &str,
    text: &str,
) -> Result<[f64; N], ModelError> {
    let bad = || ModelError::InvalidValue {
        element: owner.to_string(),
        attribute: attr.to_string(),
        value: text.to_string(),
        expected: format!("{N} finite numbers"),
    };
    let mut out = [0.0f64; N];
    let mut it = text.split_whitespace();
    for o in out.iter_mut() {
        *o = it.next().ok_or_else(bad)?.parse().map_err(|_| bad())?;
        if !o.is_finite() {
            return Err(bad());
        }
    }
    if it.next().is_some() {
        return Err(bad());
    }
    Ok(out)
}

fn attr_f64(owner: &str, n: &Node, attr: &str) -> Result<Option<f64>, ModelError> {
    match n.attribute(attr) {
        None => Ok(None),
        Some(t) => parse_floats::<1>(owner, attr, t).map(|v| Some(v[0])),
    }
}

fn req_f64(owner: &str, n: &Node, attr: &str) -> Result<f64, ModelError> {
    attr_f64(owner, n, attr)?.ok_or_else(|| ModelError::Missing {
        element: owner.to_string(),
        what: format!("attribute {attr:?} of <{}>", n.tag_name().name()),
    })
}

fn positive(owner: &str, attr: &str, v: f64) -> Result<f64, ModelError> {
    if v > 0.0 {
        Ok(v)
    } else {
        Err(ModelError::InvalidValue {
            element: owner.to_string(),
            attribute: attr.to_string(),
            value: v.to_string(),
            expected: "a number > 0".to_string(),
        })
    }
}

fn child<'a, 'i>(n: &Node<'a, 'i>, tag: &str) -> Option<Node<'a, 'i>> {
    n.children().find(|c| c.has_tag_name(tag))
}

fn parse_origin(owner: &str, n: &Node) -> Result<Se3, ModelError> {
    let Some(o) = child(n, "origin") else {
        return Ok(Se3::identity());
    };
    let xyz = match o.attribute("xyz") {
        Some(t) => parse_floats::<3>(owner, "origin xyz", t)?,
        None => [0.0; 3],
    };
    let rpy = match o.attribute("rpy") {
        Some(t) => parse_floats::<3>(owner, "origin rpy", t)?,
        None => [0.0; 3],
    };
    Ok(Se3::from_xyz_rpy(xyz, rpy))
}

/// `None` for an explicitly massless link (mass 0 and zero inertia), as frame-only links in many
/// published URDFs (e.g. Talos's sensor frames) are written.
fn parse_inertial(link: &str, n: &Node) -> Result<Option<Inertia>, ModelError> {
    let bad = |reason: String| ModelError::Inertia {
        link: link.to_string(),
        reason,
    };
    let origin = parse_origin(link, n)?;
    let mass_el = child(n, "mass").ok_or_else(|| bad("no <mass>".into()))?;
    let mass = req_f64(link, &mass_el, "value")?;
    let i = child(n, "inertia").ok_or_else(|| bad("no <inertia>".into()))?;
    let g = |a: &str| req_f64(link, &i, a);
    let (ixx, iyy, izz) = (g("ixx")?, g("iyy")?, g("izz")?);
    let ixy = attr_f64(link, &i, "ixy")?.unwrap_or(0.0);
    let ixz = attr_f64(link, &i, "ixz")?.unwrap_or(0.0);
    let iyz = attr_f64(link, &i, "iyz")?.unwrap_or(0.0);
    let local = Matrix3::new(ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz);
    if mass == 0.0 && local.iter().all(|&v| v == 0.0) {
        return Ok(None);
    }
    if mass <= 0.0 {
        return Err(bad(format!(
            "mass {mass} must be > 0 (or 0 with a zero inertia for a massless link)"
        )));
    }
    let eig = local.symmetric_eigenvalues();
    let min = eig.min();
    // A point mass (all-zero inertia, as published URDFs write sensor frames) is the one singular
    // inertia accepted: it is a valid rigid body once merged into its parent.
    let point_mass = local.iter().all(|&v| v == 0.0);
    if min <= 0.0 && !point_mass {
        return Err(bad(format!(
            "the rotational inertia is not positive definite (smallest eigenvalue {min:e})"
        )));
    }
    let r = origin.rotation;
    Ok(Some(Inertia {
        mass,
        com: origin.translation,
        inertia_com: r * local * r.transpose(),
    }))
}

fn parse_collision(link: &str, n: &Node) -> Result<Option<Collision>, ModelError> {
    let origin = parse_origin(link, n)?;
    let geom = child(n, "geometry").ok_or_else(|| ModelError::Missing {
        element: format!("<link name={link:?}> <collision>"),
        what: "<geometry>".into(),
    })?;
    let Some(g) = geom.children().find(|c| c.is_element()) else {
        return Ok(None);
    };
    let owner = format!("<link name={link:?}> <{}>", g.tag_name().name());
    let shape = match g.tag_name().name() {
        "box" => {
            let t = g.attribute("size").ok_or_else(|| ModelError::Missing {
                element: owner.clone(),
                what: "attribute \"size\"".into(),
            })?;
            let s = parse_floats::<3>(&owner, "size", t)?;
            for v in s {
                positive(&owner, "size", v)?;
            }
            Shape::Box {
                size: Vector3::from(s),
            }
        }
        "sphere" => Shape::Sphere {
            radius: positive(&owner, "radius", req_f64(&owner, &g, "radius")?)?,
        },
        "capsule" => Shape::Capsule {
            radius: positive(&owner, "radius", req_f64(&owner, &g, "radius")?)?,
            length: positive(&owner, "length", req_f64(&owner, &g, "length")?)?,
        },
        "cylinder" => Shape::Cylinder {
            radius: positive(&owner, "radius", req_f64(&owner, &g, "radius")?)?,
            length: positive(&owner, "length", req_f64(&owner, &g, "length")?)?,
        },
        // Meshes have no primitive; the simulator uses primitives only.
        _ => return Ok(None),
    };
    Ok(Some(Collision { origin, shape }))
}

fn parse_link(n: &Node) -> Result<UrdfLink, ModelError> {
    let name = n
        .attribute("name")
        .ok_or_else(|| ModelError::Missing {
            element: "<link>".into(),
            what: "attribute \"name\"".into(),
        })?
        .to_string();
    let inertia = match child(n, "inertial") {
        Some(i) => parse_inertial(&name, &i)?,
        None => None,
    };
    let mut collisions = Vec::new();
    for c in n.children().filter(|c| c.has_tag_name("collision")) {
        if let Some(col) = parse_collision(&name, &c)? {
            collisions.push(col);
        }
    }
    Ok(UrdfLink {
        name,
        inertia,
        collisions,
    })
}

fn link_ref(owner: &str, n: &Node, tag: &str) -> Result<String, ModelError> {
    child(n, tag)
        .and_then(|c| c.attribute("link"))
        .map(str::to_string)
        .ok_or_else(|| ModelError::Missing {
            element: owner.to_string(),
            what: format!("<{tag} link=...>"),
        })
}

/// Parses one `<joint>`; a spherical joint yields three revolute joints and two massless links.
fn parse_joint(
    n: &Node,
    joints: &mut Vec<UrdfJoint>,
    links: &mut Vec<UrdfLink>,
) -> Result<(), ModelError> {
    let name = n
        .attribute("name")
        .ok_or_else(|| ModelError::Missing {
            element: "<joint>".into(),
            what: "attribute \"name\"".into(),
        })?
        .to_string();
    let owner = element_name(n);
    let type_str = n.attribute("type").ok_or_else(|| ModelError::Missing {
        element: owner.clone(),
        what: "attribute \"type\"".into(),
    })?;
    // <mimic> is read as an independent joint, as Pinocchio's buildModelFromUrdf does by default.
    let parent = link_ref(&owner, n, "parent")?;
    let child_link = link_ref(&owner, n, "child")?;
    let origin = parse_origin(&owner, n)?;
    // A fixed joint's axis means nothing (published URDFs write "0 0 0" there).
    let axis = match child(n, "axis").and_then(|a| a.attribute("xyz")) {
        Some(_) if type_str == "fixed" => Vector3::x(),
        Some(t) => {
            let a = Vector3::from(parse_floats::<3>(&owner, "axis xyz", t)?);
            let norm = a.norm();
            if norm < 1e-12 {
                return Err(ModelError::InvalidValue {
                    element: owner,
                    attribute: "axis xyz".into(),
                    value: t.into(),
                    expected: "a non-zero vector".into(),
                });
            }
            a / norm
        }
        None => Vector3::x(),
    };
    let kind = match type_str {
        "revolute" => JointKind::Revolute,
        "continuous" => JointKind::Continuous,
        "prismatic" => JointKind::Prismatic,
        "fixed" => JointKind::Fixed,
        "spherical" => {
            let names = [
                format!("{name}_x"),
                format!("{name}_y"),
                format!("{name}_z"),
            ];
            let mids = [format!("{name}_x_link"), format!("{name}_y_link")];
            let chain = [parent.as_str(), &mids[0], &mids[1], &child_link];
            for k in 0..3 {
                joints.push(UrdfJoint {
                    name: names[k].clone(),
                    kind: JointKind::Continuous,
                    parent: chain[k].to_string(),
                    child: chain[k + 1].to_string(),
                    origin: if k == 0 { origin } else { Se3::identity() },
                    axis: Vector3::ith(k, 1.0),
                    limits: Limits::NONE,
                });
            }
            for m in mids {
                links.push(UrdfLink {
                    name: m,
                    inertia: None,
                    collisions: Vec::new(),
                });
            }
            return Ok(());
        }
        other => {
            return Err(ModelError::UnknownJointType {
                joint: name,
                kind: other.into(),
            })
        }
    };
    let mut limits = Limits::NONE;
    if matches!(kind, JointKind::Revolute | JointKind::Prismatic) {
        let l = child(n, "limit").ok_or_else(|| ModelError::Missing {
            element: owner.clone(),
            what: format!("<limit> (required for a {type_str} joint)"),
        })?;
        limits.lower = attr_f64(&owner, &l, "lower")?.unwrap_or(0.0);
        limits.upper = attr_f64(&owner, &l, "upper")?.unwrap_or(0.0);
        limits.effort = req_f64(&owner, &l, "effort")?;
        limits.velocity = req_f64(&owner, &l, "velocity")?;
        if limits.lower > limits.upper {
            return Err(ModelError::InvalidValue {
                element: owner,
                attribute: "limit lower".into(),
                value: limits.lower.to_string(),
                expected: format!("lower <= upper = {}", limits.upper),
            });
        }
    } else if let Some(l) = child(n, "limit") {
        if let Some(e) = attr_f64(&owner, &l, "effort")? {
            limits.effort = e;
        }
        if let Some(v) = attr_f64(&owner, &l, "velocity")? {
            limits.velocity = v;
        }
    }
    joints.push(UrdfJoint {
        name,
        kind,
        parent,
        child: child_link,
        origin,
        axis,
        limits,
    });
    Ok(())
}

/// Parses URDF text. Tree checks (missing links, cycles) are done when building the
/// [`super::Robot`].
pub fn parse_urdf(text: &str) -> Result<UrdfModel, ModelError> {
    let doc = roxmltree::Document::parse(text).map_err(|e| ModelError::Xml {
        reason: e.to_string(),
    })?;
    let root = doc.root_element();
    if !root.has_tag_name("robot") {
        return Err(ModelError::Xml {
            reason: format!(
                "the root element is <{}>, expected <robot>",
                root.tag_name().name()
            ),
        });
    }
    let mut links = Vec::new();
    let mut joints = Vec::new();
    for n in root.children().filter(|c| c.is_element()) {
        match n.tag_name().name() {
            "link" => links.push(parse_link(&n)?),
            "joint" => parse_joint(&n, &mut joints, &mut links)?,
            _ => {}
        }
    }
    Ok(UrdfModel {
        name: root.attribute("name").unwrap_or("robot").to_string(),
        links,
        joints,
    })
}
