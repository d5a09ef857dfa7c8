//! BVH (Biovision hierarchy) reader, for both CMU conversions in the data set, plus a trimmer
//! that writes a smaller BVH of a joint subset (how the shipped clips were made).
//!
//! Conventions of the format: a joint's rotation channels compose in the order listed,
//! `R = R_a(α) R_b(β) R_c(γ)` for "CHANNELS 3 Arotation Brotation Crotation", angles in degrees;
//! the root's position is `OFFSET + position channels`; an `End Site` becomes a fixed joint named
//! `<parent>_End`.
//!
//! Units and axes, detected from the joint names (see [`BvhFlavor`]): both CMU variants are +Y up
//! with the subject facing +Z and its left at +X, converted by geta (x, y, z) = BVH (z, x, y)
//! ([`AxesConversion::y_up_z_forward`]). Lengths are centimetres in the iClone re-export and CMU
//! units (1/0.45 inch = 0.05644 m) in the cgspeed conversion, whose frame 0 is an added T-pose that
//! is dropped by default (motion is in frames 1..).

use nalgebra::{UnitQuaternion, Vector3};

use super::error::MocapError;
use super::motion::Motion;
use super::skeleton::{axis_rotation, AxesConversion, Joint, JointDof, Skeleton};

/// One CMU length unit in metres: ASF `:units length 0.45` means 1 unit = 1/0.45 inch.
pub const CMU_UNIT_M: f64 = 0.0254 / 0.45;

/// Which BVH export a file is, recognised from its joint names.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BvhFlavor {
    /// iClone / Character Creator re-export (`CC_Base_*` joints): centimetres, no T-pose frame.
    IClone,
    /// cgspeed (Bruce Hahne) conversion (`Hips`, `LHipJoint`, ...): CMU units, frame 0 a T-pose.
    CgSpeed,
    /// Any other BVH: the caller must give the length unit.
    Unknown,
}

/// Overrides of what the flavor implies.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BvhOptions {
    /// Metres per file length unit. Required for [`BvhFlavor::Unknown`].
    pub length_unit: Option<f64>,
    /// Drop frame 0 (an added T-pose). Default: true for cgspeed, false otherwise.
    pub drop_first_frame: Option<bool>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Channel {
    Position(char),
    Rotation(char),
}

#[derive(Clone, Debug)]
struct RawJoint {
    name: String,
    parent: Option<usize>,
    offset: [f64; 3],
    channels: Vec<Channel>,
    /// First column of this joint's channels in a motion line.
    column: usize,
    end_site: bool,
}

struct Hierarchy {
    joints: Vec<RawJoint>,
    num_channels: usize,
    /// 0-based index of the `MOTION` line.
    motion_line: usize,
}

struct Tokens<'a> {
    source: &'a str,
    lines: Vec<&'a str>,
    line: usize,
    words: std::vec::IntoIter<&'a str>,
}

impl<'a> Tokens<'a> {
    fn new(source: &'a str, text: &'a str) -> Self {
        Tokens {
            source,
            lines: text.lines().collect(),
            line: 0,
            words: Vec::new().into_iter(),
        }
    }

    /// 1-based number of the line the last token came from.
    fn line_no(&self) -> usize {
        self.line
    }

    fn next(&mut self) -> Option<&'a str> {
        loop {
            if let Some(w) = self.words.next() {
                return Some(w);
            }
            if self.line >= self.lines.len() {
                return None;
            }
            self.words = self.lines[self.line]
                .split_whitespace()
                .collect::<Vec<_>>()
                .into_iter();
            self.line += 1;
        }
    }

    fn err(&self, msg: impl Into<String>) -> MocapError {
        MocapError::at(self.source, self.line_no().max(1), msg)
    }

    fn expect(&mut self, what: &str) -> Result<(), MocapError> {
        match self.next() {
            Some(w) if w == what => Ok(()),
            Some(w) => Err(self.err(format!("expected {what:?}, found {w:?}"))),
            None => Err(self.err(format!("expected {what:?}, found end of file"))),
        }
    }

    fn word(&mut self, what: &str) -> Result<&'a str, MocapError> {
        self.next()
            .ok_or_else(|| self.err(format!("expected {what}, found end of file")))
    }

    fn number(&mut self, what: &str) -> Result<f64, MocapError> {
        let w = self.word(what)?;
        parse_f64(w).ok_or_else(|| self.err(format!("expected {what} (a number), found {w:?}")))
    }
}

fn parse_f64(w: &str) -> Option<f64> {
    w.parse::<f64>().ok().filter(|v| v.is_finite())
}

