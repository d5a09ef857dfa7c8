//! Whole-body inverse kinematics for the static walk's reference poses (dissertation §3.3, spec
//! §7.1 state a: "COM over the axis, root orientation kept, IK"), on env-core's own dynamics model.
//!
//! Tasks, all in the model's world frame (the walk uses the cylinder-axis frame): the 6D pose of
//! each foot's sole point, the COM (3D, or only its horizontal part) and the pelvis orientation, 18 rows
//! in all. The step is the damped least-squares solution with a posture term in the tasks' null
//! space: dq = z + Jᵀ(JJᵀ + λ²I)⁻¹(e − Jz), z = k (q_nom − q) on the joints, which is
//! J⁺e + (I − J⁺J)z as λ → 0. The damping follows the residual, λ² = μ‖e‖² (Yamashita-Fukushima),
//! so the iteration is Gauss-Newton near a solution and converges quadratically. The posture term is
//! dropped once the residual is below `polish_below`, so its second-order drift does not hold the
//! tasks above the tolerance. Joint limits: a joint whose step would leave its range is moved
//! exactly to its bound and locked there (its column's motion moved to the right-hand side), and the
//! other joints' step recomputed, then every joint is clamped (an active-set bounded least squares). No allocation after construction: the task system has a fixed size and is
//! solved by a stack Cholesky factorization.

use env_core::dynamics::Data;
use env_core::dynamics::{center_of_mass, com_jacobian, forward_kinematics, jacobian, link_pose};
use env_core::model::humanoid::FEET_LINKS;
use env_core::model::spatial::Se3;
use env_core::model::{Robot, BASE_NQ, BASE_NV};
use nalgebra::{DMatrix, Matrix3, Rotation3, SMatrix, SVector, Vector3};
use std::fmt;

/// Task rows: left sole (3 position, 3 orientation), right sole, COM, pelvis orientation.
pub const TASK_ROWS: usize = 18;
const COM_ROW: usize = 12;
const PELVIS_ROW: usize = 15;
/// Passes of the active set per iteration: each can lock more joints.
const LIMIT_PASSES: usize = 4;
/// Largest step of any coordinate (rad or m) per iteration: a trust region that keeps the
/// linearization meaningful far from the solution.
const MAX_STEP: f64 = 0.3;

#[derive(Clone, Debug, PartialEq)]
pub enum IkError {
    /// A target or an argument contains NaN or infinity.
    NonFinite { name: &'static str },
    /// An argument is out of its allowed range.
    InvalidValue { name: &'static str, reason: String },
    /// The tasks were not reached: the largest task error (m or rad) after `iterations`.
    Unreachable { residual: f64, iterations: usize },
}

impl fmt::Display for IkError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            IkError::NonFinite { name } => {
                write!(f, "{name} must contain only finite numbers (no NaN or inf)")
            }
            IkError::InvalidValue { name, reason } => write!(f, "invalid {name}: {reason}"),
            IkError::Unreachable {
                residual,
                iterations,
            } => write!(
                f,
                "IK targets unreachable: residual {residual:.3e} (m or rad) after {iterations} iterations"
            ),
        }
    }
}

impl std::error::Error for IkError {}

/// What the IK should reach, in the model's world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkTargets {
    /// World poses of the left and right sole points (the sole plane under the ankle).
    pub feet: [Se3; 2],
    /// The whole-body COM; its z is ignored unless `com_height` is set.
    pub com: Vector3<f64>,
    pub com_height: bool,
    /// The pelvis (base) orientation.
    pub pelvis: Matrix3<f64>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkSettings {
    pub max_iterations: usize,
    /// Largest task error accepted (m or rad).
    pub tolerance: f64,
    /// Posture gain k per iteration, in (0, 1].
    pub posture_gain: f64,
    /// μ of the damping λ² = μ‖e‖².
    pub damping: f64,
    /// Residual below which the posture term is dropped.
    pub polish_below: f64,
}

impl Default for IkSettings {
    fn default() -> Self {
        IkSettings {
            max_iterations: 100,
            tolerance: 1e-10,
            posture_gain: 0.2,
            damping: 1e-3,
            polish_below: 1e-5,
        }
    }
}

/// The outcome of a successful solve; the pose is in [`WholeBodyIk::q`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkReport {
    pub iterations: usize,
    pub residual: f64,
}

