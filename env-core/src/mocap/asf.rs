//! Acclaim ASF (skeleton) + AMC (motion) reader, as in the original CMU database.
//!
//! ASF conventions: each bone has a `direction` (unit vector, world axes at rest) and a `length`;
//! its joint sits at the end of its parent bone (the root's children at the root `position`).
//! A bone's motion `M` (its `dof` channels, composed in the order listed, each about a fixed axis:
//! "rx ry rz" gives `M = R_z R_y R_x`) acts in the bone's `axis` frame `C`, so its rotation in the
//! parent's frame is `C M C⁻¹`. The root's rotation channels (`order`) compose the same way.
//! Bones with no children get an end-site joint `<bone>_End` at the bone's tip.
//!
//! Units: `:units length L` means 1 file unit = 1/L inch (CMU: L = 0.45, 0.05644 m); angles in
//! degrees unless `:units angle rad` / AMC `:RADIANS`. Axes: +Y up, subject facing +Z, left +X,
//! converted by geta (x, y, z) = ASF (z, x, y). AMC stores no frame rate; CMU captured at 120 Hz,
//! the default.

use std::collections::HashMap;

use nalgebra::{UnitQuaternion, Vector3};

use super::error::MocapError;
use super::motion::Motion;
use super::skeleton::{axis_rotation, AxesConversion, Joint, JointDof, Skeleton};

/// CMU's capture rate; AMC files do not store one.
pub const CMU_FRAME_TIME: f64 = 1.0 / 120.0;

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AmcOptions {
    /// Seconds per AMC frame (default [`CMU_FRAME_TIME`]).
    pub frame_time: Option<f64>,
}

#[derive(Clone, Debug)]
struct Bone {
    name: String,
    direction: Vector3<f64>,
    length: f64,
    /// The `axis` frame `C`, source axes.
    axis: UnitQuaternion<f64>,
    /// Rotation dof axis letters, in file order.
    dofs: Vec<char>,
    line: usize,
}

struct Asf {
    length_unit: f64,
    degrees: bool,
    root_order: Vec<String>,
    root_axis: UnitQuaternion<f64>,
    root_position: Vector3<f64>,
    bones: Vec<Bone>,
    children: HashMap<String, Vec<String>>,
}

/// Non-empty lines without comments, with their 1-based numbers.
fn content_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'))
}

fn numbers(source: &str, line: usize, words: &[&str], what: &str) -> Result<Vec<f64>, MocapError> {
    words
        .iter()
        .map(|w| {
            w.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    MocapError::at(
                        source,
                        line,
                        format!("{what}: {w:?} is not a finite number"),
                    )
                })
        })
        .collect()
}

fn fixed_axes_rotation(order: &[char], angles: &[f64]) -> Option<UnitQuaternion<f64>> {
    let mut q = UnitQuaternion::identity();
    for (a, v) in order.iter().zip(angles) {
        q = axis_rotation(*a, *v)? * q;
    }
    Some(q)
}

