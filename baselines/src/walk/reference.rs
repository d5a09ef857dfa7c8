//! The static walk's kinematic reference generator (dissertation §3.3, spec §7.1): per control tick
//! it advances the foot state machine (states a-e) on the sensors it is given, places both feet on
//! the cylinder, runs the frontal COM planner (3.1)-(3.5) for the lateral COM and COP, and solves the
//! whole-body IK for the reference joint pose.
//!
//! Frame: the IK's world, whose y axis is parallel to the cylinder axis through (0, 0,
//! `axis_height`), x forward, z up (env-core's cylinder envs put the axis at z = radius). A foot is
//! placed as in [`SwingPlan`]: by the polar angle β of its sole point from the top and its pitch β.
//!
//! One step with S the swing foot and P the support foot (S starts on top, P α behind it):
//! - a `Roll`: both feet turn with the cylinder, S from β = 0 to α and P from −α to 0, on the
//!   minimum-jerk profile φ(t) = α s(t / roll_time); φ keeps running into b, so a trigger within
//!   `roll_tol` of α leaves no jump in the feet;
//! - b `Shift`: the frontal planner moves the COM toward P's y (the COP follows);
//! - c-e: S follows its [`SwingPlan`] from β = φ to P's angle − α; when S has landed the planner
//!   moves the COM back between the feet, which loads S and ends e;
//! - then S and P swap, so the new S is on top and the new P α behind it.
//!
//! The swing plan is timed but waits for the machine: it does not run past the end of the segment
//! the machine is in, so a foot slower than planned holds at the top of its lift.
//!
//! A robot standing with its feet side by side on top ([`StaticWalkReference::side_by_side`])
//! first makes a half step: from b, with no roll, S lands α behind P, which stays on top.
//!
//! The COM is held over the axis (x = 0) and the pelvis upright; its height is left to the IK.

use super::ik::{rotation_log, IkError, IkReport, IkTargets, WholeBodyIk};
use super::{Foot, FootPhase, FrontalPlanner, StepMachine, StepSensors, StepThresholds, SwingPlan};
use crate::control::ControlError;
use env_core::dynamics::STANDARD_GRAVITY;
use env_core::model::spatial::Se3;
use nalgebra::{DVector, Matrix3, Rotation3, Vector2, Vector3, Vector4};
use std::fmt;

#[derive(Clone, Debug, PartialEq)]
pub enum WalkError {
    Control(ControlError),
    Ik(IkError),
}

impl fmt::Display for WalkError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WalkError::Control(e) => e.fmt(f),
            WalkError::Ik(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for WalkError {}

impl From<ControlError> for WalkError {
    fn from(e: ControlError) -> Self {
        WalkError::Control(e)
    }
}

impl From<IkError> for WalkError {
    fn from(e: IkError) -> Self {
        WalkError::Ik(e)
    }
}

/// The step parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WalkParams {
    /// Cylinder radius (m) and the height of its axis in the IK's world (m).
    pub radius: f64,
    pub axis_height: f64,
    /// Lateral distance of each foot from the walk's centre line y = 0 (m; left at +y).
    pub feet_y: f64,
    /// Polar angle (rad) of the sole point of a level foot resting on top: 0 when the contact is
    /// under the ankle (flat soles); the geta's teeth straddle the top ahead of the ankle, which
    /// puts the sole point behind it. A foot at β is this pose turned β about the axis.
    pub sole_angle: f64,
    /// Duration of the roll of state a (s).
    pub roll_time: f64,
    /// Horizon of each frontal plan (s), and its weight w of (3.5).
    pub shift_time: f64,
    /// Fraction of P's lateral offset the COM shifts to in b: below 1 keeps it inside P's sole
    /// with a margin toward the inner edge when the servos let the body sag outward.
    pub shift_ratio: f64,
    /// How far S's target rises off the cylinder over the shift (m, reached after `shift_time`):
    /// under position control the servos, not the force weights of (2.28), must unload S. 0 keeps
    /// it on the surface. The swing runs this much higher and lands this high: the loaded support
    /// leg sags by about as much, so a target on the surface drove S into the cylinder (the left
    /// foot took 450 N within 0.1 s of its touchdown while the COM was still over the right foot,
    /// and the robot tipped over P). After the landing S's target descends to the surface over
    /// `shift_time` as the COM returns, loading S gradually.
    pub unload_height: f64,
    pub frontal_weight: f64,
    /// Lift, swing and touchdown durations (s).
    pub swing_durations: [f64; 3],
    /// Control tick (s); the frontal planner must be discretized over it.
    pub dt: f64,
    /// The state machine's triggers; `alpha` is the roll per step and `lift_height` the clearance.
    pub thresholds: StepThresholds,
}

