//! [`Motion`]: a skeleton plus frames at a fixed frame time, sampled continuously.
//!
//! Frame `k` is at time `k · frame_time`, so a clip of `n` frames spans
//! `duration = (n − 1) · frame_time` (DeepMimic's convention; a BVH header's `Frames × Frame Time`
//! is one frame time longer). Between frames the root position is interpolated linearly and the
//! joint rotations by shortest-path slerp. Times outside `[0, duration]` are clamped.
//!
//! Derivatives are finite differences of the frames, central inside and one-sided at the ends:
//! the root's linear velocity/acceleration in the world frame, and each joint's angular
//! velocity/acceleration **in the joint's own (child) frame**, from quaternion differences
//! `ω_k = log(q_{k−1}⁻¹ q_{k+1}) / (2 dt)` — the convention of Pinocchio's and MuJoCo's ball and free
//! joints. For the root (joint 0) this is the body angular velocity of the pelvis.

use nalgebra::{UnitQuaternion, Vector3};

use super::contact::{detect_feet, Foot};
use super::error::MocapError;
use super::quat;
use super::skeleton::Skeleton;

/// One pose: the root position (world, m) and every joint's rotation in its parent's frame
/// (joint 0: the root's world orientation).
#[derive(Clone, Debug, PartialEq)]
pub struct Pose {
    pub root_position: Vector3<f64>,
    pub rotations: Vec<UnitQuaternion<f64>>,
}

impl Pose {
    pub fn identity(num_joints: usize) -> Self {
        Pose {
            root_position: Vector3::zeros(),
            rotations: vec![UnitQuaternion::identity(); num_joints],
        }
    }
}

/// Time derivatives at one instant; see the module docs for the frames.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseRates {
    pub root_linear: Vector3<f64>,
    pub angular: Vec<Vector3<f64>>,
}

impl PoseRates {
    pub fn zeros(num_joints: usize) -> Self {
        PoseRates {
            root_linear: Vector3::zeros(),
            angular: vec![Vector3::zeros(); num_joints],
        }
    }
}

#[derive(Clone, Debug)]
pub struct Motion {
    name: String,
    skeleton: Skeleton,
    frame_time: f64,
    root_positions: Vec<Vector3<f64>>,
    /// frames × joints, row-major by frame.
    rotations: Vec<UnitQuaternion<f64>>,
    root_velocities: Vec<Vector3<f64>>,
    root_accelerations: Vec<Vector3<f64>>,
    angular_velocities: Vec<Vector3<f64>>,
    angular_accelerations: Vec<Vector3<f64>>,
    feet: Vec<Foot>,
}

impl Motion {
    /// Builds a motion; `rotations` holds `frames × joints` local rotations, frame by frame.
    /// The feet used by contact detection are found from the joint names (see
    /// [`super::contact::detect_feet`]); override them with [`Motion::with_feet`].
    pub fn new(
        name: &str,
        skeleton: Skeleton,
        frame_time: f64,
        root_positions: Vec<Vector3<f64>>,
        rotations: Vec<UnitQuaternion<f64>>,
    ) -> Result<Self, MocapError> {
        if !(frame_time.is_finite() && frame_time > 0.0) {
            return Err(MocapError::new(
                name,
                None,
                format!("frame time must be a positive number of seconds, got {frame_time}"),
            ));
        }
        let nj = skeleton.len();
        let nf = root_positions.len();
        if nj == 0 || nf == 0 {
            return Err(MocapError::new(
                name,
                None,
                format!("a motion needs at least one joint and one frame, got {nj} joints and {nf} frames"),
            ));
        }
        if rotations.len() != nf * nj {
            return Err(MocapError::new(
                name,
                None,
                format!(
                    "{} rotations for {nf} frames of {nj} joints (expected {})",
                    rotations.len(),
                    nf * nj
                ),
            ));
        }
        if let Some(k) = root_positions
            .iter()
            .position(|p| !p.iter().all(|v| v.is_finite()))
        {
            return Err(MocapError::new(
                name,
                None,
                format!("frame {k}: root position is not finite"),
            ));
        }
        if let Some(i) = rotations
            .iter()
            .position(|q| !q.coords.iter().all(|v| v.is_finite()))
        {
            return Err(MocapError::new(
                name,
                None,
                format!(
                    "frame {}, joint {:?}: rotation is not finite",
                    i / nj,
                    skeleton.joints[i % nj].name
                ),
            ));
        }
        let feet = detect_feet(&skeleton);
        let mut m = Motion {
            name: name.to_string(),
            skeleton,
            frame_time,
            root_positions,
            rotations,
            root_velocities: Vec::new(),
            root_accelerations: Vec::new(),
            angular_velocities: Vec::new(),
            angular_accelerations: Vec::new(),
            feet,
        };
        m.compute_derivatives();
        Ok(m)
    }

    /// Replaces the feet that contact detection and foot correction use.
    pub fn with_feet(mut self, feet: Vec<Foot>) -> Result<Self, MocapError> {
        for f in &feet {
            f.validate(&self.skeleton)?;
        }
        self.feet = feet;
        Ok(self)
    }

