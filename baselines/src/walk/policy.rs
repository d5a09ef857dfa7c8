//! [`StaticWalk`]: the static walk (spec §7.1) on the full-body balance controller of Ch. 2, for a
//! batch of `geta/CylinderWalk-v0` envs under position control.
//!
//! Each control step, per env: measure the robot as [`FullBodyBalance`](crate::balance::full_body)
//! does ([`StateEstimate`]); feed the foot state machine the feet's poses in the cylinder-axis frame,
//! S's F/T normal force and the roll since the step started (P's inclination + α); take the reference
//! pose, COM and COP of [`StaticWalkReference`]. Then the balance loops track the reference:
//! - sagittal (geta or flat LQR): its measurement is the simplified configuration of P alone
//!   ("fed with P's state only", spec §7.1 state a) minus that of the reference pose, so the loop
//!   regulates the error about the moving reference instead of pulling the walk back to its start;
//! - frontal: the LQR's COP reference is the planner's reference COM u_k, the input of (3.1), so
//!   the loop reproduces the planned COP;
//! - the desired COP (2.12)-(2.15) goes through the position mapping (2.30) onto the ankle pitch
//!   of the feet in support, and its lateral part onto P's ankle roll in single support, on top
//!   of the reference pose's joint targets;
//! - ours, for the compliance of the PD servos: a PD on the lateral COM error moves the IK's COM
//!   target, S's target rises over the shift (b) so that the servos unload it, and S's F/T force
//!   is low-passed before the machine reads it.
//!
//! The COP plane is both feet's while S is loaded (a, b) and P's from lift-off (c-e); the PIDs
//! restart when it changes, their initial COP the measured one.

use super::{
    Foot, FootPhase, FrontalPlanner, IkSettings, StaticWalkReference, WalkError, WalkParams,
};
use super::{StepThresholds, WalkSettings, WholeBodyIk};
use crate::balance::full_body::{
    measure_configuration, CylinderParams, FullBodyConfig, HumanoidGeometry, Observation,
    PositionMapping, SimplifiedModels, StateEstimate,
};
use crate::balance::{BalanceConfig, GetaCopModel, LqrBalance};
use crate::control::ControlError;
use env_core::dynamics::{center_of_mass, forward_kinematics, Data};
use env_core::model::humanoid::Feet;
use env_core::model::spatial::Se3;
use env_core::model::BASE_NQ;
use env_core::sim::models::{FlatFoot, Frontal, GetaFoot};
use nalgebra::{RowVector4, Vector2, Vector3};

/// What one env's last step measured and aimed at (world frame of the estimate; the reference's
/// COM and COP moved into it).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WalkTrace {
    pub com: Vector3<f64>,
    pub cop: Vector3<f64>,
    pub reference_com: Vector3<f64>,
    pub reference_cop: Vector2<f64>,
    pub desired_cop: Vector3<f64>,
    pub phase: Option<FootPhase>,
    pub steps: usize,
    pub roll: f64,
}

#[derive(Clone, Debug)]
struct EnvWalk {
    sagittal: LqrBalance,
    frontal: LqrBalance,
    estimate: StateEstimate,
    obs: Observation,
    walk: Option<StaticWalkReference>,
    pid: [PositionMapping; 2],
    /// Whether the last step used both feet's COP plane.
    double: bool,
    /// Time since the episode started (s).
    time: f64,
    /// Reference minus measured COM (x, y) of the last step.
    com_error: Vector2<f64>,
    /// Low-passed F/T normal force of each foot (N).
    normal_force: [f64; 2],
    trace: WalkTrace,
}

#[derive(Clone, Debug)]
pub struct StaticWalk {
    geometry: HumanoidGeometry,
    cylinder: CylinderParams,
    models: SimplifiedModels,
    config: FullBodyConfig,
    settings: WalkSettings,
    thresholds: StepThresholds,
    geta_cop: Option<GetaCopModel>,
    data: Data,
    envs: Vec<EnvWalk>,
    y: Vec<f64>,
    y_ref: Vec<f64>,
}

