//! Floor height and per-frame foot contact states (face, edge, point, none) of a [`Motion`].
//!
//! Each foot is a leg chain (hip, knee, ankle joints) and up to three markers along the sole: a
//! heel, an optional ball (metatarsal line) and a toe. The CMU skeletons have no heel joint, so
//! their ankle joint stands in for the heel; the DeepMimic humanoid has heel and toe markers at the
//! back and front edge of its foot box (see [`super::deepmimic`]).
//!
//! Method (thresholds in [`ContactOptions`]):
//! 1. The **floor** of a clip is a plane: fitted by least squares to the lowest slow marker of
//!    each foot in each frame, refitted without the points more than `height_tol` above it, and
//!    lowered to touch the lowest height any foot marker reaches. Its slope is shrunk toward level
//!    unless the feet span more than about half a metre. No source file records the floor; the
//!    iClone feet rest about 10 cm above y = 0, and the stance feet of the iClone 07_02 walk rise
//!    about 5 cm over its 4 m, so a level floor would miss the last steps.
//! 2. Each marker's **planted height** above the floor is the 5th percentile of its height over
//!    the frames in which it moves slower than `speed_tol` (a heel marker on the ankle stands higher
//!    than a toe marker even when the sole is flat).
//! 3. A marker is **in contact** in a frame when it is within `height_tol` of its planted height
//!    and slower than `speed_tol` (central-difference speed of its global position).
//! 4. The foot's **state** follows from which markers touch, as in Zheng's dissertation (ch. 4: a
//!    face has ≥ 3 contact vertices, an edge 2, a point 1), reading the heel and the ball/toe line as
//!    edges of a sole with width:
//!    heel and (ball or toe) → face; heel alone → edge (heel strike); ball and toe → edge (toe-off,
//!    rolling about the metatarsal line); toe alone on a foot without a ball marker → edge (front
//!    edge of the box); ball alone or toe alone → point (on tip-toe / pointe); nothing → none.

use nalgebra::Vector3;

use super::error::MocapError;
use super::motion::Motion;
use super::skeleton::Skeleton;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum ContactState {
    None = 0,
    Point = 1,
    Edge = 2,
    Face = 3,
}

impl ContactState {
    pub fn as_str(self) -> &'static str {
        match self {
            ContactState::None => "none",
            ContactState::Point => "point",
            ContactState::Edge => "edge",
            ContactState::Face => "face",
        }
    }
}

/// A foot: its leg chain and sole markers, as joint indices of the skeleton.
#[derive(Clone, Debug, PartialEq)]
pub struct Foot {
    pub name: String,
    pub hip: usize,
    pub knee: usize,
    pub ankle: usize,
    pub heel: usize,
    pub ball: Option<usize>,
    pub toe: usize,
}

impl Foot {
    /// The markers: heel, ball (if any), toe.
    pub fn markers(&self) -> impl Iterator<Item = usize> + '_ {
        std::iter::once(self.heel)
            .chain(self.ball)
            .chain(std::iter::once(self.toe))
    }

    pub(crate) fn validate(&self, skeleton: &Skeleton) -> Result<(), MocapError> {
        let n = skeleton.len();
        let all = [self.hip, self.knee, self.ankle, self.heel, self.toe];
        if all.iter().chain(self.ball.iter()).any(|&j| j >= n) {
            return Err(MocapError::argument(
                "feet",
                format!("foot {:?} names a joint index >= {n}", self.name),
            ));
        }
        let chain = skeleton.parent(self.ankle) == Some(self.knee)
            && skeleton.parent(self.knee) == Some(self.hip);
        let markers_on_foot = self.markers().all(|m| skeleton.is_ancestor(self.ankle, m));
        if !chain || !markers_on_foot {
            return Err(MocapError::argument(
                "feet",
                format!("foot {:?}: need hip → knee → ankle parent links and markers on the ankle's subtree", self.name),
            ));
        }
        Ok(())
    }
}

/// Joint names of the feet of the known skeletons: name, hip, knee, ankle, heel, ball, toe.
const KNOWN_FEET: [[&str; 7]; 8] = [
    [
        "left",
        "CC_Base_L_Thigh",
        "CC_Base_L_Calf",
        "CC_Base_L_Foot",
        "CC_Base_L_Foot",
        "CC_Base_L_ToeBase",
        "CC_Base_L_MidToe1",
    ],
    [
        "right",
        "CC_Base_R_Thigh",
        "CC_Base_R_Calf",
        "CC_Base_R_Foot",
        "CC_Base_R_Foot",
        "CC_Base_R_ToeBase",
        "CC_Base_R_MidToe1",
    ],
    [
        "left",
        "LeftUpLeg",
        "LeftLeg",
        "LeftFoot",
        "LeftFoot",
        "LeftToeBase",
        "LeftToeBase_End",
    ],
    [
        "right",
        "RightUpLeg",
        "RightLeg",
        "RightFoot",
        "RightFoot",
        "RightToeBase",
        "RightToeBase_End",
    ],
    [
        "left",
        "lfemur",
        "ltibia",
        "lfoot",
        "lfoot",
        "ltoes",
        "ltoes_End",
    ],
    [
        "right",
        "rfemur",
        "rtibia",
        "rfoot",
        "rfoot",
        "rtoes",
        "rtoes_End",
    ],
    [
        "left",
        "left_hip",
        "left_knee",
        "left_ankle",
        "left_heel",
        "",
        "left_toe",
    ],
    [
        "right",
        "right_hip",
        "right_knee",
        "right_ankle",
        "right_heel",
        "",
        "right_toe",
    ],
];