fn parse_asf(source: &str, text: &str) -> Result<Asf, MocapError> {
    let mut asf = Asf {
        length_unit: 1.0,
        degrees: true,
        root_order: Vec::new(),
        root_axis: UnitQuaternion::identity(),
        root_position: Vector3::zeros(),
        bones: Vec::new(),
        children: HashMap::new(),
    };
    let mut section = String::new();
    let mut bone: Option<Bone> = None;
    let mut root_axis_order: Vec<char> = vec!['X', 'Y', 'Z'];
    let mut root_orientation = [0.0; 3];
    let mut in_hierarchy_block = false;
    for (ln, l) in content_lines(text) {
        let w: Vec<&str> = l.split_whitespace().collect();
        if let Some(s) = w[0].strip_prefix(':') {
            section = s.to_ascii_lowercase();
            continue;
        }
        let bad = |msg: String| MocapError::at(source, ln, msg);
        match section.as_str() {
            "units" => match w[0] {
                "length" if w.len() == 2 => {
                    let v = numbers(source, ln, &w[1..], "units length")?[0];
                    if v <= 0.0 {
                        return Err(bad(format!("units length must be positive, got {v}")));
                    }
                    asf.length_unit = v;
                }
                "angle" if w.len() == 2 => {
                    asf.degrees = match w[1] {
                        "deg" => true,
                        "rad" => false,
                        u => return Err(bad(format!("units angle must be deg or rad, got {u:?}"))),
                    }
                }
                _ => {}
            },
            "root" => match w[0] {
                "order" => asf.root_order = w[1..].iter().map(|s| s.to_ascii_uppercase()).collect(),
                "axis" if w.len() == 2 => {
                    root_axis_order = w[1].to_ascii_uppercase().chars().collect()
                }
                "position" | "orientation" => {
                    let v = numbers(source, ln, &w[1..], w[0])?;
                    if v.len() != 3 {
                        return Err(bad(format!(
                            "root {} needs 3 numbers, got {}",
                            w[0],
                            v.len()
                        )));
                    }
                    if w[0] == "position" {
                        asf.root_position = Vector3::new(v[0], v[1], v[2]);
                    } else {
                        root_orientation = [v[0], v[1], v[2]];
                    }
                }
                _ => {}
            },
            "bonedata" => {
                match w[0] {
                    "begin" => {
                        bone = Some(Bone {
                            name: String::new(),
                            direction: Vector3::zeros(),
                            length: 0.0,
                            axis: UnitQuaternion::identity(),
                            dofs: Vec::new(),
                            line: ln,
                        })
                    }
                    "end" => {
                        let b = bone
                            .take()
                            .ok_or_else(|| bad("\"end\" without \"begin\"".into()))?;
                        if b.name.is_empty() {
                            return Err(MocapError::at(source, b.line, "bone without a name"));
                        }
                        asf.bones.push(b);
                    }
                    key => {
                        let b = bone
                            .as_mut()
                            .ok_or_else(|| bad(format!("{key:?} outside a begin/end block")))?;
                        match key {
                            "name" if w.len() == 2 => b.name = w[1].to_string(),
                            "direction" => {
                                let v = numbers(source, ln, &w[1..], "direction")?;
                                if v.len() != 3 {
                                    return Err(bad(format!(
                                        "direction needs 3 numbers, got {}",
                                        v.len()
                                    )));
                                }
                                b.direction = Vector3::new(v[0], v[1], v[2]);
                            }
                            "length" if w.len() == 2 => {
                                b.length = numbers(source, ln, &w[1..], "length")?[0]
                            }
                            "axis" if w.len() == 5 => {
                                let v = numbers(source, ln, &w[1..4], "axis")?;
                                let order: Vec<char> = w[4].to_ascii_uppercase().chars().collect();
                                let v: Vec<f64> = v
                                    .iter()
                                    .map(|a| if asf.degrees { a.to_radians() } else { *a })
                                    .collect();
                                b.axis = fixed_axes_rotation(&order, &v)
                                    .filter(|_| order.len() == 3)
                                    .ok_or_else(|| {
                                        bad(format!(
                                            "axis order {:?} is not a permutation of XYZ",
                                            w[4]
                                        ))
                                    })?;
                            }
                            "dof" => {
                                for d in &w[1..] {
                                    let d = d.to_ascii_lowercase();
                                    match d.as_str() {
                                    "rx" | "ry" | "rz" => b.dofs.push(d.as_bytes()[1].to_ascii_uppercase() as char),
                                    _ => return Err(bad(format!("bone {:?}: dof {d:?} is not supported (only rx, ry, rz)", b.name))),
                                }
                                }
                            }
                            _ => {}
                        }
                    }
                }
            }
            "hierarchy" => match w[0] {
                "begin" => in_hierarchy_block = true,
                "end" => in_hierarchy_block = false,
                parent if in_hierarchy_block => {
                    asf.children
                        .entry(parent.to_string())
                        .or_default()
                        .extend(w[1..].iter().map(|s| s.to_string()));
                }
                _ => return Err(bad(format!("hierarchy line {l:?} outside begin/end"))),
            },
            _ => {}
        }
    }
    if bone.is_some() {
        return Err(MocapError::new(
            source,
            None,
            "bone block not closed by \"end\"",
        ));
    }
    let rad: Vec<f64> = root_orientation
        .iter()
        .map(|a| if asf.degrees { a.to_radians() } else { *a })
        .collect();
    asf.root_axis = fixed_axes_rotation(&root_axis_order, &rad)
        .ok_or_else(|| MocapError::new(source, None, "root axis is not a permutation of XYZ"))?;
    if asf.root_order.is_empty() {
        return Err(MocapError::new(source, None, "no :root order line"));
    }
    for o in &asf.root_order {
        if !matches!(o.as_str(), "TX" | "TY" | "TZ" | "RX" | "RY" | "RZ") {
            return Err(MocapError::new(
                source,
                None,
                format!("root order entry {o:?} is not one of TX TY TZ RX RY RZ"),
            ));
        }
    }
    Ok(asf)
}