impl Default for WalkParams {
    fn default() -> Self {
        WalkParams {
            radius: 0.254,
            axis_height: 0.254,
            feet_y: 0.09,
            sole_angle: 0.0,
            roll_time: 0.6,
            shift_time: 0.6,
            shift_ratio: 1.0,
            unload_height: 0.0,
            frontal_weight: 0.1,
            swing_durations: [0.3, 0.5, 0.3],
            dt: 0.005,
            thresholds: StepThresholds::default(),
        }
    }
}

impl WalkParams {
    pub fn validate(&self) -> Result<(), ControlError> {
        self.thresholds.validate()?;
        for (name, v) in [
            ("radius", self.radius),
            ("feet_y", self.feet_y),
            ("roll_time", self.roll_time),
            ("shift_time", self.shift_time),
            ("shift_ratio", self.shift_ratio),
            ("frontal_weight", self.frontal_weight),
            ("lift_duration", self.swing_durations[0]),
            ("swing_duration", self.swing_durations[1]),
            ("touchdown_duration", self.swing_durations[2]),
            ("dt", self.dt),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ControlError::InvalidValue {
                    name,
                    reason: format!("must be a finite number > 0, got {v}"),
                });
            }
        }
        if !(self.unload_height.is_finite() && self.unload_height >= 0.0) {
            return Err(ControlError::InvalidValue {
                name: "unload_height",
                reason: format!(
                    "must be a finite height >= 0 (m), got {}",
                    self.unload_height
                ),
            });
        }
        if !self.sole_angle.is_finite() {
            return Err(ControlError::NonFinite { name: "sole_angle" });
        }
        if !self.axis_height.is_finite() {
            return Err(ControlError::NonFinite {
                name: "axis_height",
            });
        }
        if self.shift_time < self.dt {
            return Err(ControlError::InvalidValue {
                name: "shift_time",
                reason: format!(
                    "must be at least one tick dt = {}, got {}",
                    self.dt, self.shift_time
                ),
            });
        }
        Ok(())
    }
}

/// The reference of one tick.
#[derive(Clone, Debug, PartialEq)]
pub struct WalkReference {
    /// The reference configuration (robot layout), by IK.
    pub q: Vec<f64>,
    pub ik: IkReport,
    /// Desired COM (x, y from the planners; z the IK pose's) and COP (x, y) in the world.
    pub com: Vector3<f64>,
    pub cop: Vector2<f64>,
    /// Sole-point targets of the left and right foot.
    pub feet: [Se3; 2],
    pub phase: FootPhase,
    pub swing: Foot,
    /// Completed steps, the cylinder roll of the current step and in all (rad).
    pub steps: usize,
    pub step_roll: f64,
    pub roll: f64,
}