fn parse_hierarchy(source: &str, text: &str) -> Result<Hierarchy, MocapError> {
    let mut t = Tokens::new(source, text);
    t.expect("HIERARCHY")?;
    t.expect("ROOT")?;
    let mut joints: Vec<RawJoint> = Vec::new();
    let mut num_channels = 0;
    // stack of open joints; `None` marks an End Site block
    let mut stack: Vec<Option<usize>> = Vec::new();
    let name = t.word("the root joint's name")?.to_string();
    open_joint(
        &mut t,
        &mut joints,
        &mut stack,
        name,
        None,
        false,
        &mut num_channels,
    )?;
    while !stack.is_empty() {
        let w = t.word("JOINT, End Site or }")?;
        match w {
            "}" => {
                stack.pop();
            }
            "JOINT" => {
                let parent = current(&t, &stack)?;
                let name = t.word("a joint name")?.to_string();
                open_joint(
                    &mut t,
                    &mut joints,
                    &mut stack,
                    name,
                    Some(parent),
                    false,
                    &mut num_channels,
                )?;
            }
            "End" => {
                t.expect("Site")?;
                let parent = current(&t, &stack)?;
                let base = format!("{}_End", joints[parent].name);
                let mut name = base.clone();
                let mut i = 2;
                while joints.iter().any(|j| j.name == name) {
                    name = format!("{base}{i}");
                    i += 1;
                }
                open_joint(
                    &mut t,
                    &mut joints,
                    &mut stack,
                    name,
                    Some(parent),
                    true,
                    &mut num_channels,
                )?;
            }
            _ => return Err(t.err(format!("expected JOINT, End Site or }}, found {w:?}"))),
        }
    }
    t.expect("MOTION")?;
    let motion_line = t.line_no() - 1;
    Ok(Hierarchy {
        joints,
        num_channels,
        motion_line,
    })
}

fn current(t: &Tokens, stack: &[Option<usize>]) -> Result<usize, MocapError> {
    match stack.last() {
        Some(Some(j)) => Ok(*j),
        _ => Err(t.err("an End Site cannot have children")),
    }
}

fn open_joint(
    t: &mut Tokens,
    joints: &mut Vec<RawJoint>,
    stack: &mut Vec<Option<usize>>,
    name: String,
    parent: Option<usize>,
    end_site: bool,
    num_channels: &mut usize,
) -> Result<(), MocapError> {
    if joints.iter().any(|j| j.name == name) {
        return Err(t.err(format!("joint name {name:?} appears twice")));
    }
    t.expect("{")?;
    t.expect("OFFSET")?;
    let offset = [
        t.number("OFFSET x")?,
        t.number("OFFSET y")?,
        t.number("OFFSET z")?,
    ];
    let mut channels = Vec::new();
    if !end_site {
        t.expect("CHANNELS")?;
        let w = t.word("the channel count")?;
        let n: usize = w
            .parse()
            .map_err(|_| t.err(format!("expected the channel count, found {w:?}")))?;
        for _ in 0..n {
            let c = t.word("a channel name")?;
            let axis = c.chars().next().unwrap_or(' ').to_ascii_uppercase();
            let ch = match (&c[c.len().min(1)..], axis) {
                ("position", 'X' | 'Y' | 'Z') => Channel::Position(axis),
                ("rotation", 'X' | 'Y' | 'Z') => Channel::Rotation(axis),
                _ => return Err(t.err(format!("unknown channel {c:?} of joint {name:?}"))),
            };
            if parent.is_some() && matches!(ch, Channel::Position(_)) {
                return Err(t.err(format!(
                    "joint {name:?} has position channels; only the root may (not supported elsewhere)"
                )));
            }
            channels.push(ch);
        }
        if channels
            .iter()
            .filter(|c| matches!(c, Channel::Rotation(_)))
            .count()
            > 3
        {
            return Err(t.err(format!("joint {name:?} has more than 3 rotation channels")));
        }
    }
    joints.push(RawJoint {
        name,
        parent,
        offset,
        column: *num_channels,
        end_site,
        channels,
    });
    *num_channels += joints.last().map_or(0, |j| j.channels.len());
    stack.push(if end_site {
        None
    } else {
        Some(joints.len() - 1)
    });
    Ok(())
}

/// Which BVH export the joint names show.
fn flavor(joints: &[RawJoint]) -> BvhFlavor {
    let has = |n: &str| joints.iter().any(|j| j.name == n);
    if joints[0].name.starts_with("CC_Base_") {
        BvhFlavor::IClone
    } else if has("Hips") && has("LHipJoint") && has("LeftUpLeg") {
        BvhFlavor::CgSpeed
    } else {
        BvhFlavor::Unknown
    }
}

/// The `Frames:` and `Frame Time:` header lines, and the numbers of every motion line.
struct MotionBlock {
    frame_time: f64,
    values: Vec<f64>,
    frames: usize,
}

