//! The whole tracking control step of ch. 4 (Fig. 4.3, spec §8.1) on our own dynamics model:
//! measured state and reference (q_ref, q̇_ref, q̈_ref, contact state per candidate link) → PD
//! accelerations (4.8)-(4.11) → desired base wrench w_d = M[0:6,:]q̂̈ + c[0:6] → step 1 contact
//! forces (4.14) → step 2 torques (4.15)-(4.20) → joint torques. Optionally the reference is
//! first blended toward a safe pose ([`FallGuard`], §4.6.4).
//!
//! Every buffer is allocated at construction, or once per number of links in contact (step 2's
//! sizes), so a step does not allocate once each contact count has been seen. (The clarabel
//! solver allocates inside; it is the reference, not the real-time path.)

use std::time::Instant;

use env_core::dynamics::{
    center_of_mass, com_jacobian, crba, forward_kinematics, jacobian, jdot_qdot, link_pose,
    nonlinear_effects, Data, STANDARD_GRAVITY,
};
use env_core::mocap::ContactState;
use env_core::model::{Robot, BASE_NQ, BASE_NV};
use nalgebra::{
    DMatrix, DVector, Matrix3, Matrix6, Rotation3, UnitQuaternion, Vector2, Vector3, Vector6,
};

use super::contact_links::{
    gate_vertices, link_wrench, select_vertices, write_g_columns, ContactLink, Vertices,
    MAX_VERTICES,
};
use super::fall::{FallGuard, SupportPolygon, MAX_SUPPORT};
use super::pd::{self, LinkError};
use super::spread::spread;
use super::torques::{torque_limit_weight, TorqueProblem, TorqueSolver};
use super::{
    socp, Algorithm1, ContactError, ContactForces, ForceNorm, Method, MinForceStrategy, Minimize,
    WrenchSet,
};