#[derive(Clone, Debug)]
pub struct StaticWalkReference {
    params: WalkParams,
    planner: FrontalPlanner,
    ik: WholeBodyIk,
    machine: StepMachine,
    /// Robot weight m g (N), for the ideal contact forces.
    weight: f64,
    /// Time since the step started (a), since the shift started (b) and since lift-off (c), s.
    step_time: f64,
    shift_elapsed: f64,
    swing_time: f64,
    swing: Option<SwingPlan>,
    /// φ at lift-off: the step's roll.
    lift_roll: f64,
    /// Time since S's swing plan landed (s), through the next step's a and b (S is then P): its
    /// target's descent from `unload_height` to the surface. None from lift-off to the landing.
    since_landing: Option<f64>,
    /// S's height at lift-off (m): where the shift's rise had got to.
    lift_start_height: f64,
    /// Roll of the completed steps (rad).
    rolled: f64,
    /// In the half step of a side-by-side start (P on top, no roll).
    half_step: bool,
    /// Added to the IK's COM target (x, y), not to the plan (closed-loop correction).
    com_offset: Vector2<f64>,
    /// Frontal model state [y, θ, ẏ, θ̇], the COM goal, the plan u* and its next frame.
    frontal: Vector4<f64>,
    goal: f64,
    plan: DVector<f64>,
    frame: usize,
    out: WalkReference,
    /// The IK's warm start (the last reference pose).
    warm: Vec<f64>,
}

/// s(τ) of the minimum-jerk profile, as in the swing.
fn min_jerk(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
}

impl StaticWalkReference {
    /// A walk starting in state a with `first_swing` on top, from the configuration `q0`, the IK
    /// (holding the robot and nominal pose) and the frontal planner (over `params.dt`).
    pub fn new(
        params: WalkParams,
        planner: FrontalPlanner,
        mut ik: WholeBodyIk,
        q0: &[f64],
        first_swing: Foot,
    ) -> Result<Self, WalkError> {
        params.validate()?;
        if (planner.dt - params.dt).abs() > 1e-12 * params.dt {
            return Err(ControlError::InvalidValue {
                name: "planner",
                reason: format!(
                    "must be discretized over dt = {} s, got {} s",
                    params.dt, planner.dt
                ),
            }
            .into());
        }
        let machine = StepMachine::new(params.thresholds, first_swing)?;
        let weight = ik.robot().total_mass() * STANDARD_GRAVITY;
        let q = ik.q().to_vec();
        let probe = ik.com(&q);
        let mut walk = StaticWalkReference {
            params,
            planner,
            ik,
            machine,
            weight,
            step_time: 0.0,
            shift_elapsed: 0.0,
            swing_time: 0.0,
            swing: None,
            lift_roll: 0.0,
            since_landing: None,
            lift_start_height: 0.0,
            rolled: 0.0,
            half_step: false,
            com_offset: Vector2::zeros(),
            frontal: Vector4::zeros(),
            goal: 0.0,
            plan: DVector::zeros(0),
            frame: 0,
            out: WalkReference {
                q,
                ik: IkReport {
                    iterations: 0,
                    residual: 0.0,
                },
                com: probe,
                cop: Vector2::zeros(),
                feet: [Se3::identity(); 2],
                phase: FootPhase::Roll,
                swing: first_swing,
                steps: 0,
                step_roll: 0.0,
                roll: 0.0,
            },
            warm: q0.to_vec(),
        };
        walk.solve(q0)?;
        Ok(walk)
    }

    /// A walk from the feet side by side on top of the cylinder (the balance envs' start): a half
    /// step from state b moves `first_swing` α behind the other foot, then the steps of [`Self::new`]
    /// follow with the other foot swinging first.
    pub fn side_by_side(
        params: WalkParams,
        planner: FrontalPlanner,
        ik: WholeBodyIk,
        q0: &[f64],
        first_swing: Foot,
    ) -> Result<Self, WalkError> {
        let mut walk = Self::new(params, planner, ik, q0, first_swing)?;
        walk.half_step = true;
        walk.machine.phase = FootPhase::Shift;
        walk.replan(walk.params.shift_ratio * walk.foot_y(walk.machine.support()))?;
        walk.solve(q0)?;
        Ok(walk)
    }

