//! [`FullBodyBalance`]: the Ch. 2 controller for a batch of `geta/CylinderBalance-v0` envs.
//!
//! Each control step, per env: parse the observation; measure the COP, the COM and the simplified
//! configuration, and estimate the floating base and the cylinder ([`super::estimate`]); run the
//! sagittal (geta, or for flat feet its I1 → 0 limit, see [`super::geometry`]) and frontal LQR
//! loops; compute the desired COP ((2.12)–(2.15), and x̂₁ of the frontal loop); map it to joint torques by the QP (2.21)–(2.29) or, with
//! `control="position"`, to joint position targets by the PID (2.30). Actions are scaled to the
//! env's [-1, 1]: torques by the URDF efforts, targets by target = mid + a·half_range of the URDF
//! position limits. The posture reference is the pose the env starts in (read at `episode_start`).

use super::config::FullBodyConfig;
use super::estimate::StateEstimate;
use super::geometry::{CylinderParams, HumanoidGeometry, SimplifiedModels};
use super::mapping::{MappingInput, TorqueMapping, CONTACT_ROWS, CYLINDER_NV};
use super::observation::{Observation, PRIVILEGED_OBS_DIM, SENSOR_OBS_DIM};
use super::position::PositionMapping;
use crate::balance::{BalanceConfig, GetaCopModel, LqrBalance};
use crate::control::ControlError;
use env_core::dynamics::Data;
use env_core::model::humanoid::Feet;
use env_core::model::{BASE_NQ, BASE_NV};
use env_core::sim::models::{Frontal, GetaFoot};
use nalgebra::{Rotation3, UnitQuaternion, Vector3};

/// What the env's action means (its `control` kwarg).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    /// τ_j = a_j · effort_j.
    Torque,
    /// target_j = mid_j + a_j · half_range_j.
    Position,
}

impl Control {
    pub fn parse(s: &str) -> Result<Self, ControlError> {
        match s {
            "torque" => Ok(Control::Torque),
            "position" => Ok(Control::Position),
            other => Err(ControlError::InvalidValue {
                name: "control",
                reason: format!("must be \"torque\" or \"position\", got {other:?}"),
            }),
        }
    }
}

/// The env's `observe` kwarg.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ObserveMode {
    Sensors,
    Privileged,
}

impl ObserveMode {
    pub fn parse(s: &str) -> Result<Self, ControlError> {
        match s {
            "sensors" => Ok(ObserveMode::Sensors),
            "privileged" => Ok(ObserveMode::Privileged),
            other => Err(ControlError::InvalidValue {
                name: "observe",
                reason: format!("must be \"sensors\" or \"privileged\", got {other:?}"),
            }),
        }
    }

    pub fn obs_dim(self) -> usize {
        match self {
            ObserveMode::Sensors => SENSOR_OBS_DIM,
            ObserveMode::Privileged => PRIVILEGED_OBS_DIM,
        }
    }
}

/// One env's controller state.
#[derive(Clone, Debug)]
struct EnvState {
    sagittal: LqrBalance,
    frontal: LqrBalance,
    estimate: StateEstimate,
    obs: Observation,
    q_ref: Vec<f64>,
    base_ref: Rotation3<f64>,
    pid: [PositionMapping; 2],
    cop_des: Vector3<f64>,
}

/// The full-body balance controller of each env in a batch.
#[derive(Clone, Debug)]
pub struct FullBodyBalance {
    geometry: HumanoidGeometry,
    cylinder: CylinderParams,
    models: SimplifiedModels,
    config: FullBodyConfig,
    control: Control,
    observe: ObserveMode,
    geta_cop: GetaCopModel,
    mapping: TorqueMapping,
    data: Data,
    envs: Vec<EnvState>,
    y_sagittal: Vec<f64>,
    qdd_des: Vec<f64>,
    rdd_des: Vec<f64>,
    tau: Vec<f64>,
}