/// Gains, weights and the step-1 solver. The dissertation publishes none of the values; these
/// are ours.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackerConfig {
    /// k_p, k_d of (4.8), on every generalized coordinate (the base's included): 7.5 rad/s, damping
    /// ratio 1.2. Stiffer gains ask step 1 for more wrench than the support gives whenever the
    /// robot strays, softer ones lag the clip, and base and joints must match (a softer base alone
    /// fell at 3 s). Unguarded medians over floor frictions 0.8-1.2 with the other defaults
    /// (`track_diag CLIP 1000000 --friction F --set kp=..,kd=..`; cmu_02_05 is 15.4 s long,
    /// cmu_05_12 11.3 s): 100 / 20 12.8 and 8.0 s (before the gate read real corners), 64 / 16
    /// 14.8 and 9.7 s, 56 / 18 15.3 (2 of 5 to the end) and 9.3 s, 49 / 20 the end at 5 of 5 and
    /// 4.8 s, 36 / 12 the end at 3 of 5 and 3.6 s. The outcome is chaotic in the gains.
    pub kp: f64,
    pub kd: f64,
    /// k_pc, k_dc of (4.9) for the contact links.
    pub kp_c: f64,
    pub kd_c: f64,
    /// A face contact's desired link acceleration: −kd_face times its velocity along the floor's
    /// normal and about the two horizontal axes (the motions the floor forbids), instead of the
    /// print's 0. At 0 a foot that starts to tip keeps its rate (the contact rows only hold its
    /// acceleration), so every heel lift the reference provokes is kept, and they add up until
    /// the robot stands on its toes; damped, the tracker itself lays the foot back down.
    pub kd_face: f64,
    /// Step 1 minimizes ‖S(w_d − G f)‖ with S = diag(1, 1, 1, m, m, m), m = moment_weight (1: the
    /// print's norm, which weighs 1 N m of base moment like 1 N of force). When w_d is infeasible
    /// (its centre of pressure outside the support) a lighter moment keeps the force, gravity's
    /// support, and gives up the rotation: on the kinematic retarget with the print's step 1 and
    /// the fall guard, CMU 02_05 stood to its end (15.4 s) with 0.1-0.3, where 1 fell at 7.5 s (and
    /// 0.4-0.5 at ~5 s: the outcome is sensitive). On the balanced reference with the defaults
    /// both 1 and 0.2 reach its end (evals/reports/tracking.md).
    pub moment_weight: f64,
    /// Friction coefficient of every contact vertex.
    pub mu: f64,
    pub method: Method,
    pub minimize: Minimize,
    pub norm: ForceNorm,
    /// W_q = w_q I.
    pub w_q: f64,
    /// W_τ = torque_weight / τ_max² per joint: the torque-limit penalty of §4.4.2.2. It also
    /// prices the internal forces of a double support (torques in the closed chain's null space):
    /// at 1e-3 they grew unchecked and a swinging upper body tipped the pelvis within 3 s.
    pub torque_weight: f64,
    /// Penalize the contact-link rows (weight `link_weight`) instead of constraining them; forced
    /// when 6N_C > N_J.
    pub penalize_links: bool,
    pub link_weight: f64,
    /// Spread step 1's forces over the vertices ([`super::spread`]); only without a minimum-force
    /// objective, which the spread could raise.
    pub spread_forces: bool,
    /// Contact vertices sit this far (m) inside the sole's edges ([`ContactLink::new`]).
    pub sole_margin: f64,
    /// Each link in contact carries at least this fraction of the robot's weight (at most half
    /// the desired normal force shared among the links), spread evenly over its vertices. Step 1
    /// then fits the rest of w_d: `f = f₀ + f′` with `f′` in the cones, so `f` is in them too
    /// (`‖f_t‖ ≤ μ f′₁ ≤ μ f₁`). Without it step 1 unloads a planted foot whenever the desired COP
    /// lies under the other, and an unloaded foot lifts on the model's errors. On cmu_02_05's
    /// balanced reference at floor frictions 0.75-1.25 (11 runs) the robot fell at a median
    /// 1.80 s at 0 and 4.25 s at 0.05; with the fall guard 1 and 9 of 11 runs reached the clip's
    /// end. Putting the preload only on the links step 1 left lighter, or only their deficit,
    /// did worse (3 of 11): the even share also keeps each sole's COP off its edges. The price
    /// is the edges: a robot leaning onto its toes keeps `2 × min_link_load` of its weight
    /// behind them (the §4.6.4 scenario needs 0).
    pub min_link_load: f64,
    /// A contact vertex of the reference's state counts only while the robot's own sole corner
    /// is lower than this (m) above the floor (default 0.005); infinity trusts the reference
    /// alone, as the print does. A swing foot that lands late otherwise "carries" the weight the
    /// reference moves onto it: on deepmimic_walk the tracker loaded the left heel at 0.56 s
    /// while it was still in the air, and the robot fell off its right toes at 0.6 s. Balanced
    /// reference, floor frictions 0.8-1.2: the walk reached its end (1.27 s) in 0 of 5 runs
    /// trusting the reference and in 2 of 5 at 5 mm (1 of 5 at 1 and 2 cm), and the guarded
    /// cmu_02_05 in 4 and 5 of 5.
    pub contact_gate: f64,
    /// Horizon h (s) of the joint stops: each desired joint acceleration (4.8) is clipped to
    /// `2 (q_stop − q − q̇ h) / h²` toward either end of its range, the constant acceleration
    /// that reaches the stop at the horizon ([`pd::stop_clip`]; 0 for no clip). The simulated
    /// robot's joints stop at their URDF ranges, which (4.8) knows nothing of, and the
    /// retargeted references of cmu_02_05 and cmu_05_12 hold the
    /// ankle yaws and waist pitch at their ends. Unguarded medians over floor frictions 0.8-1.2
    /// at the default gains: cmu_05_12 5.1 s without the clip, 7.9 s at 0.1 s, 2.5 s at 0.05 and
    /// 0.25 s (`track_diag CLIP 1000000 --friction F --set stop_horizon=..`).
    pub stop_horizon: f64,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        TrackerConfig {
            kp: 56.0,
            kd: 18.0,
            kp_c: 100.0,
            kd_c: 20.0,
            kd_face: 5.0,
            moment_weight: 1.0,
            mu: 0.8,
            method: Method::Algorithm1,
            minimize: Minimize::None,
            norm: ForceNorm::Normal,
            w_q: 1.0,
            torque_weight: 1.0,
            penalize_links: false,
            link_weight: 1e4,
            spread_forces: true,
            sole_margin: 0.01,
            min_link_load: 0.05,
            contact_gate: 0.005,
            stop_horizon: 0.1,
        }
    }
}