    pub fn params(&self) -> &WalkParams {
        &self.params
    }

    /// The last reference.
    pub fn reference(&self) -> &WalkReference {
        &self.out
    }

    /// Replaces the planner's frontal state [y, θ, ẏ, θ̇] by a measured one (closed-loop use);
    /// the next plan starts from it.
    pub fn set_frontal_state(&mut self, x: Vector4<f64>) -> Result<(), WalkError> {
        if x.iter().any(|v| !v.is_finite()) {
            return Err(ControlError::NonFinite { name: "x" }.into());
        }
        self.frontal = x;
        Ok(())
    }

    /// Moves the IK's COM target by `offset` (x, y; m) from the next tick on, leaving the plan and
    /// the reported reference COM alone: a controller's correction for what its servos give.
    pub fn set_com_offset(&mut self, offset: Vector2<f64>) -> Result<(), WalkError> {
        if offset.iter().any(|v| !v.is_finite()) {
            return Err(ControlError::NonFinite { name: "offset" }.into());
        }
        self.com_offset = offset;
        Ok(())
    }

    fn foot_y(&self, foot: Foot) -> f64 {
        match foot {
            Foot::Left => self.params.feet_y,
            Foot::Right => -self.params.feet_y,
        }
    }

    /// The sole-point pose at polar angle β and height h above the cylinder.
    fn foot_pose(&self, beta: f64, h: f64, y: f64) -> Se3 {
        let rho = self.params.radius + h;
        let (s, c) = (beta + self.params.sole_angle).sin_cos();
        Se3::new(
            Rotation3::from_axis_angle(&Vector3::y_axis(), beta).into_inner(),
            Vector3::new(rho * s, y, self.params.axis_height + rho * c),
        )
    }

    /// φ of the current step.
    fn step_roll(&self) -> f64 {
        if self.half_step {
            return 0.0;
        }
        match self.machine.phase {
            FootPhase::Roll | FootPhase::Shift => {
                self.params.thresholds.alpha * min_jerk(self.step_time / self.params.roll_time)
            }
            _ => self.lift_roll,
        }
    }

    /// P's polar angle: α behind S's φ, or on top in the half step.
    fn support_angle(&self) -> f64 {
        if self.half_step {
            0.0
        } else {
            self.step_roll() - self.params.thresholds.alpha
        }
    }

    /// The landed foot's height above the surface: `unload_height` at the landing, descending to 0
    /// over `shift_time` (0 when no landing is under way).
    fn landing_height(&self) -> f64 {
        self.since_landing.map_or(0.0, |t| {
            self.params.unload_height * (1.0 - min_jerk(t / self.params.shift_time))
        })
    }

    /// S's (β, h) and whether the swing plan has landed.
    fn swing_polar(&self) -> (f64, f64, bool) {
        match &self.swing {
            Some(plan) => {
                let (_, pose) = plan.at(self.swing_time);
                let beta = pose.position.x.atan2(pose.position.y);
                let landed = self.swing_time >= plan.duration();
                // The plan's clearance on top of a base that goes from the lift-off height to
                // the landing height `unload_height` over the swing.
                let h = if self.since_landing.is_some() {
                    self.landing_height()
                } else {
                    let h0 = self.lift_start_height;
                    let blend = min_jerk(self.swing_time / plan.duration());
                    let base = h0 + (self.params.unload_height - h0) * blend;
                    pose.position.norm() - plan.radius + base
                };
                (beta, h, landed)
            }
            None if self.machine.phase == FootPhase::Shift => {
                let ramp = min_jerk(self.shift_elapsed / self.params.shift_time);
                (self.step_roll(), self.params.unload_height * ramp, false)
            }
            None => (self.step_roll(), 0.0, false),
        }
    }