/// Builds the joint list in depth-first order from the root.
fn build_skeleton(
    source: &str,
    asf: &Asf,
    unit: f64,
) -> Result<(Skeleton, Vec<Option<usize>>), MocapError> {
    let axes = AxesConversion::y_up_z_forward();
    let mut joints = vec![Joint {
        name: "root".to_string(),
        parent: None,
        offset: Vector3::zeros(),
        dof: JointDof::Free,
    }];
    // joint index → bone index (None for the root and end sites)
    let mut bone_of = vec![None];
    let mut stack: Vec<(String, usize)> = vec![("root".to_string(), 0)];
    let mut seen = 0;
    while let Some((name, j)) = stack.pop() {
        let kids = asf.children.get(&name).cloned().unwrap_or_default();
        let parent_vec = match bone_of[j] {
            Some(b) => {
                let b: &Bone = &asf.bones[b];
                b.direction * b.length
            }
            None => Vector3::zeros(),
        };
        for kid in kids.iter().rev() {
            let b = asf
                .bones
                .iter()
                .position(|b| &b.name == kid)
                .ok_or_else(|| {
                    MocapError::new(
                        source,
                        None,
                        format!("hierarchy names bone {kid:?}, which :bonedata does not define"),
                    )
                })?;
            if joints.iter().any(|jt| &jt.name == kid) {
                return Err(MocapError::new(
                    source,
                    None,
                    format!("bone {kid:?} appears twice in the hierarchy"),
                ));
            }
            let bone = &asf.bones[b];
            joints.push(Joint {
                name: kid.clone(),
                parent: Some(j),
                offset: axes.vector(parent_vec * unit),
                dof: match bone.dofs.len() {
                    0 => JointDof::Fixed,
                    3 => JointDof::Ball {
                        order: bone.dofs.iter().collect(),
                    },
                    _ => JointDof::Partial {
                        axes: bone.dofs.iter().collect(),
                    },
                },
            });
            bone_of.push(Some(b));
            seen += 1;
            stack.push((kid.clone(), joints.len() - 1));
        }
        if kids.is_empty() {
            if let Some(b) = bone_of[j] {
                let tip = asf.bones[b].direction * asf.bones[b].length;
                joints.push(Joint {
                    name: format!("{name}_End"),
                    parent: Some(j),
                    offset: axes.vector(tip * unit),
                    dof: JointDof::Fixed,
                });
                bone_of.push(None);
            }
        }
    }
    if seen != asf.bones.len() {
        let missing: Vec<&str> = asf
            .bones
            .iter()
            .filter(|b| !joints.iter().any(|j| j.name == b.name))
            .map(|b| b.name.as_str())
            .collect();
        return Err(MocapError::new(
            source,
            None,
            format!(
                "bones not reachable from the root in :hierarchy: {}",
                missing.join(", ")
            ),
        ));
    }
    // a joint is pushed while its parent is expanded, so parents precede children
    Ok((Skeleton { joints }, bone_of))
}