impl TrackerConfig {
    pub fn validate(&self) -> Result<(), ContactError> {
        for (name, v) in [
            ("kp", self.kp),
            ("kd", self.kd),
            ("kp_c", self.kp_c),
            ("kd_c", self.kd_c),
            ("kd_face", self.kd_face),
            ("min_link_load", self.min_link_load),
            ("stop_horizon", self.stop_horizon),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ContactError::value(
                    name,
                    format!("must be finite and >= 0, got {v}"),
                ));
            }
        }
        if self.contact_gate.is_nan() || self.contact_gate <= 0.0 {
            return Err(ContactError::value(
                "contact_gate",
                format!(
                    "must be > 0 m (inf to trust the reference), got {}",
                    self.contact_gate
                ),
            ));
        }
        for (name, v) in [
            ("mu", self.mu),
            ("moment_weight", self.moment_weight),
            ("w_q", self.w_q),
            ("torque_weight", self.torque_weight),
            ("link_weight", self.link_weight),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ContactError::value(
                    name,
                    format!("must be finite and > 0, got {v}"),
                ));
            }
        }
        Ok(())
    }
}

/// One control step's reference: the configuration, its rates and accelerations (robot layout:
/// nq, nv, nv values) and the desired contact state of each candidate link.
#[derive(Clone, Copy, Debug)]
pub struct Reference<'a> {
    pub q: &'a [f64],
    pub v: &'a [f64],
    pub a: &'a [f64],
    pub contacts: &'a [ContactState],
}

/// Wall time of the parts of the last step (s).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepTimes {
    /// Fall guard, PD law, CRBA, RNEA, Jacobians and J̇q̇.
    pub dynamics: f64,
    /// Building G and solving (4.14).
    pub step1: f64,
    /// The closed-form torques.
    pub step2: f64,
}

/// Step-2 buffers for one number of links in contact.
#[derive(Clone, Debug)]
struct Rows {
    jc: DMatrix<f64>,
    jc_dot_qd: DVector<f64>,
    wrench: DVector<f64>,
    link_acc: DVector<f64>,
    w_c: DMatrix<f64>,
    solver: TorqueSolver,
}

/// The SOCP tracker of ch. 4 for one robot.
#[derive(Clone, Debug)]
pub struct Tracker {
    robot: Robot,
    config: TrackerConfig,
    links: Vec<ContactLink>,
    guard: Option<FallGuard>,
    data: Data,
    ref_data: Data,
    // Reference after the fall guard.
    q_ref: Vec<f64>,
    v_ref: Vec<f64>,
    a_ref: Vec<f64>,
    // Dynamics at the measured state.
    mass: DMatrix<f64>,
    bias: DVector<f64>,
    link_j: Vec<DMatrix<f64>>,
    link_jdqd: Vec<Vector6<f64>>,
    vertices: Vec<Vertices>,
    // PD outputs.
    qdd_des: DVector<f64>,
    link_acc_des: Vec<Vector6<f64>>,
    // Step 1: G for each number of contact points, the solver and its result.
    g_by_points: Vec<DMatrix<f64>>,
    set: WrenchSet,
    alg: Algorithm1,
    forces: ContactForces,
    scratch: Vec<f64>,
    w_des: Vector6<f64>,
    /// Each vertex's normal preload (N) of `min_link_load`.
    preload: Vec<f64>,
    link_wrench: Vec<Vector6<f64>>,
    // Step 2.
    w_q: DMatrix<f64>,
    w_tau: DMatrix<f64>,
    rows: Vec<Rows>,
    qdd: DVector<f64>,
    tau: DVector<f64>,
    guard_weight: f64,
    times: StepTimes,
}