fn parse_motion(source: &str, text: &str, h: &Hierarchy) -> Result<MotionBlock, MocapError> {
    let mut lines = text.lines().enumerate().skip(h.motion_line + 1);
    let mut header = |key: &str| -> Result<(usize, String), MocapError> {
        for (i, l) in lines.by_ref() {
            let l = l.trim();
            if l.is_empty() {
                continue;
            }
            return match l.strip_prefix(key) {
                Some(rest) => Ok((i + 1, rest.trim().to_string())),
                None => Err(MocapError::at(
                    source,
                    i + 1,
                    format!("expected {key:?}, found {l:?}"),
                )),
            };
        }
        Err(MocapError::new(
            source,
            None,
            format!("expected {key:?}, found end of file"),
        ))
    };
    let (fl, frames) = header("Frames:")?;
    let frames: usize = frames.parse().map_err(|_| {
        MocapError::at(
            source,
            fl,
            format!("frame count {frames:?} is not a whole number"),
        )
    })?;
    let (tl, ft) = header("Frame Time:")?;
    let frame_time = parse_f64(&ft).filter(|v| *v > 0.0).ok_or_else(|| {
        MocapError::at(
            source,
            tl,
            format!("frame time {ft:?} is not a positive number"),
        )
    })?;
    let mut values = Vec::with_capacity(frames * h.num_channels);
    let mut got = 0;
    for (i, l) in lines {
        if l.trim().is_empty() {
            continue;
        }
        if got == frames {
            return Err(MocapError::at(
                source,
                i + 1,
                format!("more motion lines than the {frames} frames the header declares"),
            ));
        }
        let before = values.len();
        for w in l.split_whitespace() {
            let v = parse_f64(w).ok_or_else(|| {
                MocapError::at(source, i + 1, format!("{w:?} is not a finite number"))
            })?;
            values.push(v);
        }
        let n = values.len() - before;
        if n != h.num_channels {
            return Err(MocapError::at(
                source,
                i + 1,
                format!(
                    "motion line has {n} values, the hierarchy declares {} channels",
                    h.num_channels
                ),
            ));
        }
        got += 1;
    }
    if got != frames {
        return Err(MocapError::new(
            source,
            None,
            format!("the header declares {frames} frames, the file has {got} motion lines"),
        ));
    }
    Ok(MotionBlock {
        frame_time,
        values,
        frames,
    })
}

/// Parses BVH text. `source` names the file in errors.
pub fn parse(source: &str, text: &str, options: BvhOptions) -> Result<Motion, MocapError> {
    let h = parse_hierarchy(source, text)?;
    let m = parse_motion(source, text, &h)?;
    let fl = flavor(&h.joints);
    let unit = match (options.length_unit, fl) {
        (Some(u), _) if u.is_finite() && u > 0.0 => u,
        (Some(u), _) => {
            return Err(MocapError::argument(
                "length_unit",
                format!("must be a positive number of metres per unit, got {u}"),
            ))
        }
        (None, BvhFlavor::IClone) => 0.01,
        (None, BvhFlavor::CgSpeed) => CMU_UNIT_M,
        (None, BvhFlavor::Unknown) => {
            return Err(MocapError::new(
                source,
                None,
                "not a known CMU BVH export (iClone CC_Base_* or cgspeed Hips/LHipJoint); give the length unit",
            ))
        }
    };
    let drop_first = options.drop_first_frame.unwrap_or(fl == BvhFlavor::CgSpeed);
    let first = usize::from(drop_first);
    if m.frames <= first {
        return Err(MocapError::new(source, None, "no motion frames"));
    }
    let axes = AxesConversion::y_up_z_forward();
    let to_geta = |v: [f64; 3]| axes.vector(Vector3::from(v) * unit);
    let joints = h
        .joints
        .iter()
        .map(|r| Joint {
            name: r.name.clone(),
            parent: r.parent,
            // the root's OFFSET is folded into the root positions
            offset: if r.parent.is_none() {
                Vector3::zeros()
            } else {
                to_geta(r.offset)
            },
            dof: if r.end_site {
                JointDof::Fixed
            } else if r.parent.is_none() {
                JointDof::Free
            } else {
                JointDof::Ball {
                    order: r
                        .channels
                        .iter()
                        .filter_map(|c| match c {
                            Channel::Rotation(a) => Some(*a),
                            Channel::Position(_) => None,
                        })
                        .collect(),
                }
            },
        })
        .collect();
    let skeleton = Skeleton { joints };
    let nj = h.joints.len();
    let nf = m.frames - first;
    let mut roots = Vec::with_capacity(nf);
    let mut rotations = Vec::with_capacity(nf * nj);
    for k in first..m.frames {
        let row = &m.values[k * h.num_channels..(k + 1) * h.num_channels];
        for (j, r) in h.joints.iter().enumerate() {
            let mut q = UnitQuaternion::identity();
            let mut p = r.offset;
            for (c, ch) in r.channels.iter().enumerate() {
                let v = row[r.column + c];
                match *ch {
                    Channel::Position(a) => p[(a as u8 - b'X') as usize] += v,
                    Channel::Rotation(a) => {
                        q *= axis_rotation(a, v.to_radians()).expect("axis letter checked on parse")
                    }
                }
            }
            if j == 0 {
                roots.push(to_geta(p));
            }
            rotations.push(axes.rotation(q));
        }
    }
    Motion::new(source, skeleton, m.frame_time, roots, rotations)
}