    fn replan(&mut self, goal: f64) -> Result<(), WalkError> {
        let n = (self.params.shift_time / self.params.dt).round() as usize;
        // The ramp starts at the reference COM, the last u.
        let y0 = self.out.com.y;
        let plan =
            self.planner
                .plan_from_com(&self.frontal, y0, goal, n, self.params.frontal_weight)?;
        self.plan = plan.com;
        self.frame = 0;
        self.goal = goal;
        Ok(())
    }

    /// Feet targets, the frontal frame and the IK, from the warm start `q0`.
    fn solve(&mut self, q0: &[f64]) -> Result<(), WalkError> {
        let (s_foot, p_foot) = (self.machine.swing, self.machine.support());
        let phi = self.step_roll();
        let (s_beta, s_h, _) = self.swing_polar();
        // P is the foot that landed last step, still descending in this step's a and b.
        let support_h = if self.swing.is_none() {
            self.landing_height()
        } else {
            0.0
        };
        let support = self.foot_pose(self.support_angle(), support_h, self.foot_y(p_foot));
        let swing = self.foot_pose(s_beta, s_h, self.foot_y(s_foot));
        let feet = match s_foot {
            Foot::Left => [swing, support],
            Foot::Right => [support, swing],
        };
        // (3.1): the COP is c x_k under the reference COM u_k.
        let u = self.plan.get(self.frame).copied().unwrap_or(self.goal);
        let cop_y = self.frontal[0];
        self.frontal = self.planner.step(&self.frontal, u);
        self.frame += 1;
        let targets = IkTargets {
            feet,
            com: Vector3::new(self.com_offset.x, u + self.com_offset.y, 0.0),
            com_height: false,
            pelvis: Matrix3::identity(),
        };
        let report = self.ik.solve(q0, &targets)?;
        self.out.q.copy_from_slice(self.ik.q());
        let com_z = self.ik.com(&self.out.q).z;
        self.out.ik = report;
        self.out.com = Vector3::new(0.0, u, com_z);
        self.out.cop = Vector2::new(0.0, cop_y);
        self.out.feet = feet;
        self.out.phase = self.machine.phase;
        self.out.swing = s_foot;
        self.out.steps = self.machine.steps;
        self.out.step_roll = phi;
        self.out.roll = self.rolled + phi;
        Ok(())
    }

    /// Advances one tick on the `sensors` and returns the new reference.
    pub fn tick(&mut self, sensors: &StepSensors) -> Result<&WalkReference, WalkError> {
        let (phase, steps) = (self.machine.phase, self.machine.steps);
        let lift_roll = self.step_roll();
        self.step_time += self.params.dt;
        if phase == FootPhase::Shift {
            self.shift_elapsed += self.params.dt;
        }
        if self.swing.is_some() {
            self.swing_time += self.params.dt;
        }
        if let Some(t) = &mut self.since_landing {
            *t += self.params.dt;
        }
        let new = self.machine.update(sensors, self.params.dt);
        // The swing plan waits for the machine: it does not run past the end of the segment the
        // machine is in (a foot that rises slower than planned holds at the top of the lift).
        let d = self.params.swing_durations;
        let segment_end = match new {
            FootPhase::Lift => d[0],
            FootPhase::Swing => d[0] + d[1],
            _ => f64::INFINITY,
        };
        self.swing_time = self.swing_time.min(segment_end);
        if self.machine.steps != steps {
            self.rolled += self.lift_roll;
            self.half_step = false;
            self.step_time = 0.0;
            self.swing = None;
        } else if new != phase {
            match new {
                FootPhase::Shift => {
                    self.shift_elapsed = 0.0;
                    self.replan(self.params.shift_ratio * self.foot_y(self.machine.support()))?
                }
                FootPhase::Lift => {
                    self.lift_roll = lift_roll;
                    self.since_landing = None;
                    self.lift_start_height = self.params.unload_height
                        * min_jerk(self.shift_elapsed / self.params.shift_time);
                    let support = self.support_angle();
                    let p = &self.params;
                    self.swing = Some(SwingPlan::new(
                        p.radius,
                        p.thresholds.lift_height,
                        lift_roll,
                        support,
                        p.thresholds.alpha,
                        p.swing_durations,
                    )?);
                    self.swing_time = 0.0;
                }
                _ => {}
            }
        }
        // Once S has landed in e, the COM returns between the feet, loading S (e's exit). Not
        // before e: a swing plan that ran out of time while the machine still waits for its
        // triggers (a foot that did not rise as planned) must not take the COM off P.
        // A step that the contacts ended first (S loaded before its plan landed) returns it too.
        let landed = self.machine.phase == FootPhase::TouchDown && self.swing_polar().2;
        if (landed || self.machine.steps != steps) && self.goal != 0.0 {
            self.replan(0.0)?;
        }
        if (landed || self.machine.steps != steps) && self.since_landing.is_none() {
            self.since_landing = Some(0.0);
        }
        self.warm.copy_from_slice(&self.out.q);
        let warm = std::mem::take(&mut self.warm);
        let solved = self.solve(&warm);
        self.warm = warm;
        solved?;
        Ok(&self.out)
    }