impl Tracker {
    /// A tracker of `robot` whose contact candidates are the links `contact_links` (each with a
    /// box sole), with joint torque limits from the URDF efforts.
    pub fn new(
        robot: &Robot,
        contact_links: &[&str],
        config: TrackerConfig,
    ) -> Result<Self, ContactError> {
        config.validate()?;
        let links = contact_links
            .iter()
            .map(|name| ContactLink::new(robot, name, config.sole_margin))
            .collect::<Result<Vec<_>, _>>()?;
        let (nv, n_j, n_l) = (robot.nv, robot.joints.len(), links.len());
        let tau_max: Vec<f64> = robot.joints.iter().map(|j| j.limits.effort).collect();
        let w_tau = torque_limit_weight(&tau_max, config.torque_weight)?;
        let max_points = MAX_VERTICES * n_l;
        let rows = (0..=n_l)
            .map(|k| Rows {
                jc: DMatrix::zeros(6 * k, nv),
                jc_dot_qd: DVector::zeros(6 * k),
                wrench: DVector::zeros(6 * k),
                link_acc: DVector::zeros(6 * k),
                w_c: DMatrix::identity(6 * k, 6 * k) * config.link_weight,
                solver: TorqueSolver::new(),
            })
            .collect();
        let set = WrenchSet::new(
            &DMatrix::identity(6, 3),
            &[config.mu],
            config.norm,
            config.minimize.total(),
        )?;
        Ok(Tracker {
            robot: robot.clone(),
            config,
            guard: None,
            data: Data::new(robot),
            ref_data: Data::new(robot),
            q_ref: vec![0.0; robot.nq],
            v_ref: vec![0.0; nv],
            a_ref: vec![0.0; nv],
            mass: DMatrix::zeros(nv, nv),
            bias: DVector::zeros(nv),
            link_j: vec![DMatrix::zeros(6, nv); n_l],
            link_jdqd: vec![Vector6::zeros(); n_l],
            vertices: vec![Vertices::default(); n_l],
            qdd_des: DVector::zeros(nv),
            link_acc_des: vec![Vector6::zeros(); n_l],
            g_by_points: (0..=max_points).map(|n| DMatrix::zeros(6, 3 * n)).collect(),
            set,
            alg: Algorithm1::new(),
            forces: ContactForces::zeros(max_points),
            scratch: vec![0.0; 3 * max_points],
            w_des: Vector6::zeros(),
            preload: Vec::with_capacity(max_points),
            link_wrench: vec![Vector6::zeros(); n_l],
            w_q: DMatrix::identity(nv, nv) * config.w_q,
            w_tau,
            rows,
            qdd: DVector::zeros(nv),
            tau: DVector::zeros(n_j),
            guard_weight: 0.0,
            times: StepTimes::default(),
            links,
        })
    }

    /// Enables fall prevention (§4.6.4) with this safe reference; `None` disables it. Either
    /// way the guard's memory (its last weight) starts from 0.
    pub fn set_fall_guard(&mut self, guard: Option<FallGuard>) -> Result<(), ContactError> {
        if let Some(g) = &guard {
            if g.safe_q.len() != self.robot.nq {
                return Err(ContactError::shape(
                    "safe_q",
                    format!("({},)", self.robot.nq),
                    format!("({},)", g.safe_q.len()),
                ));
            }
        }
        self.guard = guard;
        self.guard_weight = 0.0;
        Ok(())
    }

    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    pub fn config(&self) -> &TrackerConfig {
        &self.config
    }

    pub fn contact_links(&self) -> &[ContactLink] {
        &self.links
    }

    /// One control step: joint torques (N_J) for measured state (q, v).
    pub fn step(
        &mut self,
        q: &[f64],
        v: &[f64],
        reference: &Reference,
        tau: &mut [f64],
    ) -> Result<(), ContactError> {
        let start = Instant::now();
        self.check(q, v, reference, tau)?;
        self.dynamics(q, v, reference);
        self.pd_accelerations(q, v);
        let t1 = Instant::now();
        self.step1()?;
        let t2 = Instant::now();
        self.step2()?;
        tau.copy_from_slice(self.tau.as_slice());
        self.times = StepTimes {
            dynamics: (t1 - start).as_secs_f64(),
            step1: (t2 - t1).as_secs_f64(),
            step2: t2.elapsed().as_secs_f64(),
        };
        Ok(())
    }