    fn compute_derivatives(&mut self) {
        let (nf, nj, dt) = (self.num_frames(), self.num_joints(), self.frame_time);
        let neighbours = |k: usize| -> (usize, usize) {
            if nf == 1 {
                (0, 0)
            } else {
                (k.saturating_sub(1), (k + 1).min(nf - 1))
            }
        };
        self.root_velocities = (0..nf)
            .map(|k| {
                let (a, b) = neighbours(k);
                if a == b {
                    Vector3::zeros()
                } else {
                    (self.root_positions[b] - self.root_positions[a]) / (dt * (b - a) as f64)
                }
            })
            .collect();
        self.angular_velocities = vec![Vector3::zeros(); nf * nj];
        for k in 0..nf {
            let (a, b) = neighbours(k);
            if a == b {
                continue;
            }
            for j in 0..nj {
                let qa = self.rotations[a * nj + j];
                let qb = self.rotations[b * nj + j];
                self.angular_velocities[k * nj + j] =
                    quat::log(&(qa.inverse() * qb)) / (dt * (b - a) as f64);
            }
        }
        let rate = |v: &[Vector3<f64>], stride: usize, k: usize, j: usize| {
            let (a, b) = neighbours(k);
            if a == b {
                Vector3::zeros()
            } else {
                (v[b * stride + j] - v[a * stride + j]) / (dt * (b - a) as f64)
            }
        };
        self.root_accelerations = (0..nf)
            .map(|k| rate(&self.root_velocities, 1, k, 0))
            .collect();
        self.angular_accelerations = (0..nf * nj)
            .map(|i| rate(&self.angular_velocities, nj, i / nj, i % nj))
            .collect();
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }

    pub fn feet(&self) -> &[Foot] {
        &self.feet
    }

    pub fn frame_time(&self) -> f64 {
        self.frame_time
    }

    pub fn num_frames(&self) -> usize {
        self.root_positions.len()
    }

    pub fn num_joints(&self) -> usize {
        self.skeleton.len()
    }

    pub fn duration(&self) -> f64 {
        (self.num_frames() - 1) as f64 * self.frame_time
    }

    pub fn root_positions(&self) -> &[Vector3<f64>] {
        &self.root_positions
    }

    /// All local rotations, `frames × joints`, frame by frame.
    pub fn rotations(&self) -> &[UnitQuaternion<f64>] {
        &self.rotations
    }

    /// The local rotations of frame `k`.
    pub fn frame_rotations(&self, k: usize) -> &[UnitQuaternion<f64>] {
        let nj = self.num_joints();
        &self.rotations[k * nj..(k + 1) * nj]
    }

    pub fn root_velocities(&self) -> &[Vector3<f64>] {
        &self.root_velocities
    }

    pub fn root_accelerations(&self) -> &[Vector3<f64>] {
        &self.root_accelerations
    }

    /// Angular velocities, `frames × joints`, each in its joint's own frame.
    pub fn angular_velocities(&self) -> &[Vector3<f64>] {
        &self.angular_velocities
    }

    pub fn angular_accelerations(&self) -> &[Vector3<f64>] {
        &self.angular_accelerations
    }

    pub(crate) fn rotations_mut(&mut self) -> &mut [UnitQuaternion<f64>] {
        &mut self.rotations
    }

    pub(crate) fn root_positions_mut(&mut self) -> &mut [Vector3<f64>] {
        &mut self.root_positions
    }

    /// Recomputes the derivatives after an in-place edit of the frames.
    pub(crate) fn refresh(&mut self) {
        self.compute_derivatives();
    }

    /// The frame pair and blend weight of time `t` (clamped to the clip).
    fn locate(&self, t: f64) -> Result<(usize, usize, f64), MocapError> {
        if !t.is_finite() {
            return Err(MocapError::argument(
                "t",
                format!("time must be finite, got {t}"),
            ));
        }
        let n = self.num_frames();
        if n == 1 {
            return Ok((0, 0, 0.0));
        }
        let u = (t / self.frame_time).clamp(0.0, (n - 1) as f64);
        let k = (u.floor() as usize).min(n - 2);
        Ok((k, k + 1, u - k as f64))
    }

    /// The pose at time `t`, written into `out` (sized by [`Pose::identity`]).
    pub fn sample_into(&self, t: f64, out: &mut Pose) -> Result<(), MocapError> {
        self.check_len("pose", out.rotations.len())?;
        let (a, b, alpha) = self.locate(t)?;
        let nj = self.num_joints();
        out.root_position = self.root_positions[a].lerp(&self.root_positions[b], alpha);
        for j in 0..nj {
            out.rotations[j] = quat::slerp(
                &self.rotations[a * nj + j],
                &self.rotations[b * nj + j],
                alpha,
            );
        }
        Ok(())
    }

    pub fn sample(&self, t: f64) -> Result<Pose, MocapError> {
        let mut p = Pose::identity(self.num_joints());
        self.sample_into(t, &mut p)?;
        Ok(p)
    }