#[derive(Clone, Debug)]
pub struct WholeBodyIk {
    robot: Robot,
    data: Data,
    settings: IkSettings,
    feet: [usize; 2],
    /// The sole-plane point under the ankle, in each foot link's frame: where env-core's standing
    /// pose (envs/cylinder_balance/pose.rs) puts a flat sole's contact with the cylinder's top.
    sole_point: [Vector3<f64>; 2],
    pelvis: usize,
    nominal: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    q: Vec<f64>,
    q_next: Vec<f64>,
    j: DMatrix<f64>,
    dq: Vec<f64>,
    z: Vec<f64>,
    locked: Vec<bool>,
    /// The step of each locked joint: to its bound.
    fixed: Vec<f64>,
}

/// log of a rotation as a rotation vector (rad). θ = atan2(|w|, (tr R − 1)/2) from the skew part
/// w stays accurate near θ = 0, where acos of a trace rounded above 1 would give NaN.
pub(super) fn rotation_log(r: &Matrix3<f64>) -> Vector3<f64> {
    let w = 0.5
        * Vector3::new(
            r[(2, 1)] - r[(1, 2)],
            r[(0, 2)] - r[(2, 0)],
            r[(1, 0)] - r[(0, 1)],
        );
    let (s, c) = (w.norm(), 0.5 * (r.trace() - 1.0));
    if c < 0.0 {
        // Beyond π/2 the skew part loses the axis' accuracy; the axis-angle extraction does not.
        return Rotation3::from_matrix_unchecked(*r).scaled_axis();
    }
    if s < 1e-300 {
        return Vector3::zeros();
    }
    w * (s.atan2(c) / s)
}