    fn check(&self, q: &[f64], v: &[f64], r: &Reference, tau: &[f64]) -> Result<(), ContactError> {
        let (nq, nv) = (self.robot.nq, self.robot.nv);
        for (name, x, n) in [
            ("q", q, nq),
            ("v", v, nv),
            ("q_ref", r.q, nq),
            ("v_ref", r.v, nv),
            ("a_ref", r.a, nv),
            ("tau", tau, nv - BASE_NV),
        ] {
            if x.len() != n {
                return Err(ContactError::shape(
                    name,
                    format!("({n},)"),
                    format!("({},)", x.len()),
                ));
            }
            if name != "tau" {
                if let Some(i) = x.iter().position(|e| !e.is_finite()) {
                    return Err(ContactError::value(
                        name,
                        format!("{name}[{i}] = {} is not finite", x[i]),
                    ));
                }
            }
        }
        if r.contacts.len() != self.links.len() {
            return Err(ContactError::shape(
                "contacts",
                format!("({},) (one state per contact link)", self.links.len()),
                format!("({},)", r.contacts.len()),
            ));
        }
        Ok(())
    }

    /// M, c, the candidate links' Jacobians, J̇q̇ and contact vertices at the measured state,
    /// and the (guarded) reference.
    fn dynamics(&mut self, q: &[f64], v: &[f64], r: &Reference) {
        let robot = &self.robot;
        self.mass.copy_from(crba(robot, &mut self.data, q));
        self.bias
            .copy_from(nonlinear_effects(robot, &mut self.data, q, v));
        for (i, l) in self.links.iter().enumerate() {
            self.link_jdqd[i] = jdot_qdot(robot, &mut self.data, q, v, l.link, &Vector3::zeros());
            let pose = link_pose(robot, &self.data, l.link);
            let world = l.sole.corners.map(|c| pose.act_point(&c));
            let mut verts = select_vertices(r.contacts[i], &world, &pose.translation);
            let edges = l.edges.map(|c| pose.act_point(&c));
            gate_vertices(&mut verts, &edges, self.config.contact_gate);
            self.vertices[i] = verts;
            self.link_j[i].copy_from(jacobian(
                robot,
                &mut self.data,
                q,
                l.link,
                &Vector3::zeros(),
            ));
        }
        self.q_ref.copy_from_slice(r.q);
        self.v_ref.copy_from_slice(r.v);
        self.a_ref.copy_from_slice(r.a);
        if self.guard.is_some() {
            self.guard_reference(q, v, r);
        } else {
            self.guard_weight = 0.0;
        }
    }

    /// §8.5: t_b of the centre of mass against the support polygon of the contact vertices,
    /// then ref = (1 − w) main + w safe.
    fn guard_reference(&mut self, q: &[f64], v: &[f64], r: &Reference) {
        let Some(guard) = &self.guard else { return };
        let mut pts = [Vector2::zeros(); MAX_SUPPORT];
        let mut n = 0;
        forward_kinematics(&self.robot, &mut self.data, q);
        for (l, verts) in self.links.iter().zip(&self.vertices) {
            let origin = link_pose(&self.robot, &self.data, l.link).translation;
            for p in verts.as_slice() {
                if n < MAX_SUPPORT {
                    pts[n] = (origin + p).xy();
                    n += 1;
                }
            }
        }
        let polygon = SupportPolygon::hull(&pts[..n]);
        let com = center_of_mass(&self.robot, &mut self.data, q).xy();
        let jc = com_jacobian(&self.robot, &mut self.data, q);
        let vel = Vector2::new(
            jc.row(0).iter().zip(v).map(|(a, b)| a * b).sum(),
            jc.row(1).iter().zip(v).map(|(a, b)| a * b).sum(),
        );
        let w = guard.weight(polygon.time_to_boundary(&com, &vel), self.guard_weight);
        guard.blend(
            w,
            r.q,
            r.v,
            r.a,
            &mut self.q_ref,
            &mut self.v_ref,
            &mut self.a_ref,
        );
        self.guard_weight = w;
    }