/// The feet of a skeleton recognised by its joint names (CMU iClone and cgspeed BVH, CMU ASF,
/// DeepMimic); empty for other skeletons (set them with [`Motion::with_feet`]).
pub fn detect_feet(skeleton: &Skeleton) -> Vec<Foot> {
    KNOWN_FEET
        .iter()
        .filter_map(|n| {
            let ix = |s: &str| skeleton.index(s);
            let foot = Foot {
                name: n[0].to_string(),
                hip: ix(n[1])?,
                knee: ix(n[2])?,
                ankle: ix(n[3])?,
                heel: ix(n[4])?,
                ball: if n[5].is_empty() {
                    None
                } else {
                    Some(ix(n[5])?)
                },
                toe: ix(n[6])?,
            };
            foot.validate(skeleton).ok().map(|_| foot)
        })
        .collect()
}

/// Thresholds of contact detection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactOptions {
    /// How far above its planted height a marker may be and still touch, m (default 0.03).
    pub height_tol: f64,
    /// The fastest a touching marker may move, m/s (default 0.3).
    pub speed_tol: f64,
}

impl Default for ContactOptions {
    fn default() -> Self {
        ContactOptions {
            height_tol: 0.03,
            speed_tol: 0.3,
        }
    }
}

impl ContactOptions {
    fn validate(&self) -> Result<(), MocapError> {
        for (name, v) in [
            ("height_tol", self.height_tol),
            ("speed_tol", self.speed_tol),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(MocapError::argument(
                    name,
                    format!("must be a positive number, got {v}"),
                ));
            }
        }
        Ok(())
    }
}

/// Contact states of every foot in every frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Contacts {
    /// The floor's height at its origin (m); see [`Floor`].
    pub floor_height: f64,
    pub floor: Floor,
    pub feet: Vec<Foot>,
    /// Planted height above the floor of each foot's markers (heel, ball, toe; ball 0 if absent).
    pub planted_height: Vec<[f64; 3]>,
    /// `frames × feet` states, frame by frame.
    pub states: Vec<ContactState>,
    /// `frames × feet`: which of heel, ball, toe touch.
    pub touching: Vec<[bool; 3]>,
}

impl Contacts {
    pub fn num_feet(&self) -> usize {
        self.feet.len()
    }

    /// State of foot `f` in frame `k`.
    pub fn state(&self, k: usize, f: usize) -> ContactState {
        self.states[k * self.feet.len() + f]
    }
}

/// The markers of a foot as (role 0..3, joint) pairs: 0 heel, 1 ball, 2 toe.
pub(crate) fn roles(foot: &Foot) -> impl Iterator<Item = (usize, usize)> + '_ {
    [(0, Some(foot.heel)), (1, foot.ball), (2, Some(foot.toe))]
        .into_iter()
        .filter_map(|(r, j)| j.map(|j| (r, j)))
}

/// Speed of joint `j` in frame `k` from central differences of global positions.
pub(crate) fn marker_speed(
    pos: &[Vector3<f64>],
    nj: usize,
    nf: usize,
    dt: f64,
    k: usize,
    j: usize,
) -> f64 {
    if nf < 2 {
        return 0.0;
    }
    let a = k.saturating_sub(1);
    let b = (k + 1).min(nf - 1);
    (pos[b * nj + j] - pos[a * nj + j]).norm() / (dt * (b - a) as f64)
}

fn percentile(mut v: Vec<f64>, p: f64) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    Some(v[((v.len() - 1) as f64 * p).round() as usize])
}

pub(crate) fn state_of(touch: [bool; 3], has_ball: bool) -> ContactState {
    match (touch[0], touch[1], touch[2]) {
        (true, true, _) | (true, _, true) => ContactState::Face,
        (true, false, false) => ContactState::Edge,
        (false, true, true) => ContactState::Edge,
        (false, false, true) if !has_ball => ContactState::Edge,
        (false, true, false) | (false, false, true) => ContactState::Point,
        (false, false, false) => ContactState::None,
    }
}

/// The floor under a clip: a plane `z = height + slope · ((x, y) − origin)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Floor {
    pub height: f64,
    pub slope: [f64; 2],
    pub origin: [f64; 2],
}

impl Floor {
    pub fn height_at(&self, p: &Vector3<f64>) -> f64 {
        self.height
            + self.slope[0] * (p.x - self.origin[0])
            + self.slope[1] * (p.y - self.origin[1])
    }
}