    /// Velocities (`second = false`) or accelerations (`second = true`) at `t`, interpolated
    /// linearly between the frames' finite differences.
    pub fn rates_into(&self, t: f64, second: bool, out: &mut PoseRates) -> Result<(), MocapError> {
        self.check_len("rates", out.angular.len())?;
        let (a, b, alpha) = self.locate(t)?;
        let nj = self.num_joints();
        let (lin, ang) = if second {
            (&self.root_accelerations, &self.angular_accelerations)
        } else {
            (&self.root_velocities, &self.angular_velocities)
        };
        out.root_linear = lin[a].lerp(&lin[b], alpha);
        for j in 0..nj {
            out.angular[j] = ang[a * nj + j].lerp(&ang[b * nj + j], alpha);
        }
        Ok(())
    }

    pub fn velocities(&self, t: f64) -> Result<PoseRates, MocapError> {
        let mut r = PoseRates::zeros(self.num_joints());
        self.rates_into(t, false, &mut r)?;
        Ok(r)
    }

    pub fn accelerations(&self, t: f64) -> Result<PoseRates, MocapError> {
        let mut r = PoseRates::zeros(self.num_joints());
        self.rates_into(t, true, &mut r)?;
        Ok(r)
    }

    fn check_len(&self, what: &str, len: usize) -> Result<(), MocapError> {
        if len != self.num_joints() {
            return Err(MocapError::argument(
                what,
                format!(
                    "buffer has {len} joints, the skeleton has {}",
                    self.num_joints()
                ),
            ));
        }
        Ok(())
    }

    /// Forward kinematics of the skeleton: global joint positions and orientations of `pose`.
    pub fn forward_kinematics(
        &self,
        pose: &Pose,
        positions: &mut [Vector3<f64>],
        orientations: &mut [UnitQuaternion<f64>],
    ) -> Result<(), MocapError> {
        self.check_len("pose", pose.rotations.len())?;
        self.check_len("positions", positions.len())?;
        self.check_len("orientations", orientations.len())?;
        forward_kinematics(
            &self.skeleton,
            &pose.root_position,
            &pose.rotations,
            positions,
            orientations,
        );
        Ok(())
    }

    /// Global joint positions at time `t`.
    pub fn positions(&self, t: f64) -> Result<Vec<Vector3<f64>>, MocapError> {
        let pose = self.sample(t)?;
        let nj = self.num_joints();
        let mut p = vec![Vector3::zeros(); nj];
        let mut r = vec![UnitQuaternion::identity(); nj];
        self.forward_kinematics(&pose, &mut p, &mut r)?;
        Ok(p)
    }

    /// Global joint positions of every frame, `frames × joints`.
    pub fn frame_positions(&self) -> Vec<Vector3<f64>> {
        let nj = self.num_joints();
        let mut out = vec![Vector3::zeros(); self.num_frames() * nj];
        let mut r = vec![UnitQuaternion::identity(); nj];
        for k in 0..self.num_frames() {
            forward_kinematics(
                &self.skeleton,
                &self.root_positions[k],
                self.frame_rotations(k),
                &mut out[k * nj..(k + 1) * nj],
                &mut r,
            );
        }
        out
    }

    /// The frames from time `start` to `end` (seconds, rounded to the nearest frames), as a new
    /// motion whose time starts at 0.
    pub fn subclip(&self, start: f64, end: f64) -> Result<Motion, MocapError> {
        let d = self.duration();
        let tol = 1e-9 * d.max(1.0);
        if !(start.is_finite() && end.is_finite() && start >= -tol && end <= d + tol && start < end)
        {
            return Err(MocapError::argument(
                "subclip range",
                format!(
                    "need 0 <= start < end <= duration = {d}, got start = {start}, end = {end}"
                ),
            ));
        }
        let a = (start / self.frame_time).round() as usize;
        let b = ((end / self.frame_time).round() as usize).min(self.num_frames() - 1);
        if b <= a {
            return Err(MocapError::argument(
                "subclip range",
                format!(
                    "[{start}, {end}] s covers less than one frame time ({} s)",
                    self.frame_time
                ),
            ));
        }
        let nj = self.num_joints();
        let m = Motion::new(
            &format!("{}[{start}:{end}]", self.name),
            self.skeleton.clone(),
            self.frame_time,
            self.root_positions[a..=b].to_vec(),
            self.rotations[a * nj..(b + 1) * nj].to_vec(),
        )?;
        Ok(Motion {
            feet: self.feet.clone(),
            ..m
        })
    }
}

/// Forward kinematics over a topologically ordered skeleton.
pub fn forward_kinematics(
    skeleton: &Skeleton,
    root_position: &Vector3<f64>,
    rotations: &[UnitQuaternion<f64>],
    positions: &mut [Vector3<f64>],
    orientations: &mut [UnitQuaternion<f64>],
) {
    for (j, joint) in skeleton.joints.iter().enumerate() {
        match joint.parent {
            None => {
                orientations[j] = rotations[j];
                positions[j] = root_position + joint.offset;
            }
            Some(p) => {
                orientations[j] = orientations[p] * rotations[j];
                positions[j] = positions[p] + orientations[p] * joint.offset;
            }
        }
    }
}