    /// q̂̈ (4.8) and r̂̈_i (4.9)-(4.11). The base's errors are taken in the measured base frame
    /// (its velocity coordinates' frame): position R̃ᵀ(p_ref − p), orientation log(RᵀR_ref), and the
    /// reference base rates rotated from the reference base frame.
    fn pd_accelerations(&mut self, q: &[f64], v: &[f64]) {
        let (kp, kd) = (self.config.kp, self.config.kd);
        let rot = base_rotation(q);
        let rot_ref = base_rotation(&self.q_ref);
        let to_base = rot.transpose() * rot_ref;
        let pos_err = rot.transpose() * (vec3(&self.q_ref[0..3]) - vec3(&q[0..3]));
        let ang_err = rotation_vector(&to_base);
        let errs = [pos_err, ang_err];
        for k in 0..2 {
            let vr = to_base * vec3(&self.v_ref[3 * k..3 * k + 3]);
            let ar = to_base * vec3(&self.a_ref[3 * k..3 * k + 3]);
            for i in 0..3 {
                self.qdd_des[3 * k + i] = ar[i] + kd * (vr[i] - v[3 * k + i]) + kp * errs[k][i];
            }
        }
        let nj = self.robot.joints.len();
        for j in 0..nj {
            let (iq, iv) = (BASE_NQ + j, BASE_NV + j);
            self.qdd_des[iv] =
                self.a_ref[iv] + kd * (self.v_ref[iv] - v[iv]) + kp * (self.q_ref[iq] - q[iq]);
            let h = self.config.stop_horizon;
            if h > 0.0 {
                let l = self.robot.joints[j].limits;
                self.qdd_des[iv] =
                    pd::stop_clip(self.qdd_des[iv], q[iq], v[iv], l.lower, l.upper, h);
            }
        }
        // Contact links: on a face 0 but for the damping of the rates the floor forbids, (4.9) in
        // the air, projected (4.10)/(4.11) on an edge/point.
        let need_ref = self.vertices.iter().any(|vs| vs.len != MAX_VERTICES);
        if need_ref {
            forward_kinematics(&self.robot, &mut self.ref_data, &self.q_ref);
            forward_kinematics(&self.robot, &mut self.data, q);
        }
        for i in 0..self.links.len() {
            let verts = self.vertices[i];
            if verts.len == MAX_VERTICES {
                // [linear; angular] in world axes: v_z, ω_x, ω_y.
                let vel = mul6(&self.link_j[i], v);
                let mut acc = Vector6::zeros();
                for r in [2, 3, 4] {
                    acc[r] = -self.config.kd_face * vel[r];
                }
                self.link_acc_des[i] = acc;
                continue;
            }
            let e = self.link_error(i, v);
            let state = match verts.len {
                0 => pd::ContactState::Free,
                1 => pd::ContactState::Point(verts.rel[0]),
                _ => pd::ContactState::Edge(verts.rel[0], verts.rel[1]),
            };
            // The two edge vertices differ (distinct sole corners), so this cannot fail.
            self.link_acc_des[i] = pd::link_accel(&state, &e, self.config.kp_c, self.config.kd_c)
                .unwrap_or_else(|_| Vector6::zeros());
        }
    }

