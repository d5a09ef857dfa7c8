//! DeepMimic motion clips (`humanoid3d_*.txt`): JSON `{"Loop": ..., "Frames": [[44 numbers], ...]}`.
//!
//! A frame is `[duration, root position (3), root quaternion (4), chest (4), neck (4), right hip (4),
//! right knee (1), right ankle (4), right shoulder (4), right elbow (1), left hip (4), left knee (1),
//! left ankle (4), left shoulder (4), left elbow (1)]`; quaternions are (w, x, y, z) local rotations
//! and the knee/elbow angles are radians about the joint's z axis. Quaternions are normalised on
//! load (some shipped clips have norms off by up to 42 %). `duration` is the time to the next frame;
//! the frames must be evenly spaced.
//!
//! The skeleton is the DeepMimic humanoid URDF (shipped, `assets/mocap/deepmimic/`), at pybullet's
//! `globalScaling = 0.25`. Each foot gets two fixed marker joints, `<side>_heel` and `<side>_toe`, at
//! the back and front of the sole of the ankle's collision box. Units are metres; axes +Y up,
//! forward +X, right +Z, converted by geta (x, y, z) = DeepMimic (x, −z, y).

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use super::error::MocapError;
use super::motion::Motion;
use super::skeleton::{AxesConversion, Joint, JointDof, Skeleton};

/// The DeepMimic humanoid URDF, byte-for-byte the copy in the data set.
pub const HUMANOID_URDF: &str =
    include_str!("../../assets/mocap/deepmimic/deepmimic_humanoid.urdf");

/// pybullet loads the URDF with this scale to match the clips' metres.
pub const URDF_SCALE: f64 = 0.25;

#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Ball,
    Hinge,
    Fixed,
}

/// The joints of a frame, in frame order, with what each contributes.
const LAYOUT: [(&str, Kind); 14] = [
    ("chest", Kind::Ball),
    ("neck", Kind::Ball),
    ("right_hip", Kind::Ball),
    ("right_knee", Kind::Hinge),
    ("right_ankle", Kind::Ball),
    ("right_shoulder", Kind::Ball),
    ("right_elbow", Kind::Hinge),
    ("right_wrist", Kind::Fixed),
    ("left_hip", Kind::Ball),
    ("left_knee", Kind::Hinge),
    ("left_ankle", Kind::Ball),
    ("left_shoulder", Kind::Ball),
    ("left_elbow", Kind::Hinge),
    ("left_wrist", Kind::Fixed),
];

/// Numbers per frame.
pub const FRAME_LEN: usize = 44;

fn xyz(source: &str, node: roxmltree::Node, attr: &str) -> Result<Vector3<f64>, MocapError> {
    let s = node.attribute(attr).unwrap_or("0 0 0");
    let v: Vec<f64> = s
        .split_whitespace()
        .filter_map(|w| w.parse().ok())
        .collect();
    if v.len() != 3 {
        return Err(MocapError::new(
            source,
            Some(node.document().text_pos_at(node.range().start).row as usize),
            format!("attribute {attr}={s:?} needs 3 numbers"),
        ));
    }
    Ok(Vector3::new(v[0], v[1], v[2]))
}

fn child<'a, 'i>(n: roxmltree::Node<'a, 'i>, tag: &str) -> Option<roxmltree::Node<'a, 'i>> {
    n.children().find(|c| c.has_tag_name(tag))
}

/// The skeleton from the URDF: joint origins (scaled, converted) and the sole markers.
fn skeleton_from_urdf(source: &str, urdf: &str) -> Result<Skeleton, MocapError> {
    let doc = roxmltree::Document::parse(urdf)
        .map_err(|e| MocapError::new(source, None, e.to_string()))?;
    let axes = AxesConversion::y_up_x_forward();
    let find = |tag: &str, name: &str| {
        doc.descendants()
            .find(|n| n.has_tag_name(tag) && n.attribute("name") == Some(name))
            .ok_or_else(|| MocapError::new(source, None, format!("no <{tag} name={name:?}>")))
    };
    let mut joints = vec![Joint {
        name: "root".to_string(),
        parent: None,
        offset: Vector3::zeros(),
        dof: JointDof::Free,
    }];
    for (name, kind) in LAYOUT {
        let j = find("joint", name)?;
        let parent = child(j, "parent")
            .and_then(|p| p.attribute("link"))
            .ok_or_else(|| {
                MocapError::new(source, None, format!("joint {name:?} has no parent link"))
            })?;
        let parent = joints
            .iter()
            .position(|jt| jt.name == parent)
            .ok_or_else(|| {
                MocapError::new(
                    source,
                    None,
                    format!("joint {name:?}: parent {parent:?} is not an earlier joint"),
                )
            })?;
        let origin = match child(j, "origin") {
            Some(o) => xyz(source, o, "xyz")?,
            None => Vector3::zeros(),
        };
        let dof = match kind {
            Kind::Ball => JointDof::Ball {
                order: "quaternion".to_string(),
            },
            Kind::Fixed => JointDof::Fixed,
            Kind::Hinge => {
                let a = match child(j, "axis") {
                    Some(a) => xyz(source, a, "xyz")?,
                    None => Vector3::x(),
                };
                JointDof::Hinge {
                    axis: axes.vector(a.normalize()),
                }
            }
        };
        joints.push(Joint {
            name: name.to_string(),
            parent: Some(parent),
            offset: axes.vector(origin * URDF_SCALE),
            dof,
        });
    }
    for side in ["right", "left"] {
        let ankle = format!("{side}_ankle");
        let link = find("link", &ankle)?;
        let col = child(link, "collision").ok_or_else(|| {
            MocapError::new(source, None, format!("link {ankle:?} has no collision"))
        })?;
        let center = child(col, "origin")
            .map(|o| xyz(source, o, "xyz"))
            .transpose()?
            .unwrap_or_default();
        let size = child(col, "geometry")
            .and_then(|g| child(g, "box"))
            .ok_or_else(|| {
                MocapError::new(
                    source,
                    None,
                    format!("link {ankle:?}: collision is not a box"),
                )
            })
            .and_then(|b| xyz(source, b, "size"))?;
        let parent = joints
            .iter()
            .position(|j| j.name == ankle)
            .expect("ankle is in LAYOUT");
        // sole = bottom face (−y) of the box; heel/toe = its back/front edge (−x/+x), mid-width
        for (marker, sx) in [("heel", -0.5), ("toe", 0.5)] {
            let p = center + Vector3::new(sx * size.x, -0.5 * size.y, 0.0);
            joints.push(Joint {
                name: format!("{side}_{marker}"),
                parent: Some(parent),
                offset: axes.vector(p * URDF_SCALE),
                dof: JointDof::Fixed,
            });
        }
    }
    Ok(Skeleton { joints })
}