impl StaticWalk {
    /// The walk for `num_envs` envs with these feet and cylinder, rolling it `alpha` per step.
    pub fn new(
        feet: Feet,
        cylinder_radius: f64,
        cylinder_mass: f64,
        alpha: f64,
        num_envs: usize,
        config: FullBodyConfig,
        settings: WalkSettings,
    ) -> Result<Self, ControlError> {
        if num_envs == 0 {
            return Err(ControlError::InvalidValue {
                name: "num_envs",
                reason: "must be >= 1, got 0".into(),
            });
        }
        config.validate()?;
        settings.validate()?;
        let thresholds = StepThresholds {
            alpha,
            lift_height: settings.lift_height,
            reach_tol: settings.lift_reach,
            ..StepThresholds::default()
        };
        thresholds.validate()?;
        let geometry = HumanoidGeometry::humanoid(feet);
        let cylinder = CylinderParams::solid(cylinder_radius, cylinder_mass)?;
        let models = SimplifiedModels::derive(&geometry, &cylinder, config.gravity);
        let (sagittal, geta_cop) = match models.geta {
            None => {
                let mut c = BalanceConfig::sagittal_flat_default();
                c.dt = config.dt;
                c.r.fill_diagonal(config.flat_r);
                c.r_o.fill_diagonal(config.flat_r_o);
                (LqrBalance::flat(&FlatFoot::new(models.sagittal), &c)?, None)
            }
            Some(g) => {
                let mut c = BalanceConfig::sagittal_geta_default();
                c.dt = config.dt;
                let model = GetaFoot::new(models.sagittal, g);
                (
                    LqrBalance::geta(&model, &c)?,
                    Some(GetaCopModel::of(&model)),
                )
            }
        };
        let frontal = LqrBalance::frontal(&Frontal::new(models.frontal), &config.frontal_loop())?;
        let k = sagittal.measurement_dim();
        let state = EnvWalk {
            sagittal,
            frontal,
            estimate: StateEstimate::new(&geometry),
            obs: Observation::default(),
            walk: None,
            pid: [
                PositionMapping::new(
                    config.pid_sagittal_for(geometry.feet),
                    config.dt,
                    config.pid_feedforward_ramp,
                ),
                PositionMapping::new(config.pid_lateral, config.dt, config.pid_feedforward_ramp),
            ],
            double: true,
            time: 0.0,
            com_error: Vector2::zeros(),
            normal_force: [0.0; 2],
            trace: WalkTrace::default(),
        };
        Ok(StaticWalk {
            data: Data::new(&geometry.robot),
            envs: vec![state; num_envs],
            geometry,
            cylinder,
            models,
            config,
            settings,
            thresholds,
            geta_cop,
            y: vec![0.0; k],
            y_ref: vec![0.0; k],
        })
    }

    pub fn num_envs(&self) -> usize {
        self.envs.len()
    }

    pub fn obs_dim(&self) -> usize {
        crate::balance::full_body::SENSOR_OBS_DIM
    }

    pub fn action_dim(&self) -> usize {
        self.geometry.num_joints()
    }

    /// Env `i`'s last measurements and references.
    pub fn trace(&self, i: usize) -> &WalkTrace {
        &self.envs[i].trace
    }

    /// Env `i`'s reference generator (after its first step).
    pub fn reference(&self, i: usize) -> Option<&StaticWalkReference> {
        self.envs[i].walk.as_ref()
    }

    /// One action per env from its observation row (`obs_dim` values: the sensors; privileged
    /// rows are longer and their first `obs_dim` values are used). An env whose `episode_start` is
    /// true starts a new walk from its measured pose.
    pub fn act(
        &mut self,
        obs: &[f64],
        obs_dim: usize,
        episode_start: &[bool],
        actions: &mut [f64],
    ) -> Result<(), WalkError> {
        let n = self.envs.len();
        let ad = self.action_dim();
        for (name, want, got) in [
            ("obs", n * obs_dim, obs.len()),
            ("episode_start", n, episode_start.len()),
            ("actions", n * ad, actions.len()),
        ] {
            if want != got {
                return Err(ControlError::Shape {
                    name,
                    expected: format!("{n} envs x {} values = {want}", want / n),
                    got: (got, 1),
                }
                .into());
            }
        }
        for i in 0..n {
            self.step_env(
                i,
                &obs[i * obs_dim..(i + 1) * obs_dim],
                episode_start[i],
                &mut actions[i * ad..(i + 1) * ad],
            )?;
        }
        Ok(())
    }