    /// The machine's sensors from measurements: the sole-point poses of the left and right foot
    /// (in the IK's world, the cylinder axis at (0, 0, `axis_height`)), the normal force on S (N)
    /// and the cylinder roll since the step started (rad). Pose errors are from state a's targets
    /// (S on top rotated +α, P on top); the swing's height and distance from those poses.
    pub fn sensors_from(&self, soles: &[Se3; 2], swing_force: f64, roll: f64) -> StepSensors {
        let alpha = self.params.thresholds.alpha;
        let (s_foot, p_foot) = (self.machine.swing, self.machine.support());
        let s_idx = if s_foot == Foot::Left { 0 } else { 1 };
        let (s_pose, p_pose) = (&soles[s_idx], &soles[1 - s_idx]);
        let pose_error = |m: &Se3, t: &Se3| {
            let dr = rotation_log(&(m.rotation.transpose() * t.rotation));
            (m.translation - t.translation).amax().max(dr.norm())
        };
        let s_target = self.foot_pose(alpha, 0.0, self.foot_y(s_foot));
        let p_target = self.foot_pose(0.0, 0.0, self.foot_y(p_foot));
        let axis = Vector2::new(0.0, self.params.axis_height);
        let radial = Vector2::new(s_pose.translation.x, s_pose.translation.z) - axis;
        let touchdown_x =
            self.params.radius * (self.support_angle() - alpha + self.params.sole_angle).sin();
        StepSensors {
            roll,
            support_pose_error: pose_error(p_pose, &p_target),
            swing_pose_error: pose_error(s_pose, &s_target),
            swing_force,
            swing_height: radial.norm() - self.params.radius,
            swing_target_distance: (s_pose.translation.x - touchdown_x).abs(),
        }
    }

    /// The sensors of an ideal kinematic run, from the last reference: the roll as commanded, the
    /// feet of the IK pose, and the normal force on S by the lever rule of the COP between the feet
    /// (the whole weight on P while S is in the air).
    pub fn ideal_sensors(&mut self) -> StepSensors {
        let soles = [
            self.ik.sole_pose(&self.out.q, 0),
            self.ik.sole_pose(&self.out.q, 1),
        ];
        let (s_foot, p_foot) = (self.machine.swing, self.machine.support());
        let (_, s_h, _) = self.swing_polar();
        let swing_force = if s_h <= 1e-9 {
            let (ys, yp) = (self.foot_y(s_foot), self.foot_y(p_foot));
            self.weight * ((self.out.cop.y - yp) / (ys - yp)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        self.sensors_from(&soles, swing_force, self.out.step_roll)
    }
}

#[cfg(test)]
mod tests;