/// Least-squares plane through `pts`, its slope shrunk toward level unless the points span more
/// than about half a metre (a standing clip's feet do not determine a slope).
fn fit_plane(pts: &[Vector3<f64>]) -> Floor {
    let n = pts.len() as f64;
    let c = pts.iter().sum::<Vector3<f64>>() / n;
    let (mut sxx, mut sxy, mut syy, mut sxz, mut syz) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for p in pts {
        let d = p - c;
        sxx += d.x * d.x;
        sxy += d.x * d.y;
        syy += d.y * d.y;
        sxz += d.x * d.z;
        syz += d.y * d.z;
    }
    let ridge = 0.25 * n;
    let m = nalgebra::Matrix2::new(sxx + ridge, sxy, sxy, syy + ridge);
    let g = m.try_inverse().map_or(nalgebra::Vector2::zeros(), |inv| {
        inv * nalgebra::Vector2::new(sxz, syz)
    });
    Floor {
        height: c.z,
        slope: [g.x, g.y],
        origin: [c.x, c.y],
    }
}

/// The floor of a clip (module docs, step 1): a plane fitted to the lowest slow marker of each
/// foot in each frame, refitted twice without the points more than `height_tol` above it, then
/// lowered to the lowest height any foot marker reaches.
fn estimate_floor(
    feet: &[Foot],
    pos: &[Vector3<f64>],
    nj: usize,
    nf: usize,
    dt: f64,
    o: &ContactOptions,
) -> Floor {
    let mut pts = Vec::new();
    for k in 0..nf {
        for foot in feet {
            let low = foot
                .markers()
                .filter(|&j| marker_speed(pos, nj, nf, dt, k, j) < o.speed_tol)
                .map(|j| pos[k * nj + j])
                .min_by(|a, b| a.z.total_cmp(&b.z));
            pts.extend(low);
        }
    }
    let all = || {
        feet.iter()
            .flat_map(|f| f.markers().collect::<Vec<_>>())
            .flat_map(|j| (0..nf).map(move |k| pos[k * nj + j]))
    };
    if pts.len() < 3 {
        pts = all().collect();
    }
    let mut floor = fit_plane(&pts);
    for _ in 0..2 {
        let lowest = pts
            .iter()
            .map(|p| p.z - floor.height_at(p))
            .fold(f64::INFINITY, f64::min);
        let kept: Vec<Vector3<f64>> = pts
            .iter()
            .copied()
            .filter(|p| p.z - floor.height_at(p) < lowest + o.height_tol)
            .collect();
        if kept.len() >= 3 {
            floor = fit_plane(&kept);
        }
    }
    floor.height += all()
        .map(|p| p.z - floor.height_at(&p))
        .fold(f64::INFINITY, f64::min);
    floor
}

/// Floor and contact states of `motion`'s feet.
pub fn detect(motion: &Motion, options: &ContactOptions) -> Result<Contacts, MocapError> {
    options.validate()?;
    let feet = motion.feet().to_vec();
    if feet.is_empty() {
        return Err(MocapError::argument(
            "motion",
            format!(
                "{:?} has no known feet; give them with Motion::with_feet",
                motion.name()
            ),
        ));
    }
    let (nf, nj, dt) = (
        motion.num_frames(),
        motion.num_joints(),
        motion.frame_time(),
    );
    let pos = motion.frame_positions();
    let floor = estimate_floor(&feet, &pos, nj, nf, dt, options);
    let above = |k: usize, j: usize| pos[k * nj + j].z - floor.height_at(&pos[k * nj + j]);
    let mut planted = vec![[0.0; 3]; feet.len()];
    for (f, foot) in feet.iter().enumerate() {
        for (r, j) in roles(foot) {
            let slow: Vec<f64> = (0..nf)
                .filter(|&k| marker_speed(&pos, nj, nf, dt, k, j) < options.speed_tol)
                .map(|k| above(k, j))
                .collect();
            // a marker that is never slow never touches: planted height = its lowest height
            planted[f][r] = percentile(slow, 0.05)
                .unwrap_or_else(|| (0..nf).map(|k| above(k, j)).fold(f64::INFINITY, f64::min));
        }
    }
    let mut states = Vec::with_capacity(nf * feet.len());
    let mut touching = Vec::with_capacity(nf * feet.len());
    for k in 0..nf {
        for (f, foot) in feet.iter().enumerate() {
            let mut t = [false; 3];
            for (r, j) in roles(foot) {
                let h = above(k, j) - planted[f][r];
                t[r] = h < options.height_tol
                    && marker_speed(&pos, nj, nf, dt, k, j) < options.speed_tol;
            }
            touching.push(t);
            states.push(state_of(t, foot.ball.is_some()));
        }
    }
    Ok(Contacts {
        floor_height: floor.height,
        floor,
        feet,
        planted_height: planted,
        states,
        touching,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn states_follow_the_touching_markers() {
        use ContactState::*;
        let cases = [
            ([true, true, true], true, Face),
            ([true, false, true], true, Face),
            ([true, false, false], true, Edge),
            ([false, true, true], true, Edge),
            ([false, false, true], true, Point),
            ([false, true, false], true, Point),
            ([false, false, true], false, Edge),
            ([false, false, false], true, None),
        ];
        for (t, ball, s) in cases {
            assert_eq!(state_of(t, ball), s, "{t:?} ball={ball}");
        }
    }
}