    /// A new walk from the measured pose: the base moved into the cylinder-axis frame (axis at
    /// height r0 under x = 0), the feet's lateral offset and radial distance measured.
    fn start_walk(&mut self, i: usize) -> Result<(), WalkError> {
        let g = &self.geometry;
        let r0 = self.cylinder.radius;
        let est = &self.envs[i].estimate;
        let centre = est.cylinder.centre;
        let mut q0 = est.q.clone();
        q0[0] -= centre.x;
        q0[1] -= centre.y;
        q0[2] += r0 - centre.z;
        let ik = WholeBodyIk::new(&g.robot, &q0, IkSettings::default())?;
        let soles = [0, 1].map(|f| ik_sole_pose(g, est, f).translation);
        let rel = |p: &Vector3<f64>| Vector2::new(p.x - centre.x, p.z - centre.z);
        let polar = |f: usize| {
            let r = rel(&soles[f]);
            r.x.atan2(r.y) - est.alphas[f]
        };
        let params = WalkParams {
            radius: 0.5 * (rel(&soles[0]).norm() + rel(&soles[1]).norm()),
            sole_angle: 0.5 * (polar(0) + polar(1)),
            axis_height: r0,
            feet_y: 0.5 * (soles[0].y - soles[1].y),
            dt: self.config.dt,
            thresholds: self.thresholds,
            shift_time: self.settings.shift_time,
            shift_ratio: self.settings.shift_ratio,
            unload_height: self.settings.unload_height,
            roll_time: self.settings.roll_time,
            ..WalkParams::default()
        };
        let st = &mut self.envs[i];
        let k = st.frontal.gain();
        let gain = RowVector4::new(k[(0, 0)], k[(0, 1)], k[(0, 2)], k[(0, 3)]);
        let planner = FrontalPlanner::new(self.models.frontal, &gain, params.dt)?;
        st.walk = Some(StaticWalkReference::side_by_side(
            params,
            planner,
            ik,
            &q0,
            Foot::Left,
        )?);
        Ok(())
    }