/// Reads and parses a BVH file.
pub fn load(path: &std::path::Path, options: BvhOptions) -> Result<Motion, MocapError> {
    let source = path.display().to_string();
    let text =
        std::fs::read_to_string(path).map_err(|e| MocapError::new(&source, None, e.to_string()))?;
    parse(&source, &text, options)
}

/// Writes a BVH of the joints in `keep` and their ancestors (with End Sites only where the
/// source had them under a kept joint), every frame from `first_frame` on, values rounded to
/// `decimals`. Dropping leaf subtrees leaves the kept joints' motion unchanged, since no kept joint
/// depends on a dropped one.
pub fn trim(
    source: &str,
    text: &str,
    keep: &[&str],
    first_frame: usize,
    decimals: usize,
) -> Result<String, MocapError> {
    use std::fmt::Write;
    let h = parse_hierarchy(source, text)?;
    let m = parse_motion(source, text, &h)?;
    let nj = h.joints.len();
    let mut kept = vec![false; nj];
    for name in keep {
        let j = h
            .joints
            .iter()
            .position(|r| r.name == *name)
            .ok_or_else(|| MocapError::argument("keep", format!("no joint named {name:?}")))?;
        let mut k = Some(j);
        while let Some(i) = k {
            kept[i] = true;
            k = h.joints[i].parent;
        }
    }
    for j in 0..nj {
        if h.joints[j].end_site && h.joints[j].parent.is_some_and(|p| kept[p]) {
            kept[j] = true;
        }
    }
    let mut out = String::from("HIERARCHY\n");
    let depth = |mut j: usize| {
        let mut d = 0;
        while let Some(p) = h.joints[j].parent {
            d += 1;
            j = p;
        }
        d
    };
    let mut open: Vec<usize> = Vec::new();
    let close_to = |out: &mut String, open: &mut Vec<usize>, parent: Option<usize>| {
        while let Some(&top) = open.last() {
            if Some(top) == parent {
                break;
            }
            open.pop();
            let _ = writeln!(out, "{}}}", "  ".repeat(depth(top)));
        }
    };
    for j in (0..nj).filter(|&j| kept[j]) {
        let r = &h.joints[j];
        close_to(&mut out, &mut open, r.parent);
        let ind = "  ".repeat(depth(j));
        let head = match (r.parent, r.end_site) {
            (None, _) => format!("ROOT {}", r.name),
            (_, true) => "End Site".to_string(),
            _ => format!("JOINT {}", r.name),
        };
        let _ = writeln!(out, "{ind}{head}\n{ind}{{");
        let _ = writeln!(
            out,
            "{ind}  OFFSET {} {} {}",
            r.offset[0], r.offset[1], r.offset[2]
        );
        if !r.end_site {
            let names: Vec<String> = r
                .channels
                .iter()
                .map(|c| match c {
                    Channel::Position(a) => format!("{a}position"),
                    Channel::Rotation(a) => format!("{a}rotation"),
                })
                .collect();
            let _ = writeln!(out, "{ind}  CHANNELS {} {}", names.len(), names.join(" "));
        }
        open.push(j);
    }
    close_to(&mut out, &mut open, None);
    let frames = m.frames.saturating_sub(first_frame);
    let _ = write!(
        out,
        "MOTION\nFrames: {frames}\nFrame Time: {}\n",
        m.frame_time
    );
    for k in first_frame..m.frames {
        let row = &m.values[k * h.num_channels..(k + 1) * h.num_channels];
        let mut first = true;
        for (_, r) in h.joints.iter().enumerate().filter(|(j, _)| kept[*j]) {
            for c in 0..r.channels.len() {
                let v = row[r.column + c];
                let s = format!("{v:.decimals$}");
                // "-0.0000" → "0": shorter, same value
                let s = if s
                    .trim_start_matches('-')
                    .trim_matches(|c| c == '0' || c == '.')
                    .is_empty()
                {
                    "0".to_string()
                } else {
                    s
                };
                if !first {
                    out.push(' ');
                }
                out.push_str(&s);
                first = false;
            }
        }
        out.push('\n');
    }
    Ok(out)
}