fn unit_quaternion(
    source: &str,
    frame: usize,
    field: &str,
    v: &[f64],
) -> Result<UnitQuaternion<f64>, MocapError> {
    let q = Quaternion::new(v[0], v[1], v[2], v[3]);
    if q.norm() < 1e-6 {
        return Err(MocapError::new(
            source,
            None,
            format!("frame {frame}: {field} quaternion has zero norm"),
        ));
    }
    Ok(UnitQuaternion::new_normalize(q))
}

/// Parses a DeepMimic clip's JSON text. `source` names the file in errors.
pub fn parse(source: &str, text: &str) -> Result<Motion, MocapError> {
    let skeleton = skeleton_from_urdf("deepmimic_humanoid.urdf", HUMANOID_URDF)?;
    let json: serde_json::Value = serde_json::from_str(text)
        .map_err(|e| MocapError::new(source, Some(e.line()), format!("invalid JSON: {e}")))?;
    let frames = json
        .get("Frames")
        .and_then(|f| f.as_array())
        .ok_or_else(|| MocapError::new(source, None, "no \"Frames\" array"))?;
    if frames.is_empty() {
        return Err(MocapError::new(source, None, "\"Frames\" is empty"));
    }
    let axes = AxesConversion::y_up_x_forward();
    let nj = skeleton.len();
    let mut roots = Vec::with_capacity(frames.len());
    let mut rotations = Vec::with_capacity(frames.len() * nj);
    let mut durations = Vec::with_capacity(frames.len());
    let mut row = [0.0; FRAME_LEN];
    for (k, f) in frames.iter().enumerate() {
        let vals = f
            .as_array()
            .ok_or_else(|| MocapError::new(source, None, format!("frame {k} is not an array")))?;
        if vals.len() != FRAME_LEN {
            return Err(MocapError::new(
                source,
                None,
                format!("frame {k} has {} numbers, expected {FRAME_LEN}", vals.len()),
            ));
        }
        for (i, v) in vals.iter().enumerate() {
            row[i] = v.as_f64().filter(|x| x.is_finite()).ok_or_else(|| {
                MocapError::new(
                    source,
                    None,
                    format!("frame {k}, entry {i}: {v} is not a finite number"),
                )
            })?;
        }
        durations.push(row[0]);
        roots.push(axes.vector(Vector3::new(row[1], row[2], row[3])));
        rotations.push(axes.rotation(unit_quaternion(source, k, "root", &row[4..8])?));
        let mut c = 8;
        for (name, kind) in LAYOUT {
            let q = match kind {
                Kind::Ball => {
                    let q = unit_quaternion(source, k, name, &row[c..c + 4])?;
                    c += 4;
                    axes.rotation(q)
                }
                Kind::Hinge => {
                    let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), row[c]);
                    c += 1;
                    axes.rotation(q)
                }
                Kind::Fixed => UnitQuaternion::identity(),
            };
            rotations.push(q);
        }
        // the sole markers are fixed
        rotations.extend(std::iter::repeat_n(
            UnitQuaternion::identity(),
            nj - 1 - LAYOUT.len(),
        ));
    }
    let frame_time = if durations.len() > 1 {
        durations[0]
    } else {
        1.0 / 30.0
    };
    if durations.len() > 1 {
        for (k, d) in durations[..durations.len() - 1].iter().enumerate() {
            if !(*d > 0.0 && (d - frame_time).abs() <= 1e-4 * frame_time) {
                return Err(MocapError::new(
                    source,
                    None,
                    format!("frame {k} lasts {d} s, frame 0 {frame_time} s; only evenly spaced frames are supported"),
                ));
            }
        }
    }
    Motion::new(source, skeleton, frame_time, roots, rotations)
}

/// Reads and parses a DeepMimic clip file.
pub fn load(path: &std::path::Path) -> Result<Motion, MocapError> {
    let source = path.display().to_string();
    let text =
        std::fs::read_to_string(path).map_err(|e| MocapError::new(&source, None, e.to_string()))?;
    parse(&source, &text)
}