    fn step_env(
        &mut self,
        i: usize,
        row: &[f64],
        start: bool,
        out: &mut [f64],
    ) -> Result<(), WalkError> {
        let l0 = self.models.sagittal.l0;
        let min_normal = self.config.min_normal_force;
        {
            let st = &mut self.envs[i];
            st.obs.parse(row)?;
            st.estimate.measure(
                &self.geometry,
                &self.cylinder,
                l0,
                min_normal,
                &mut self.data,
                &st.obs,
            );
        }
        if start || self.envs[i].walk.is_none() {
            self.start_walk(i)?;
        }
        let g = &self.geometry;
        let cfg = &self.config;
        let r0 = self.cylinder.radius;
        let st = &mut self.envs[i];
        let est = &st.estimate;
        let walk = st.walk.as_mut().expect("started above");
        let alpha = walk.params().thresholds.alpha;
        let before = walk.reference().clone();
        let (s_foot, p_foot) = (before.swing, before.swing.other());
        let (s, p) = (index(s_foot), index(p_foot));
        let centre = est.cylinder.centre;
        let to_axis = Vector3::new(-centre.x, -centre.y, r0 - centre.z);
        let soles = [0, 1].map(|f| {
            let m = ik_sole_pose(g, est, f);
            Se3::new(m.rotation, m.translation + to_axis)
        });
        // The contacts jitter: a single low reading must not lift S (first-order low-pass).
        let set = &self.settings;
        let k = (cfg.dt / set.force_filter_time).min(1.0);
        for f in 0..2 {
            let now = st.obs.ft_force[f].z;
            let old = st.normal_force[f];
            st.normal_force[f] = if start { now } else { old + k * (now - old) };
        }
        let swing_force = st.normal_force[s];
        let sensors = walk.sensors_from(&soles, swing_force, est.alphas[p] + alpha);
        st.time = if start { 0.0 } else { st.time + cfg.dt };
        // The ankle F/T read nothing before the first physics step: hold the start pose until
        // the contacts have settled.
        // The servos let the body sag: move the IK's COM target against the measured COM error
        // (a PD on the COM over the feet, in the axis frame).
        let com_axis = est.com + to_axis;
        let err = Vector2::new(before.com.x - com_axis.x, before.com.y - com_axis.y);
        let rate = if start {
            Vector2::zeros()
        } else {
            (err - st.com_error) / cfg.dt
        };
        st.com_error = err;
        // Lateral only: the sagittal loop owns x.
        let offset = Vector2::new(0.0, set.com_kp * err.y + set.com_kd * rate.y);
        let bound = set.max_com_offset;
        walk.set_com_offset(offset.map(|v| v.clamp(-bound, bound)))?;
        let reference = if st.time < set.settle_time {
            before
        } else {
            walk.tick(&sensors)?.clone()
        };

        // The sagittal measurement: P's configuration minus the reference pose's.
        let config = |points: [Vector3<f64>; 2], alphas: [f64; 2], com: &Vector3<f64>| {
            measure_configuration(g.feet, r0, l0, g.h_t, &points, &alphas, &points[0], com)
        };
        let measured = config([est.plane_points[p]; 2], [est.alphas[p]; 2], &est.com);
        forward_kinematics(&g.robot, &mut self.data, &reference.q);
        let link = &g.robot.links[g.foot_links[p]];
        let pose = self.data.world_from_body[link.body].compose(&link.placement);
        let x = pose.rotation.column(0);
        let ref_com = center_of_mass(&g.robot, &mut self.data, &reference.q);
        let planned = config(
            [pose.act_point(&g.plane_point); 2],
            [(-x[2]).atan2(x[0]); 2],
            &ref_com,
        );
        measured.sagittal(g.feet, &mut self.y);
        planned.sagittal(g.feet, &mut self.y_ref);
        // The angles follow the reference; the leg length l keeps the model's nominal l0 (the
        // IK's posture sets it only loosely).
        let angles = self.y.len() - 1;
        for (y, r) in self.y.iter_mut().zip(&self.y_ref).take(angles) {
            *y -= r;
        }
        let frontal_y = [est.cop.y, est.com.y];
        if start {
            let k = self.y.len();
            let mut x0 = [0.0; 8];
            x0[..k].copy_from_slice(&self.y);
            st.sagittal.reset(Some(&x0[..2 * k]))?;
            let mut x0 = [0.0; 4];
            x0[0] = frontal_y[0];
            x0[1] = ((frontal_y[1] - frontal_y[0]) / self.models.frontal.l0).asin();
            st.frontal.reset(Some(&x0))?;
        }
        let mut u = [0.0; 2];
        st.sagittal.act(&self.y, &mut u)?;
        st.frontal.set_cop_reference(reference.com.y)?;
        st.frontal.act(&frontal_y, &mut u[..1])?;

        // The COP plane: both feet while S is loaded, P's once it lifts.
        let double = matches!(reference.phase, FootPhase::Roll | FootPhase::Shift);
        let (p0, plane_alpha) = if double {
            (est.plane.p0, est.plane.alpha)
        } else {
            (est.plane_points[p], est.alphas[p])
        };
        let t = Vector3::new(plane_alpha.cos(), 0.0, -plane_alpha.sin());
        let x_hat = st.sagittal.applied_estimate();
        let xz = match &self.geta_cop {
            None => crate::balance::flat_desired_cop([p0.x, p0.z], plane_alpha, x_hat[1], r0),
            Some(m) => m
                .desired_cop_of(&st.sagittal, [p0.x, p0.z])
                .unwrap_or([p0.x, p0.z]),
        };
        let s_des = (Vector3::new(xz[0], p0.y, xz[1]) - p0).dot(&t);
        let s_des = s_des.clamp(cfg.cop_margin * g.support[0], cfg.cop_margin * g.support[1]);
        let y_des = st.frontal.frontal_desired_cop().unwrap_or(reference.com.y);
        let s_now = (est.cop - p0).dot(&t);
        let (lat_des, lat) = (y_des - p0.y, est.cop.y - p0.y);
        if start {
            st.pid[0].reset(s_now);
            st.pid[1].reset(lat);
        } else if double != st.double {
            st.pid[0].rebase(s_now);
            st.pid[1].rebase(lat);
        }
        st.double = double;
        let pitch = st.pid[0].rotation(s_des, s_now);
        // A positive roll about +x lifts the foot's left edge, moving the COP right.
        // Lateral COP through the ankle rolls in single support only: in double support rolling
        // both feet puts each one's COP on an opposite edge, which kept S carrying ~40% of the
        // weight over the COM shift (measured from the F/T), so it never lifted.
        let roll = if double {
            0.0
        } else {
            -st.pid[1].rotation(lat_des, lat)
        };
        let loaded = |f: usize| double || f == p;
        for j in 0..g.num_joints() {
            let mut target = reference.q[BASE_NQ + j];
            for f in 0..2 {
                if loaded(f) && g.ankle_pitch[f] == j {
                    target += pitch;
                }
                if loaded(f) && g.ankle_roll[f] == j {
                    target += roll;
                }
            }
            let (lo, hi) = (g.lower[j], g.upper[j]);
            let (mid, half) = (0.5 * (lo + hi), 0.5 * (hi - lo));
            out[j] = ((target - mid) / half).clamp(-1.0, 1.0);
        }
        st.trace = WalkTrace {
            com: est.com,
            cop: est.cop,
            reference_com: reference.com - to_axis,
            reference_cop: Vector2::new(reference.cop.x - to_axis.x, reference.cop.y - to_axis.y),
            desired_cop: Vector3::new(p0.x + s_des * t.x, y_des, p0.z + s_des * t.z),
            phase: Some(reference.phase),
            steps: reference.steps,
            roll: reference.roll,
        };
        Ok(())
    }
}

fn index(f: Foot) -> usize {
    match f {
        Foot::Left => 0,
        Foot::Right => 1,
    }
}

/// The sole point of foot `f` (as [`WholeBodyIk`] defines it: under the ankle, on the sole plane)
/// in the estimate's world.
fn ik_sole_pose(g: &HumanoidGeometry, est: &StateEstimate, f: usize) -> Se3 {
    let link = g.foot_links[f];
    let h = g.robot.sole(link).map_or(0.0, |s| s.ankle_height);
    let m = &est.foot_pose[f];
    Se3::new(m.rotation, m.act_point(&Vector3::new(0.0, 0.0, -h)))
}