impl FullBodyBalance {
    /// The controller for `num_envs` envs made with these kwargs.
    pub fn for_env(
        feet: Feet,
        cylinder_radius: f64,
        cylinder_mass: f64,
        control: Control,
        observe: ObserveMode,
        num_envs: usize,
        config: FullBodyConfig,
    ) -> Result<Self, ControlError> {
        if num_envs == 0 {
            return Err(ControlError::InvalidValue {
                name: "num_envs",
                reason: "must be >= 1, got 0".into(),
            });
        }
        config.validate()?;
        let geometry = HumanoidGeometry::humanoid(feet);
        let cylinder = CylinderParams::solid(cylinder_radius, cylinder_mass)?;
        let models = SimplifiedModels::derive(&geometry, &cylinder, config.gravity);
        // The ankle torque the sole can take with its COP inside cop_margin of the support.
        let half_support = 0.5 * (geometry.support[1] - geometry.support[0]);
        let ankle_torque =
            (geometry.robot.total_mass() * config.gravity * config.cop_margin * half_support).min(
                geometry.effort[geometry.ankle_pitch[0]] + geometry.effort[geometry.ankle_pitch[1]],
            );
        // Flat feet run the flat model's I1 → 0 limit, the geta model on `FLAT_HINGE` (see
        // `super::geometry`): the stiff foot-roll mode is not in the loop.
        let mut c = BalanceConfig::sagittal_geta_default();
        c.dt = config.dt;
        c.u_limit[0] = ankle_torque;
        if models.geta.is_none() {
            c.r.fill_diagonal(config.flat_r);
            c.r_o.fill_diagonal(config.flat_r_o);
        } else if control == Control::Torque {
            c.r.fill_diagonal(config.geta_torque_r);
            // x = [θ0, θ2, l, θ̇0, θ̇2, l̇]: θ̇0 is the cylinder's roll rate.
            c.q[(3, 3)] = config.geta_torque_q_roll_rate;
        }
        let model = GetaFoot::new(models.sagittal, models.sagittal_hinge());
        let sagittal = LqrBalance::geta(&model, &c)?;
        let geta_cop = GetaCopModel::of(&model);
        let frontal = LqrBalance::frontal(&Frontal::new(models.frontal), &config.frontal_loop())?;
        let nj = geometry.num_joints();
        let ankles = [
            geometry.ankle_pitch[0],
            geometry.ankle_pitch[1],
            geometry.ankle_roll[0],
            geometry.ankle_roll[1],
        ];
        let weights = config.mapping_weights(nj, &ankles, &geometry.effort);
        let mapping = TorqueMapping::new(&geometry.robot, cylinder, config.gravity, weights)?;
        let mut estimate = StateEstimate::new(&geometry);
        estimate.assume_sensor_noise(&config, &models, control)?;
        let state = EnvState {
            sagittal: sagittal.clone(),
            frontal,
            estimate,
            obs: Observation::default(),
            q_ref: vec![0.0; nj],
            base_ref: Rotation3::identity(),
            pid: [
                PositionMapping::new(
                    config.pid_sagittal_for(geometry.feet),
                    config.dt,
                    config.pid_feedforward_ramp,
                ),
                PositionMapping::new(config.pid_lateral, config.dt, config.pid_feedforward_ramp),
            ],
            cop_des: Vector3::zeros(),
        };
        let nv = geometry.robot.nv;
        Ok(FullBodyBalance {
            data: Data::new(&geometry.robot),
            y_sagittal: vec![0.0; sagittal.measurement_dim()],
            qdd_des: vec![0.0; nv + CYLINDER_NV],
            rdd_des: vec![0.0; CONTACT_ROWS],
            tau: vec![0.0; nj],
            envs: vec![state; num_envs],
            geometry,
            cylinder,
            models,
            config,
            control,
            observe,
            geta_cop,
            mapping,
        })
    }

    pub fn num_envs(&self) -> usize {
        self.envs.len()
    }

    pub fn obs_dim(&self) -> usize {
        self.observe.obs_dim()
    }

    pub fn action_dim(&self) -> usize {
        self.geometry.num_joints()
    }

    pub fn models(&self) -> &SimplifiedModels {
        &self.models
    }

    pub fn geometry(&self) -> &HumanoidGeometry {
        &self.geometry
    }

    pub fn config(&self) -> &FullBodyConfig {
        &self.config
    }

    /// Env `i`'s measurements and estimates of its last step.
    pub fn estimate(&self, i: usize) -> &StateEstimate {
        &self.envs[i].estimate
    }

    /// Env `i`'s desired COP of its last step (world).
    pub fn desired_cop(&self, i: usize) -> Vector3<f64> {
        self.envs[i].cop_des
    }

    /// Env `i`'s sagittal and frontal loops.
    pub fn loops(&self, i: usize) -> (&LqrBalance, &LqrBalance) {
        (&self.envs[i].sagittal, &self.envs[i].frontal)
    }