impl WholeBodyIk {
    /// An IK for the humanoid `robot` (feet [`FEET_LINKS`], base link "pelvis"), regularized toward
    /// the joint positions of the configuration `nominal`.
    pub fn new(robot: &Robot, nominal: &[f64], settings: IkSettings) -> Result<Self, IkError> {
        if nominal.len() != robot.nq {
            return Err(IkError::InvalidValue {
                name: "nominal",
                reason: format!("must have nq = {} entries, got {}", robot.nq, nominal.len()),
            });
        }
        if nominal.iter().any(|v| !v.is_finite()) {
            return Err(IkError::NonFinite { name: "nominal" });
        }
        let s = &settings;
        if s.max_iterations == 0 {
            return Err(IkError::InvalidValue {
                name: "max_iterations",
                reason: "must be >= 1".into(),
            });
        }
        for (name, v) in [
            ("tolerance", s.tolerance),
            ("damping", s.damping),
            ("polish_below", s.polish_below),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(IkError::InvalidValue {
                    name,
                    reason: format!("must be a finite number > 0, got {v}"),
                });
            }
        }
        if !(s.posture_gain > 0.0 && s.posture_gain <= 1.0) {
            return Err(IkError::InvalidValue {
                name: "posture_gain",
                reason: format!("must be in (0, 1], got {}", s.posture_gain),
            });
        }
        let link = |name: &str| {
            robot.link_index(name).map_err(|e| IkError::InvalidValue {
                name: "robot",
                reason: e.to_string(),
            })
        };
        let feet = [link(FEET_LINKS[0])?, link(FEET_LINKS[1])?];
        let pelvis = link("pelvis")?;
        let mut sole_point = [Vector3::zeros(); 2];
        for (c, &f) in sole_point.iter_mut().zip(&feet) {
            let sole = robot.sole(f).ok_or_else(|| IkError::InvalidValue {
                name: "robot",
                reason: format!("foot link {} has no sole box", robot.links[f].name),
            })?;
            *c = Vector3::new(0.0, 0.0, -sole.ankle_height);
        }
        let nj = robot.joints.len();
        let lower = robot.joints.iter().map(|j| j.limits.lower).collect();
        let upper = robot.joints.iter().map(|j| j.limits.upper).collect();
        let mut nominal = nominal.to_vec();
        robot.normalize(&mut nominal);
        Ok(WholeBodyIk {
            robot: robot.clone(),
            data: Data::new(robot),
            settings,
            feet,
            sole_point,
            pelvis,
            q: nominal.clone(),
            q_next: nominal.clone(),
            nominal,
            lower,
            upper,
            j: DMatrix::zeros(TASK_ROWS, robot.nv),
            dq: vec![0.0; robot.nv],
            z: vec![0.0; robot.nv],
            locked: vec![false; nj],
            fixed: vec![0.0; nj],
        })
    }

    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The last solution (or the last iterate of a failed solve).
    pub fn q(&self) -> &[f64] {
        &self.q
    }

    /// World pose of a foot's sole point (0 left, 1 right) at `q`: the foot link's orientation.
    pub fn sole_pose(&mut self, q: &[f64], foot: usize) -> Se3 {
        forward_kinematics(&self.robot, &mut self.data, q);
        let m = link_pose(&self.robot, &self.data, self.feet[foot]);
        Se3::new(m.rotation, m.act_point(&self.sole_point[foot]))
    }

    /// The COM at `q`.
    pub fn com(&mut self, q: &[f64]) -> Vector3<f64> {
        center_of_mass(&self.robot, &mut self.data, q)
    }

    /// Task errors e (target minus current; orientations as world rotation vectors) at `self.q`.
    fn errors(&mut self, t: &IkTargets) -> SVector<f64, TASK_ROWS> {
        let mut e = SVector::<f64, TASK_ROWS>::zeros();
        let q = std::mem::take(&mut self.q);
        for f in 0..2 {
            let m = self.sole_pose(&q, f);
            let dp = t.feet[f].translation - m.translation;
            let dr = rotation_log(&(t.feet[f].rotation * m.rotation.transpose()));
            e.fixed_rows_mut::<3>(6 * f).copy_from(&dp);
            e.fixed_rows_mut::<3>(6 * f + 3).copy_from(&dr);
        }
        let mut dc = t.com - center_of_mass(&self.robot, &mut self.data, &q);
        if !t.com_height {
            dc.z = 0.0;
        }
        e.fixed_rows_mut::<3>(COM_ROW).copy_from(&dc);
        let base = self.data.world_from_body[0].rotation;
        e.fixed_rows_mut::<3>(PELVIS_ROW)
            .copy_from(&rotation_log(&(t.pelvis * base.transpose())));
        self.q = q;
        e
    }

    /// The 18 x nv task Jacobian at `self.q` into `self.j`.
    fn task_jacobian(&mut self, com_height: bool) {
        let (robot, data, q) = (&self.robot, &mut self.data, &self.q);
        for f in 0..2 {
            let jf = jacobian(robot, data, q, self.feet[f], &self.sole_point[f]);
            self.j.rows_mut(6 * f, 6).copy_from(jf);
        }
        let jc = com_jacobian(robot, data, q);
        self.j.rows_mut(COM_ROW, 3).copy_from(jc);
        if !com_height {
            self.j.row_mut(COM_ROW + 2).fill(0.0);
        }
        let jp = jacobian(robot, data, q, self.pelvis, &Vector3::zeros());
        self.j.rows_mut(PELVIS_ROW, 3).copy_from(&jp.rows(3, 3));
    }

    /// dq = z + Jᵀ(JJᵀ + λ²I)⁻¹(e − Jz) over the free columns, the locked joints taking their
    /// fixed steps (the task motion they cause is taken off e).
    fn step(&mut self, e: &SVector<f64, TASK_ROWS>, lambda2: f64, com_height: bool) {
        let nv = self.robot.nv;
        let free = |c: usize, locked: &[bool]| c < BASE_NV || !locked[c - BASE_NV];
        let mut jjt = SMatrix::<f64, TASK_ROWS, TASK_ROWS>::zeros();
        let mut r = *e;
        for c in 0..nv {
            let col = self.j.column(c);
            if !free(c, &self.locked) {
                // Row by row: `col * x` on a dynamic column view would allocate.
                let x = self.fixed[c - BASE_NV];
                for a in 0..TASK_ROWS {
                    r[a] -= col[a] * x;
                }
                continue;
            }
            for a in 0..TASK_ROWS {
                r[a] -= col[a] * self.z[c];
                for b in 0..=a {
                    jjt[(a, b)] += col[a] * col[b];
                }
            }
        }
        for a in 0..TASK_ROWS {
            for b in 0..a {
                jjt[(b, a)] = jjt[(a, b)];
            }
            jjt[(a, a)] += lambda2;
        }
        if !com_height {
            // The COM height row is empty: keep the system regular.
            jjt[(COM_ROW + 2, COM_ROW + 2)] += 1.0;
        }
        let y = match jjt.cholesky() {
            Some(ch) => ch.solve(&r),
            // Only at an exact singularity with a zero residual weight; no step is then safe.
            None => SVector::zeros(),
        };
        for c in 0..nv {
            self.dq[c] = if free(c, &self.locked) {
                self.z[c] + self.j.column(c).dot(&y)
            } else {
                self.fixed[c - BASE_NV]
            };
        }
    }

    /// Solves from the configuration `q0` (a warm start); the solution is then in [`Self::q`].
    pub fn solve(&mut self, q0: &[f64], targets: &IkTargets) -> Result<IkReport, IkError> {
        if q0.len() != self.robot.nq {
            return Err(IkError::InvalidValue {
                name: "q0",
                reason: format!("must have nq = {} entries, got {}", self.robot.nq, q0.len()),
            });
        }
        if q0.iter().any(|v| !v.is_finite()) {
            return Err(IkError::NonFinite { name: "q0" });
        }
        let t = targets;
        let finite = t.feet.iter().all(|f| {
            f.translation.iter().all(|v| v.is_finite()) && f.rotation.iter().all(|v| v.is_finite())
        });
        if !finite {
            return Err(IkError::NonFinite { name: "feet" });
        }
        if t.com.iter().any(|v| !v.is_finite()) {
            return Err(IkError::NonFinite { name: "com" });
        }
        if t.pelvis.iter().any(|v| !v.is_finite()) {
            return Err(IkError::NonFinite { name: "pelvis" });
        }
        for (name, r) in [
            ("feet[0].rotation", &t.feet[0].rotation),
            ("feet[1].rotation", &t.feet[1].rotation),
            ("pelvis", &t.pelvis),
        ] {
            let dev = (r.transpose() * r - Matrix3::identity()).amax();
            if dev > 1e-9 || r.determinant() < 0.0 {
                return Err(IkError::InvalidValue {
                    name,
                    reason: format!("must be a rotation matrix (|RᵀR − I| = {dev:.1e})"),
                });
            }
        }
        self.q.copy_from_slice(q0);
        self.robot.normalize(&mut self.q);
        for (j, x) in self.q[BASE_NQ..].iter_mut().enumerate() {
            *x = x.clamp(self.lower[j], self.upper[j]);
        }
        let s = self.settings;
        let mut e = self.errors(t);
        let mut residual = e.amax();
        for it in 0..s.max_iterations {
            if residual <= s.tolerance {
                return Ok(IkReport {
                    iterations: it,
                    residual,
                });
            }
            self.task_jacobian(t.com_height);
            let posture = if residual > s.polish_below {
                s.posture_gain
            } else {
                0.0
            };
            for c in 0..self.robot.nv {
                self.z[c] = if c < BASE_NV {
                    0.0
                } else {
                    let k = BASE_NQ + c - BASE_NV;
                    posture * (self.nominal[k] - self.q[k])
                };
            }
            self.locked.fill(false);
            let lambda2 = s.damping * e.norm_squared();
            for _ in 0..LIMIT_PASSES {
                self.step(&e, lambda2, t.com_height);
                let mut newly = false;
                for (j, lock) in self.locked.iter_mut().enumerate() {
                    let (now, x) = (
                        self.q[BASE_NQ + j],
                        self.q[BASE_NQ + j] + self.dq[BASE_NV + j],
                    );
                    if !*lock && (x > self.upper[j] || x < self.lower[j]) {
                        *lock = true;
                        self.fixed[j] = x.clamp(self.lower[j], self.upper[j]) - now;
                        newly = true;
                    }
                }
                if !newly {
                    break;
                }
            }
            let big = self.dq.iter().fold(0.0, |m: f64, x| m.max(x.abs()));
            if big > MAX_STEP {
                self.dq.iter_mut().for_each(|x| *x *= MAX_STEP / big);
            }
            self.robot
                .integrate(&self.q, &self.dq, 1.0, &mut self.q_next);
            for (j, x) in self.q_next[BASE_NQ..].iter_mut().enumerate() {
                *x = x.clamp(self.lower[j], self.upper[j]);
            }
            std::mem::swap(&mut self.q, &mut self.q_next);
            e = self.errors(t);
            residual = e.amax();
            if !residual.is_finite() {
                return Err(IkError::Unreachable {
                    residual,
                    iterations: it + 1,
                });
            }
        }
        if residual <= s.tolerance {
            Ok(IkReport {
                iterations: s.max_iterations,
                residual,
            })
        } else {
            Err(IkError::Unreachable {
                residual,
                iterations: s.max_iterations,
            })
        }
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use env_core::model::humanoid::{humanoid, Feet};
    use env_core::rng::Rng;

    /// A standing pose with bent knees, away from the straight-knee singularity.
    pub(crate) fn crouch(robot: &Robot) -> Vec<f64> {
        let mut q = robot.neutral();
        q[2] = 0.9;
        for (j, joint) in robot.joints.iter().enumerate() {
            let x = match joint.name.as_str() {
                "l_hip_pitch" | "r_hip_pitch" => -0.4,
                "l_knee_pitch" | "r_knee_pitch" => 0.8,
                "l_ankle_pitch" | "r_ankle_pitch" => -0.4,
                _ => 0.0,
            };
            q[BASE_NQ + j] = x;
        }
        q
    }

    fn targets_of(ik: &mut WholeBodyIk, q: &[f64], com_height: bool) -> IkTargets {
        let feet = [ik.sole_pose(q, 0), ik.sole_pose(q, 1)];
        let com = ik.com(q);
        forward_kinematics(&ik.robot, &mut ik.data, q);
        IkTargets {
            feet,
            com,
            com_height,
            pelvis: ik.data.world_from_body[0].rotation,
        }
    }

    fn task_error(ik: &mut WholeBodyIk, q: &[f64], t: &IkTargets) -> (f64, f64) {
        let mut pos: f64 = 0.0;
        let mut ang: f64 = 0.0;
        for f in 0..2 {
            let m = ik.sole_pose(q, f);
            pos = pos.max((m.translation - t.feet[f].translation).amax());
            ang = ang.max(rotation_log(&(m.rotation.transpose() * t.feet[f].rotation)).amax());
        }
        let mut dc = ik.com(q) - t.com;
        if !t.com_height {
            dc.z = 0.0;
        }
        pos = pos.max(dc.amax());
        forward_kinematics(&ik.robot, &mut ik.data, q);
        let base = ik.data.world_from_body[0].rotation;
        ang = ang.max(rotation_log(&(base.transpose() * t.pelvis)).amax());
        (pos, ang)
    }

    /// A random pose: the crouch with every joint moved up to ±0.3 rad within its limits, the base
    /// shifted and turned.
    fn random_pose(robot: &Robot, rng: &mut Rng) -> Vec<f64> {
        let mut q = crouch(robot);
        for k in 0..3 {
            q[k] += 0.1 * (2.0 * rng.uniform() - 1.0);
        }
        let axis = Vector3::new(rng.uniform(), rng.uniform(), rng.uniform()) - Vector3::repeat(0.5);
        let r = nalgebra::UnitQuaternion::from_scaled_axis(axis * 0.4);
        q[3..7].copy_from_slice(&[r.i, r.j, r.k, r.w]);
        for (j, joint) in robot.joints.iter().enumerate() {
            let x = q[BASE_NQ + j] + 0.3 * (2.0 * rng.uniform() - 1.0);
            q[BASE_NQ + j] = x.clamp(joint.limits.lower, joint.limits.upper);
        }
        q
    }

    #[test]
    fn fk_targets_of_random_poses_are_reached_within_limits() {
        let robot = humanoid(Feet::Flat);
        let nominal = crouch(&robot);
        let mut ik = WholeBodyIk::new(&robot, &nominal, IkSettings::default()).unwrap();
        let mut rng = Rng::new(7);
        let mut worst_iterations = 0;
        for trial in 0..20 {
            let com_height = trial % 2 == 0;
            let goal = random_pose(&robot, &mut rng);
            let t = targets_of(&mut ik, &goal, com_height);
            let report = ik
                .solve(&nominal, &t)
                .unwrap_or_else(|e| panic!("trial {trial}: {e}"));
            worst_iterations = worst_iterations.max(report.iterations);
            let q = ik.q().to_vec();
            // Independent check: FK of the solution, env-core's center_of_mass.
            let (pos, ang) = task_error(&mut ik, &q, &t);
            assert!(
                pos <= 1e-9 && ang <= 1e-9,
                "trial {trial}: {pos:e} m, {ang:e} rad"
            );
            for (j, joint) in robot.joints.iter().enumerate() {
                let x = q[BASE_NQ + j];
                assert!(
                    x >= joint.limits.lower && x <= joint.limits.upper,
                    "{} = {x}",
                    joint.name
                );
            }
        }
        assert!(worst_iterations <= 10, "{worst_iterations} iterations");
    }

    #[test]
    fn a_posture_beyond_the_limits_stops_at_them_and_the_tasks_are_still_reached() {
        let robot = humanoid(Feet::Flat);
        let start = crouch(&robot);
        // The posture pulls the waist and both hip rolls past their upper limits.
        let pulled = ["waist_roll", "l_hip_roll", "r_hip_roll"];
        let mut nominal = start.clone();
        for (j, joint) in robot.joints.iter().enumerate() {
            if pulled.contains(&joint.name.as_str()) {
                nominal[BASE_NQ + j] = joint.limits.upper + 0.5;
            }
        }
        // Full posture gain, so the pull reaches the bounds within one solve.
        let settings = IkSettings {
            posture_gain: 1.0,
            ..IkSettings::default()
        };
        let mut ik = WholeBodyIk::new(&robot, &nominal, settings).unwrap();
        let mut rng = Rng::new(11);
        let goal = random_pose(&robot, &mut rng);
        let t = targets_of(&mut ik, &goal, false);
        ik.solve(&start, &t).unwrap();
        let q = ik.q().to_vec();
        let (pos, ang) = task_error(&mut ik, &q, &t);
        assert!(pos <= 1e-9 && ang <= 1e-9, "{pos:e} m, {ang:e} rad");
        let mut at_limit = 0;
        for (j, joint) in robot.joints.iter().enumerate() {
            let x = q[BASE_NQ + j];
            assert!(
                x >= joint.limits.lower && x <= joint.limits.upper,
                "{}",
                joint.name
            );
            if pulled.contains(&joint.name.as_str()) && joint.limits.upper - x < 1e-12 {
                at_limit += 1;
            }
        }
        // The active set held at least one pulled joint on its bound.
        assert!(at_limit >= 1, "{at_limit}");
    }

    #[test]
    fn a_target_beyond_the_legs_reach_is_reported_by_its_residual() {
        let robot = humanoid(Feet::Flat);
        let nominal = crouch(&robot);
        let mut ik = WholeBodyIk::new(&robot, &nominal, IkSettings::default()).unwrap();
        let mut t = targets_of(&mut ik, &nominal, true);
        // Feet 2 m below a COM held in place: the legs are under 1 m long.
        for f in &mut t.feet {
            f.translation.z -= 2.0;
        }
        match ik.solve(&nominal, &t) {
            Err(IkError::Unreachable { residual, .. }) => assert!(residual > 0.5, "{residual}"),
            other => panic!("{other:?}"),
        }
        // Joint limits still hold on the failed iterate.
        for (j, joint) in robot.joints.iter().enumerate() {
            let x = ik.q()[BASE_NQ + j];
            assert!(x >= joint.limits.lower && x <= joint.limits.upper);
        }
    }

    #[test]
    fn bad_targets_name_the_parameter() {
        let robot = humanoid(Feet::Flat);
        let nominal = crouch(&robot);
        let mut ik = WholeBodyIk::new(&robot, &nominal, IkSettings::default()).unwrap();
        let good = targets_of(&mut ik, &nominal, false);
        let mut t = good;
        t.com.x = f64::NAN;
        assert!(ik
            .solve(&nominal, &t)
            .unwrap_err()
            .to_string()
            .starts_with("com "));
        let mut t = good;
        t.pelvis *= 2.0;
        let e = ik.solve(&nominal, &t).unwrap_err().to_string();
        assert!(e.starts_with("invalid pelvis:"), "{e}");
        let e = ik.solve(&nominal[1..], &good).unwrap_err().to_string();
        assert!(e.starts_with("invalid q0:"), "{e}");
        let bad = IkSettings {
            posture_gain: 0.0,
            ..IkSettings::default()
        };
        let e = WholeBodyIk::new(&robot, &nominal, bad)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("invalid posture_gain:"), "{e}");
    }
}