    /// The link-space terms of (4.9) for candidate link `i`, from the reference and measured
    /// configurations (after forward kinematics of both).
    fn link_error(&mut self, i: usize, v: &[f64]) -> LinkError {
        let link = self.links[i].link;
        let robot = &self.robot;
        let pose = link_pose(robot, &self.data, link);
        let pose_ref = link_pose(robot, &self.ref_data, link);
        let dp = pose_ref.translation - pose.translation;
        let dr = rotation_vector(&(pose_ref.rotation * pose.rotation.transpose()));
        let jdqd_ref = jdot_qdot(
            robot,
            &mut self.ref_data,
            &self.q_ref,
            &self.v_ref,
            link,
            &Vector3::zeros(),
        );
        let j_ref = jacobian(
            robot,
            &mut self.ref_data,
            &self.q_ref,
            link,
            &Vector3::zeros(),
        );
        let vel_ref = mul6(j_ref, &self.v_ref);
        let acc_ref = mul6(j_ref, &self.a_ref) + jdqd_ref;
        let vel = mul6(&self.link_j[i], v);
        LinkError {
            acc_ref,
            vel_error: vel_ref - vel,
            pose_error: Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z),
        }
    }

    /// Step 1 (4.14): min ‖w_d − G f‖ over the friction cones, w_d = M[0:6,:]q̂̈ + c[0:6].
    fn step1(&mut self) -> Result<(), ContactError> {
        for r in 0..6 {
            self.w_des[r] = self.bias[r]
                + (0..self.robot.nv)
                    .map(|c| self.mass[(r, c)] * self.qdd_des[c])
                    .sum::<f64>();
        }
        let n_points: usize = self.vertices.iter().map(|v| v.len).sum();
        for w in &mut self.link_wrench {
            *w = Vector6::zeros();
        }
        if n_points == 0 {
            self.forces.forces.clear();
            self.forces.wrench = Vector6::zeros();
            self.forces.residual = self.w_des.norm();
            self.forces.iterations = 0;
            return Ok(());
        }
        let g = &mut self.g_by_points[n_points];
        let mut first = 0;
        for (j, verts) in self.link_j.iter().zip(&self.vertices) {
            let j_base: Matrix6<f64> = j.fixed_view::<6, 6>(0, 0).into_owned();
            write_g_columns(g, first, &j_base, verts);
            first += verts.len;
        }
        // The weighted norm ‖S(w_d − G f)‖, S = diag(1, 1, 1, m, m, m): S G is the G of the same
        // cones, so every solver runs unchanged on the scaled rows.
        let m = self.config.moment_weight;
        let mut w_fit = self.w_des;
        for r in 3..6 {
            g.row_mut(r).scale_mut(m);
            w_fit[r] *= m;
        }
        // The preload (`min_link_load`) is given; step 1 fits the rest of w_d.
        let links = self.vertices.iter().filter(|v| v.len > 0).count() as f64;
        let load = (self.config.min_link_load * self.robot.total_mass() * STANDARD_GRAVITY)
            .min(0.5 * self.w_des[2].max(0.0) / links);
        self.preload.clear();
        for verts in &self.vertices {
            let share = load / verts.len.max(1) as f64;
            self.preload.extend((0..verts.len).map(|_| share));
        }
        for (i, p) in self.preload.iter().enumerate() {
            for r in 0..6 {
                w_fit[r] -= g[(r, 3 * i)] * p;
            }
        }
        self.set.update(g, &[self.config.mu])?;
        self.solve_forces(&w_fit)?;
        if self.config.spread_forces && self.config.minimize == Minimize::None {
            spread(&self.set, &mut self.forces.forces, &mut self.scratch);
        }
        for (f, p) in self.forces.forces.chunks_exact_mut(3).zip(&self.preload) {
            f[0] += p;
        }
        // Reported unweighted: the achieved G f and its distance from w_d.
        let mut achieved = self.set.wrench(&self.forces.forces);
        for r in 3..6 {
            achieved[r] /= m;
        }
        self.forces.wrench = achieved;
        self.forces.residual = (self.w_des - achieved).norm();
        let mut first = 0;
        for (w, verts) in self.link_wrench.iter_mut().zip(&self.vertices) {
            *w = link_wrench(
                verts,
                &self.forces.forces[3 * first..3 * (first + verts.len)],
            );
            first += verts.len;
        }
        Ok(())
    }

    /// Step 1's solve of `w_fit` over the current wrench set, by the configured method.
    fn solve_forces(&mut self, w_fit: &Vector6<f64>) -> Result<(), ContactError> {
        match (self.config.method, self.config.minimize) {
            (Method::Algorithm1, Minimize::None) => {
                self.alg.solve(&self.set, w_fit, &mut self.forces)?
            }
            (Method::Algorithm1, _) => self.alg.solve_min_force(
                &self.set,
                w_fit,
                MinForceStrategy::Hybrid,
                &mut self.forces,
            )?,
            (Method::Clarabel, minimize) => {
                let first = socp::project(&self.set, w_fit)?;
                self.forces = if minimize == Minimize::None {
                    first
                } else {
                    socp::min_force(&self.set, &first.wrench)?
                };
            }
        }
        Ok(())
    }

    /// Step 2 (4.15)-(4.20) over the links in contact; the rows of links in the air are dropped.
    fn step2(&mut self) -> Result<(), ContactError> {
        let n_j = self.robot.joints.len();
        let active = self.vertices.iter().filter(|v| v.len > 0).count();
        let rows = &mut self.rows[active];
        let mut r = 0;
        for i in 0..self.links.len() {
            if self.vertices[i].len == 0 {
                continue;
            }
            rows.jc.rows_mut(6 * r, 6).copy_from(&self.link_j[i]);
            rows.jc_dot_qd
                .rows_mut(6 * r, 6)
                .copy_from(&self.link_jdqd[i]);
            rows.wrench
                .rows_mut(6 * r, 6)
                .copy_from(&self.link_wrench[i]);
            rows.link_acc
                .rows_mut(6 * r, 6)
                .copy_from(&self.link_acc_des[i]);
            r += 1;
        }
        let penalize = self.config.penalize_links || 6 * active > n_j;
        let problem = TorqueProblem {
            mass: &self.mass,
            bias: &self.bias,
            jc: &rows.jc,
            jc_dot_qd: &rows.jc_dot_qd,
            wrench: &rows.wrench,
            qdd_des: &self.qdd_des,
            link_acc_des: &rows.link_acc,
            w_q: &self.w_q,
            w_tau: &self.w_tau,
            w_c: penalize.then_some(&rows.w_c),
        };
        rows.solver.solve(&problem, &mut self.qdd, &mut self.tau)
    }

    /// The last step's results.
    pub fn last(&self) -> StepReport<'_> {
        StepReport { t: self }
    }
}