/// Parses an ASF skeleton and an AMC motion of it.
pub fn parse(
    asf_source: &str,
    asf_text: &str,
    amc_source: &str,
    amc_text: &str,
    options: AmcOptions,
) -> Result<Motion, MocapError> {
    let asf = parse_asf(asf_source, asf_text)?;
    let unit = 0.0254 / asf.length_unit;
    let (skeleton, bone_of) = build_skeleton(asf_source, &asf, unit)?;
    let frame_time = options.frame_time.unwrap_or(CMU_FRAME_TIME);
    if !(frame_time.is_finite() && frame_time > 0.0) {
        return Err(MocapError::argument(
            "frame_time",
            format!("must be a positive number of seconds, got {frame_time}"),
        ));
    }
    let axes = AxesConversion::y_up_z_forward();
    let nj = skeleton.len();
    let joint_of_bone: HashMap<&str, usize> = bone_of
        .iter()
        .enumerate()
        .filter_map(|(j, b)| b.map(|b| (asf.bones[b].name.as_str(), j)))
        .collect();
    let mut degrees = asf.degrees;
    let mut roots: Vec<Vector3<f64>> = Vec::new();
    let mut rotations: Vec<UnitQuaternion<f64>> = Vec::new();
    let mut in_frame = false;
    let mut frame_seen = vec![false; nj];
    let finish = |frame_seen: &[bool], line: usize| -> Result<(), MocapError> {
        for (j, seen) in frame_seen.iter().enumerate() {
            let needs = j == 0 || bone_of[j].is_some_and(|b| !asf.bones[b].dofs.is_empty());
            if needs && !seen {
                return Err(MocapError::at(
                    amc_source,
                    line,
                    format!(
                        "frame before this line has no line for {:?}",
                        skeleton.joints[j].name
                    ),
                ));
            }
        }
        Ok(())
    };
    let mut last_line = 0;
    for (ln, l) in content_lines(amc_text) {
        last_line = ln;
        let w: Vec<&str> = l.split_whitespace().collect();
        if w[0].starts_with(':') {
            match w[0].to_ascii_uppercase().as_str() {
                ":DEGREES" => degrees = true,
                ":RADIANS" => degrees = false,
                _ => {}
            }
            continue;
        }
        if w.len() == 1 && w[0].parse::<u64>().is_ok() {
            if in_frame {
                finish(&frame_seen, ln)?;
            }
            in_frame = true;
            frame_seen.iter_mut().for_each(|s| *s = false);
            roots.push(asf.root_position);
            rotations.extend(std::iter::repeat_n(UnitQuaternion::identity(), nj));
            continue;
        }
        if !in_frame {
            return Err(MocapError::at(
                amc_source,
                ln,
                format!("{:?} before the first frame number", w[0]),
            ));
        }
        let vals = numbers(amc_source, ln, &w[1..], w[0])?;
        let ang = |v: f64| if degrees { v.to_radians() } else { v };
        let k = roots.len() - 1;
        if w[0] == "root" {
            if vals.len() != asf.root_order.len() {
                return Err(MocapError::at(
                    amc_source,
                    ln,
                    format!(
                        "root has {} values, the ASF root order has {}",
                        vals.len(),
                        asf.root_order.len()
                    ),
                ));
            }
            let mut order = Vec::new();
            let mut angles = Vec::new();
            let mut p = asf.root_position;
            for (o, v) in asf.root_order.iter().zip(&vals) {
                let axis = o.as_bytes()[1] as char;
                if o.starts_with('T') {
                    p[(axis as u8 - b'X') as usize] += v;
                } else {
                    order.push(axis);
                    angles.push(ang(*v));
                }
            }
            let m = fixed_axes_rotation(&order, &angles).expect("root order checked on ASF parse");
            roots[k] = axes.vector(p * unit);
            rotations[k * nj] = axes.rotation(asf.root_axis * m * asf.root_axis.inverse());
            frame_seen[0] = true;
            continue;
        }
        let j = *joint_of_bone.get(w[0]).ok_or_else(|| {
            MocapError::at(
                amc_source,
                ln,
                format!("bone {:?} is not in the ASF skeleton", w[0]),
            )
        })?;
        let bone = &asf.bones[bone_of[j].expect("bone joint")];
        if vals.len() != bone.dofs.len() {
            return Err(MocapError::at(
                amc_source,
                ln,
                format!(
                    "bone {:?} has {} values, the ASF declares {} dof",
                    w[0],
                    vals.len(),
                    bone.dofs.len()
                ),
            ));
        }
        let angles: Vec<f64> = vals.iter().map(|v| ang(*v)).collect();
        let m = fixed_axes_rotation(&bone.dofs, &angles).expect("dof letters checked on ASF parse");
        rotations[k * nj + j] = axes.rotation(bone.axis * m * bone.axis.inverse());
        frame_seen[j] = true;
    }
    if !in_frame {
        return Err(MocapError::new(amc_source, None, "no frames"));
    }
    finish(&frame_seen, last_line)?;
    Motion::new(amc_source, skeleton, frame_time, roots, rotations)
}

/// Reads and parses an ASF + AMC pair.
pub fn load(
    asf_path: &std::path::Path,
    amc_path: &std::path::Path,
    options: AmcOptions,
) -> Result<Motion, MocapError> {
    let read = |p: &std::path::Path| {
        let s = p.display().to_string();
        std::fs::read_to_string(p)
            .map(|t| (s.clone(), t))
            .map_err(|e| MocapError::new(&s, None, e.to_string()))
    };
    let (a, at) = read(asf_path)?;
    let (m, mt) = read(amc_path)?;
    parse(&a, &at, &m, &mt, options)
}