    /// One action per env from its observation row; an env whose `episode_start` is true takes its
    /// current pose as the posture reference and restarts its loops at the measured configuration.
    pub fn act(
        &mut self,
        obs: &[f64],
        episode_start: &[bool],
        actions: &mut [f64],
    ) -> Result<(), ControlError> {
        let n = self.envs.len();
        let (od, ad) = (self.obs_dim(), self.action_dim());
        for (name, want, got) in [
            ("obs", n * od, obs.len()),
            ("episode_start", n, episode_start.len()),
            ("actions", n * ad, actions.len()),
        ] {
            if want != got {
                return Err(ControlError::Shape {
                    name,
                    expected: format!("{n} envs x {} values = {want}", want / n),
                    got: (got, 1),
                });
            }
        }
        for i in 0..n {
            self.step_env(
                i,
                &obs[i * od..(i + 1) * od],
                episode_start[i],
                &mut actions[i * ad..(i + 1) * ad],
            )?;
        }
        Ok(())
    }

    fn step_env(
        &mut self,
        i: usize,
        row: &[f64],
        start: bool,
        out: &mut [f64],
    ) -> Result<(), ControlError> {
        let geometry = &self.geometry;
        let cfg = &self.config;
        let r0 = self.cylinder.radius;
        let st = &mut self.envs[i];
        st.obs.parse(row)?;
        let est = &mut st.estimate;
        est.fuse_imu(geometry, &mut self.data, &mut st.obs, start);
        est.measure(
            geometry,
            &self.cylinder,
            self.models.sagittal.l0,
            cfg.min_normal_force,
            &mut self.data,
            &st.obs,
        );
        est.config.sagittal(geometry.feet, &mut self.y_sagittal);
        let l0 = self.models.frontal.l0;
        let mut frontal_y = [est.cop.y, est.com.y];
        est.correct_frontal(&mut frontal_y, l0, start);
        let mid_y = 0.5 * (est.plane_points[0].y + est.plane_points[1].y);
        if start {
            st.q_ref.copy_from_slice(&st.obs.q);
            let q = st.obs.pelvis_quat;
            st.base_ref =
                UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[3], q[0], q[1], q[2]))
                    .to_rotation_matrix();
            let mut x0 = [0.0; 8];
            let k = self.y_sagittal.len();
            x0[..k].copy_from_slice(&self.y_sagittal);
            st.sagittal.reset(Some(&x0[..2 * k]))?;
            let mut x0 = [0.0; 4];
            x0[0] = frontal_y[0];
            x0[1] = ((frontal_y[1] - frontal_y[0]) / l0).asin();
            st.frontal.reset(Some(&x0))?;
        }
        let mut u = [0.0; 2];
        st.sagittal.act(&self.y_sagittal, &mut u)?;
        est.track_pitch_bias(&mut self.y_sagittal, &u, start);
        st.frontal.set_cop_reference(mid_y)?;
        st.frontal.act(&frontal_y, &mut u[..1])?;
        est.track_roll_bias(&frontal_y, l0);
        let roll_rate = (geometry.feet == Feet::Flat).then(|| {
            let k = self.y_sagittal.len();
            st.sagittal.applied_estimate()[k]
        });
        est.estimate_velocity(geometry, &self.cylinder, &mut self.data, &st.obs, roll_rate);

        // Desired COP: sagittal (x, z) from the sagittal loop, lateral from the frontal one.
        let p0 = est.plane.p0;
        let xz = self
            .geta_cop
            .desired_cop_of(&st.sagittal, [p0.x, p0.z])
            .unwrap_or([p0.x, p0.z]);
        // Keep the desired COP where the soles can put it (see `FullBodyConfig::cop_margin`).
        let t = est.plane.tangent();
        let s = (Vector3::new(xz[0], p0.y, xz[1]) - p0).dot(&t);
        let (back, front) = (
            cfg.cop_margin * geometry.support[0],
            cfg.cop_margin * geometry.support[1],
        );
        let s_clamped = s.clamp(back, front);
        let xz = [xz[0] + (s_clamped - s) * t.x, xz[1] + (s_clamped - s) * t.z];
        let y_des = st.frontal.frontal_desired_cop().unwrap_or(mid_y);
        st.cop_des = Vector3::new(xz[0], y_des, xz[1]);

        let nj = geometry.num_joints();
        match self.control {
            Control::Torque => {
                let nv = geometry.robot.nv;
                let (q, v) = (&est.q, &est.v);
                // (2.22) towards the initial pose, zero reference rates.
                let rot = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                    q[6], q[3], q[4], q[5],
                ))
                .to_rotation_matrix();
                let e = (rot.transpose() * st.base_ref).scaled_axis();
                for k in 0..3 {
                    self.qdd_des[k] = -cfg.kd_base * v[k];
                    self.qdd_des[3 + k] = cfg.kp_base * e[k] - cfg.kd_base * v[3 + k];
                }
                for j in 0..nj {
                    self.qdd_des[BASE_NV + j] = cfg.kp_joint * (st.q_ref[j] - q[BASE_NQ + j])
                        - cfg.kd_joint * v[BASE_NV + j];
                }
                // The cylinder follows the sagittal loop's θ̂̈0, rolling.
                let rate = st.sagittal.estimate_rate();
                let theta0_dd = rate[rate.len() / 2];
                self.qdd_des[nv] = r0 * theta0_dd;
                self.qdd_des[nv + 1] = 0.0;
                self.qdd_des[nv + 2] = theta0_dd;
                // Contacts: damp the feet's velocity relative to the cylinder and the floor contact's.
                let cyl = est.cylinder;
                for side in 0..2 {
                    let j = &est.jacobians[side];
                    let ankle = est.foot_pose[side].translation;
                    let vc = cyl.point_velocity(&ankle);
                    for r in 0..6 {
                        let mut t = 0.0;
                        for c in 0..nv {
                            t += j[(r, c)] * v[c];
                        }
                        let base = match r {
                            0..=2 => vc[r],
                            4 => cyl.omega,
                            _ => 0.0,
                        };
                        self.rdd_des[6 * side + r] = -cfg.kd_contact * (t - base);
                    }
                }
                self.rdd_des[12] = -cfg.kd_contact * (cyl.velocity.x - r0 * cyl.omega);
                self.rdd_des[13] = -cfg.kd_contact * cyl.velocity.z;
                let input = MappingInput {
                    q: &est.q,
                    v: &est.v,
                    cylinder: &est.cylinder,
                    foot_links: geometry.foot_links,
                    qdd_des: &self.qdd_des,
                    rdd_des: &self.rdd_des,
                    plane: &est.plane,
                    cop_des: &st.cop_des,
                };
                let y = self
                    .mapping
                    .solve(&geometry.robot, &mut self.data, &input)?;
                for j in 0..nj {
                    let lim = geometry.effort[j];
                    self.tau[j] = y[j].clamp(-lim, lim);
                    out[j] = self.tau[j] / lim;
                }
            }
            Control::Position => {
                let t = est.plane.tangent();
                let s_des = (st.cop_des - p0).dot(&t);
                let s = (est.cop - p0).dot(&t);
                let (lat_des, lat) = (st.cop_des.y - p0.y, est.cop.y - p0.y);
                if start {
                    st.pid[0].reset(s);
                    st.pid[1].reset(lat);
                }
                let pitch = st.pid[0].rotation(s_des, s);
                // A positive roll about +x lifts the foot's left edge, moving the COP right.
                let roll = -st.pid[1].rotation(lat_des, lat);
                for j in 0..nj {
                    let mut target = st.q_ref[j];
                    if geometry.ankle_pitch.contains(&j) {
                        target += pitch;
                    }
                    if geometry.ankle_roll.contains(&j) {
                        target += roll;
                    }
                    let (lo, hi) = (geometry.lower[j], geometry.upper[j]);
                    let (mid, half) = (0.5 * (lo + hi), 0.5 * (hi - lo));
                    out[j] = ((target - mid) / half).clamp(-1.0, 1.0);
                }
            }
        }
        Ok(())
    }

    /// The clipped torques of the last torque-controlled step (of the last env acted on).
    pub fn last_torques(&self) -> &[f64] {
        &self.tau
    }

    /// The torque mapping (its last solve belongs to the last env acted on).
    pub fn mapping(&self) -> &TorqueMapping {
        &self.mapping
    }

    /// The targets q̂̈ (robot and cylinder) and r̂̈ (contacts) of the last torque mapping solve.
    pub fn mapping_targets(&self) -> (&[f64], &[f64]) {
        (&self.qdd_des, &self.rdd_des)
    }
}