/// What the last [`Tracker::step`] computed.
pub struct StepReport<'a> {
    t: &'a Tracker,
}

impl StepReport<'_> {
    /// q̂̈ of the PD law (4.8).
    pub fn qdd_des(&self) -> &DVector<f64> {
        &self.t.qdd_des
    }
    /// r̂̈_i of candidate link i (4.9)-(4.11), world axes, about the link origin.
    pub fn link_acc_des(&self, i: usize) -> Vector6<f64> {
        self.t.link_acc_des[i]
    }
    /// w_d = M[0:6,:]q̂̈ + c[0:6], the base wrench step 1 aims for.
    pub fn desired_wrench(&self) -> Vector6<f64> {
        self.t.w_des
    }
    /// Step 1's forces (contact frame, 3 per vertex in link order), achieved wrench and residual.
    pub fn forces(&self) -> &ContactForces {
        &self.t.forces
    }
    /// w*_i: the optimized contact wrench on candidate link i, [force; moment about the link
    /// origin] in world axes (zero for a link in the air).
    pub fn link_wrench(&self, i: usize) -> Vector6<f64> {
        self.t.link_wrench[i]
    }
    /// The contact vertices of candidate link i (relative to its origin, world axes).
    pub fn vertices(&self, i: usize) -> &[Vector3<f64>] {
        self.t.vertices[i].as_slice()
    }
    /// Step 2's q̈* and τ*.
    pub fn qdd(&self) -> &DVector<f64> {
        &self.t.qdd
    }
    pub fn tau(&self) -> &DVector<f64> {
        &self.t.tau
    }
    /// The reference actually tracked (after the fall guard) and the guard's weight w.
    pub fn reference_q(&self) -> &[f64] {
        &self.t.q_ref
    }
    pub fn guard_weight(&self) -> f64 {
        self.t.guard_weight
    }
    pub fn times(&self) -> StepTimes {
        self.t.times
    }
}

/// J x for a 6-row Jacobian, without allocating.
fn mul6(j: &DMatrix<f64>, x: &[f64]) -> Vector6<f64> {
    let mut out = Vector6::zeros();
    for (c, xc) in x.iter().enumerate() {
        out += j.fixed_view::<6, 1>(0, c) * *xc;
    }
    out
}

/// The rotation vector of a rotation matrix, through its quaternion: robust where the matrix's
/// rounding puts its trace above 3 (which makes the angle from acos NaN).
fn rotation_vector(m: &Matrix3<f64>) -> Vector3<f64> {
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*m)).scaled_axis()
}

fn vec3(x: &[f64]) -> Vector3<f64> {
    Vector3::new(x[0], x[1], x[2])
}

fn base_rotation(q: &[f64]) -> Matrix3<f64> {
    let u = UnitQuaternion::new_normalize(nalgebra::Quaternion::new(q[6], q[3], q[4], q[5]));
    *u.to_rotation_matrix().matrix()
}
