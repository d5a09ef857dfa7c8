//! The robot's floating-base state and the cylinder's state, from one observation.
//!
//! # From the sensors only (`observe="sensors"`)
//! The IMU gives the pelvis orientation (fused with the integrated gyro against its noise, see
//! [`super::imu`]) and angular velocity, the encoders the joints, so forward
//! kinematics on our model gives every link relative to the pelvis. What the sensors cannot see —
//! the pelvis position and linear velocity and the cylinder state — follows from these assumptions:
//! * the feet rest on the cylinder and do not slip on it; the cylinder rolls on the floor (z = 0)
//!   without slipping and does not slide along its axis;
//! * its roll angle is the simplified models' θ0 (flat: α − d/r0 from the COP, geta: the foot
//!   inclination α) and it started at x = 0 with θ0 = 0, so its centre is (r0 θ0, ·, r0);
//! * the cylinder centre lies r0 below the sole plane under the contact line (flat: under the
//!   measured COP) or √(r0² − a_t²) below the middle of the tooth plane (geta);
//! * nothing is known laterally, so y is measured from the feet's midpoint (the cylinder's centre
//!   and the feet's midpoint share y = 0).
//!
//! Velocities: the cylinder's roll rate is the feet's pitch rate (geta: the feet turn with it) or
//! the sagittal loop's observer rate θ̂̇0 (flat: the sole also rocks on the cylinder, see
//! [`StateEstimate::estimate_velocity`]). The pelvis linear velocity makes each foot's contact
//! point move with the cylinder's material point under it.
//!
//! # Privileged (`observe="privileged"`)
//! The true pelvis position and velocity and the cylinder's centre, velocities and roll angle
//! (2·atan2(q_y, q_w) of its orientation: the world builds the cylinder with identity orientation,
//! axis along y) replace the estimates above. The simplified models' configuration is still measured
//! from the sensors, as the balance loops would be on the robot.

use super::config::FullBodyConfig;
use super::controller::Control;
use super::cop::{
    measure_configuration, measure_cop, CopPlane, FootWrench, SimplifiedConfiguration,
};
use super::geometry::SimplifiedModels;
use super::geometry::{CylinderParams, HumanoidGeometry};
use super::imu::{fusion_gain, ImuFusion};
use super::observation::Observation;
use super::pitch_bias::PitchBiasObserver;
use crate::balance::DEFAULT_R_O;
use crate::control::ControlError;
use env_core::dynamics::{forward_kinematics, jacobian, Data};
use env_core::model::humanoid::Feet;
use env_core::model::spatial::Se3;
use env_core::model::{BASE_NQ, BASE_NV};
use env_core::sensors::SensorNoise;
use env_core::sim::models::{GetaFoot, PlanarModel};
use nalgebra::{DMatrix, Quaternion, UnitQuaternion, Vector3};

/// The cylinder's planar state: centre (x, z), roll θ about +y, and their rates.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CylinderState {
    pub centre: Vector3<f64>,
    pub theta: f64,
    pub velocity: Vector3<f64>,
    pub omega: f64,
}

impl CylinderState {
    /// Velocity of the cylinder's material point at `p`: v_c + θ̇ e_y × (p − c).
    pub fn point_velocity(&self, p: &Vector3<f64>) -> Vector3<f64> {
        let r = p - self.centre;
        self.velocity + Vector3::new(self.omega * r.z, 0.0, -self.omega * r.x)
    }
}

/// Everything the controller measures or estimates in one step.
#[derive(Clone, Debug)]
pub struct StateEstimate {
    /// Robot configuration and velocity (see `env_core::model` for the layout).
    pub q: Vec<f64>,
    pub v: Vec<f64>,
    pub cylinder: CylinderState,
    /// World pose of each foot link.
    pub foot_pose: [Se3; 2],
    /// Model-ankle projection P0ᵢ on the COP plane and inclination αᵢ of each foot.
    pub plane_points: [Vector3<f64>; 2],
    pub alphas: [f64; 2],
    /// The mean COP plane (2.16).
    pub plane: CopPlane,
    /// Ankle wrenches on the feet, world axes, moments about the ankles.
    pub wrenches: [FootWrench; 2],
    pub cop: Vector3<f64>,
    /// False when the feet carry less than the minimum normal force: `cop` is then P0.
    pub cop_valid: bool,
    pub com: Vector3<f64>,
    pub config: SimplifiedConfiguration,
    /// 6 × nv Jacobians of the ankle points (linear rows first, world axes), after `estimate_velocity`.
    pub jacobians: [DMatrix<f64>; 2],
    /// Contact points used for the velocity estimate.
    contacts: [Vector3<f64>; 2],
    imu: ImuFusion,
    pitch_bias: Option<PitchBiasObserver>,
    /// The pitch bias subtracted this step, and the prior gain on the start inclination.
    bias: f64,
    start_gain: f64,
    /// The roll-bias low pass's gain per step (0: off) and the roll bias subtracted this step.
    roll_gain: f64,
    roll: f64,
}

impl StateEstimate {
    /// The estimator of `geometry`, taking the IMU orientation as measured until
    /// [`Self::assume_sensor_noise`].
    pub fn new(geometry: &HumanoidGeometry) -> Self {
        let r = &geometry.robot;
        StateEstimate {
            q: r.neutral(),
            v: vec![0.0; r.nv],
            cylinder: CylinderState::default(),
            foot_pose: [Se3::identity(); 2],
            plane_points: [Vector3::zeros(); 2],
            alphas: [0.0; 2],
            plane: CopPlane {
                p0: Vector3::zeros(),
                alpha: 0.0,
            },
            wrenches: [FootWrench::default(); 2],
            cop: Vector3::zeros(),
            cop_valid: false,
            com: Vector3::zeros(),
            config: SimplifiedConfiguration::default(),
            jacobians: [DMatrix::zeros(6, r.nv), DMatrix::zeros(6, r.nv)],
            contacts: [Vector3::zeros(); 2],
            imu: ImuFusion::new(1.0, 0.0),
            pitch_bias: None,
            bias: 0.0,
            start_gain: 0.0,
            roll_gain: 0.0,
            roll: 0.0,
        }
    }

    /// Estimates for the sensor noise of `config` (levels of the env's `sensor_noise`): fuses the
    /// IMU (see [`super::imu`]) and, for a noise with an orientation bias, estimates the pitch bias
    /// with the sagittal loop's model of `models` (see [`super::pitch_bias`]) at the bias time of
    /// `control`, and the roll bias (see [`Self::correct_frontal`]).
    pub fn assume_sensor_noise(
        &mut self,
        config: &FullBodyConfig,
        models: &SimplifiedModels,
        control: Control,
    ) -> Result<(), ControlError> {
        let noise = SensorNoise::typical().scaled(config.sensor_noise);
        let gain = fusion_gain(noise.orientation.std, noise.angular_velocity.std, config.dt);
        self.imu = ImuFusion::new(gain, config.dt);
        let s_b = noise.orientation.bias;
        if s_b == 0.0 {
            self.pitch_bias = None;
            self.start_gain = 0.0;
            self.roll_gain = 0.0;
            return Ok(());
        }
        let (a, b) = GetaFoot::new(models.sagittal, models.sagittal_hinge()).state_space();
        let k = a.nrows() / 2;
        // The sagittal loop's own observer weights (see `FullBodyBalance::for_env`).
        let mut q_o = DMatrix::zeros(2 * k, 2 * k);
        q_o.view_mut((k, k), (k, k)).fill_with_identity();
        let r_o = if models.geta.is_none() {
            config.flat_r_o
        } else {
            DEFAULT_R_O
        };
        let bias_time = match control {
            Control::Torque => config.pitch_bias_time,
            Control::Position => config.position_pitch_bias_time,
        };
        let q_bias = 2.0 * s_b * s_b / bias_time;
        self.pitch_bias = Some(PitchBiasObserver::new(
            &a,
            &b,
            &q_o,
            &(DMatrix::identity(k, k) * r_o),
            q_bias,
            config.dt,
        )?);
        // The episode starts with the soles level up to the reset's spread: the first sample's
        // inclination is b + that spread, so the prior mean of b given it is this gain times it.
        let s_0 = config.start_pitch_std;
        self.start_gain = s_b * s_b / (s_b * s_b + s_0 * s_0);
        self.roll_gain = config.dt / config.roll_bias_time;
        Ok(())
    }

    /// The pitch bias subtracted from the pelvis orientation this step (rad).
    pub fn pitch_bias(&self) -> f64 {
        self.bias
    }

    /// The roll bias subtracted from the frontal loop's pendulum angle this step (rad).
    pub fn roll_bias(&self) -> f64 {
        self.roll
    }

    /// Replaces the observation's pelvis orientation by the fused one, less the estimated pitch
    /// bias, before [`Self::measure`]. `start` (an episode's first step) restarts the fusion at the
    /// measured orientation and takes the prior bias from the soles' measured inclination.
    pub fn fuse_imu(
        &mut self,
        geometry: &HumanoidGeometry,
        data: &mut Data,
        obs: &mut Observation,
        start: bool,
    ) {
        if self.pitch_bias.is_none() && self.start_gain == 0.0 && self.imu.is_identity() {
            return;
        }
        let o = obs.pelvis_quat;
        let measured = UnitQuaternion::from_quaternion(Quaternion::new(o[3], o[0], o[1], o[2]));
        let fused = if start {
            self.imu.reset(measured);
            self.q[..3].fill(0.0);
            self.q[3..7].copy_from_slice(&o);
            self.q[BASE_NQ..].copy_from_slice(&obs.q);
            forward_kinematics(&geometry.robot, data, &self.q);
            let mut alpha = 0.0;
            for side in 0..2 {
                let link = &geometry.robot.links[geometry.foot_links[side]];
                let x =
                    data.world_from_body[link.body].rotation * link.placement.rotation.column(0);
                alpha += 0.5 * (-x[2]).atan2(x[0]);
            }
            self.bias = self.start_gain * alpha;
            measured
        } else {
            if let Some(p) = &self.pitch_bias {
                self.bias = p.bias();
            }
            self.imu.update(measured, &obs.gyro)
        };
        let corrected =
            UnitQuaternion::from_scaled_axis(Vector3::new(0.0, -self.bias, 0.0)) * fused;
        obs.pelvis_quat = [corrected.i, corrected.j, corrected.k, corrected.w];
    }

    /// Advances the pitch-bias observer with the sagittal loop's measurement `y` (corrected by
    /// this step's bias) and its applied input `u`; `start` restarts it at `y` and the prior bias.
    pub fn track_pitch_bias(&mut self, y: &mut [f64], u: &[f64], start: bool) {
        let Some(p) = self.pitch_bias.as_mut() else {
            return;
        };
        y[0] += self.bias;
        if start {
            p.reset(y, self.bias);
        }
        p.update(y, u);
        y[0] -= self.bias;
    }

    /// Removes the roll bias from the frontal loop's measurement [y_COP, y_COM]: the COM moves by
    /// l0·b̂ against the COP (`l0` the frontal pendulum's length).
    ///
    /// A roll error b in the pelvis orientation moves the measured COM sideways against the COP by
    /// l0·b, so it adds b to the loop's pendulum angle θ = (y_COM − y_COP)/l0. The frontal LQR
    /// (2.9) holds the pendulum still only at the true θ = 0, so its COP term must cancel its θ
    /// term: on its own linear model the loop rests with the COP 20 b from the feet's midpoint at
    /// the foundation's weights, 10 cm for the env's 0.005 rad spread, against a 10 cm wide sole,
    /// and 7.2 b at `FullBodyConfig::frontal_q_cop` (test
    /// `a_roll_bias_moves_the_frontal_cop_and_its_low_pass_returns_it`). On flat feet with the
    /// env's noise this was the first failure: the desired lateral COP ran out, the mapping put it
    /// partly into the feet's own roll moments, a sole tipped over its edge and its ankle roll ran
    /// past the joint limit. A standing robot keeps its true θ at zero on average, so b̂ is the
    /// measured θ low-passed with time constant `FullBodyConfig::roll_bias_time`. (The model-based
    /// bias state of [`super::pitch_bias`] on the frontal loop learnt the wrong sign on the robot,
    /// whose lateral motion the frontal cart-pendulum does not model closely: seeds 0-19, 20 s,
    /// flat 6/20 and geta 10/20 against 9/20 and 15/20 without it.)
    ///
    /// `start` (an episode's first step) restarts the estimate at zero.
    pub fn correct_frontal(&mut self, y: &mut [f64; 2], l0: f64, start: bool) {
        if start {
            self.roll = 0.0;
        }
        y[1] -= l0 * self.roll;
    }

    /// Advances the roll-bias low pass with the frontal measurement `y` (corrected by this step's
    /// bias, see [`Self::correct_frontal`]).
    pub fn track_roll_bias(&mut self, y: &[f64; 2], l0: f64) {
        let theta = (y[1] - y[0]) / l0 + self.roll;
        self.roll += self.roll_gain * (theta - self.roll);
    }

    /// Positions: pelvis pose, feet, COP, COM, the simplified configuration and the cylinder.
    pub fn measure(
        &mut self,
        geometry: &HumanoidGeometry,
        cylinder: &CylinderParams,
        l0: f64,
        min_normal: f64,
        data: &mut Data,
        obs: &Observation,
    ) {
        let robot = &geometry.robot;
        let base = obs
            .privileged
            .map_or(Vector3::zeros(), |p| p.pelvis_position);
        self.q[..3].copy_from_slice(base.as_slice());
        self.q[3..7].copy_from_slice(&obs.pelvis_quat);
        self.q[BASE_NQ..].copy_from_slice(&obs.q);
        forward_kinematics(robot, data, &self.q);
        for side in 0..2 {
            let link = &robot.links[geometry.foot_links[side]];
            let pose = data.world_from_body[link.body].compose(&link.placement);
            self.foot_pose[side] = pose;
            self.plane_points[side] = pose.act_point(&geometry.plane_point);
            let x = pose.rotation.column(0);
            self.alphas[side] = (-x[2]).atan2(x[0]);
            self.wrenches[side] = FootWrench {
                point: pose.translation,
                force: pose.rotation * obs.ft_force[side],
                moment: pose.rotation * obs.ft_moment[side],
            };
        }
        self.com = com_of(geometry, data);
        self.plane = CopPlane {
            p0: 0.5 * (self.plane_points[0] + self.plane_points[1]),
            alpha: 0.5 * (self.alphas[0] + self.alphas[1]),
        };
        match measure_cop(&self.plane, &self.wrenches, min_normal) {
            Ok(c) => {
                self.cop = c;
                self.cop_valid = true;
            }
            Err(_) => {
                self.cop = self.plane.p0;
                self.cop_valid = false;
            }
        }
        self.config = measure_configuration(
            geometry.feet,
            cylinder.radius,
            l0,
            geometry.h_t,
            &self.plane_points,
            &self.alphas,
            &self.cop,
            &self.com,
        );

        // The cylinder centre relative to the feet, and each foot's contact point on it.
        let r0 = cylinder.radius;
        let depth = (r0 * r0 - geometry.a_t * geometry.a_t).sqrt();
        let mut centre = Vector3::zeros();
        for side in 0..2 {
            let alpha = self.alphas[side];
            let n = Vector3::new(alpha.sin(), 0.0, alpha.cos());
            let t = Vector3::new(alpha.cos(), 0.0, -alpha.sin());
            let p0 = self.plane_points[side];
            let contact = match geometry.feet {
                Feet::Flat => p0 + t * (self.cop - p0).dot(&t),
                Feet::Geta => p0,
            };
            self.contacts[side] = contact;
            centre += 0.5 * (contact - n * depth);
        }
        centre.y = 0.5 * (self.plane_points[0].y + self.plane_points[1].y);
        match obs.privileged {
            Some(p) => {
                let o = p.cylinder_orientation;
                self.cylinder.centre = p.cylinder_centre;
                self.cylinder.theta = 2.0 * o[1].atan2(o[3]);
                self.cylinder.velocity = p.cylinder_velocity;
                self.cylinder.omega = p.cylinder_angular_velocity.y;
            }
            None => {
                let theta = self.config.theta0;
                let absolute = Vector3::new(r0 * theta, 0.0, r0);
                let shift = absolute - centre;
                self.q[0] += shift.x;
                self.q[1] += shift.y;
                self.q[2] += shift.z;
                self.shift(&shift);
                forward_kinematics(robot, data, &self.q);
                self.cylinder.centre = absolute;
                self.cylinder.theta = theta;
            }
        }
    }

    fn shift(&mut self, s: &Vector3<f64>) {
        for side in 0..2 {
            self.foot_pose[side].translation += s;
            self.plane_points[side] += s;
            self.wrenches[side].point += s;
            self.contacts[side] += s;
        }
        self.plane.p0 += s;
        self.cop += s;
        self.com += s;
    }

    /// Velocities, after [`Self::measure`]. Also fills the ankle Jacobians. From the sensors the
    /// cylinder's roll rate is `roll_rate` when given, else the soles' mean pitch rate. Geta feet
    /// turn with the cylinder, so their pitch rate is its roll rate. A flat sole also rocks on it
    /// (θ̇1), and the sagittal loop has no foot-roll state (flat feet run the flat model's I1 → 0
    /// limit, see `super::geometry`), so the controller passes the loop's observer rate θ̂̇0: on flat
    /// feet without noise the soles' pitch rate missed the true roll rate by 0.07 rad/s RMS (0.18
    /// with the env's noise) against a true rate of 0.01-0.02, the observer's by 0.003.
    pub fn estimate_velocity(
        &mut self,
        geometry: &HumanoidGeometry,
        cylinder: &CylinderParams,
        data: &mut Data,
        obs: &Observation,
        roll_rate: Option<f64>,
    ) {
        let robot = &geometry.robot;
        self.v[..3].fill(0.0);
        self.v[3..6].copy_from_slice(obs.gyro.as_slice());
        self.v[BASE_NV..].copy_from_slice(&obs.qd);
        for side in 0..2 {
            let j = jacobian(
                robot,
                data,
                &self.q,
                geometry.foot_links[side],
                &Vector3::zeros(),
            );
            self.jacobians[side].copy_from(j);
        }
        let base_rot = data.world_from_body[0].rotation;
        match obs.privileged {
            Some(p) => {
                let v = base_rot.transpose() * p.pelvis_velocity;
                self.v[..3].copy_from_slice(v.as_slice());
            }
            None => {
                // Foot twists with zero pelvis linear velocity.
                let mut pitch_rate = 0.0;
                let mut twists = [(Vector3::zeros(), Vector3::zeros()); 2];
                for side in 0..2 {
                    let j = &self.jacobians[side];
                    let t: [f64; 6] = std::array::from_fn(|r| {
                        (0..self.v.len()).map(|c| j[(r, c)] * self.v[c]).sum()
                    });
                    twists[side] = (
                        Vector3::new(t[0], t[1], t[2]),
                        Vector3::new(t[3], t[4], t[5]),
                    );
                    pitch_rate += 0.5 * t[4];
                }
                let omega = roll_rate.unwrap_or(pitch_rate);
                self.cylinder.omega = omega;
                self.cylinder.velocity = Vector3::new(cylinder.radius * omega, 0.0, 0.0);
                let mut base_velocity = Vector3::zeros();
                for side in 0..2 {
                    let (lin, ang) = twists[side];
                    let arm = self.contacts[side] - self.foot_pose[side].translation;
                    let point = lin + ang.cross(&arm);
                    base_velocity +=
                        0.5 * (self.cylinder.point_velocity(&self.contacts[side]) - point);
                }
                let v = base_rot.transpose() * base_velocity;
                self.v[..3].copy_from_slice(v.as_slice());
            }
        }
    }
}

/// Whole-body COM after forward kinematics.
fn com_of(geometry: &HumanoidGeometry, data: &Data) -> Vector3<f64> {
    let (mut sum, mut mass) = (Vector3::zeros(), 0.0);
    for (i, b) in geometry.robot.bodies.iter().enumerate() {
        sum += data.world_from_body[i].act_point(&b.inertia.com) * b.inertia.mass;
        mass += b.inertia.mass;
    }
    sum / mass
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::balance::{BalanceConfig, LqrBalance};
    use crate::control::discretize_zoh;
    use env_core::sim::models::Frontal;
    use nalgebra::DVector;

    /// Where the frontal loop rests with a constant error `b` on its measured pendulum angle: the
    /// COP's offset from its reference (plant x and observer x̂, u = −K x̂:
    /// 0 = A x − BK x̂, 0 = FC x + (A − BK − FC) x̂ + F e_θ b; the pendulum upright).
    fn frontal_rest(lqr: &LqrBalance, model: &Frontal, b_roll: f64) -> f64 {
        let (a, b) = model.state_space();
        let (k, f) = (lqr.gain(), lqr.observer_gain());
        let mut c_q = DMatrix::zeros(2, 4);
        c_q.fill_diagonal(1.0);
        let mut m = DMatrix::zeros(8, 8);
        m.view_mut((0, 0), (4, 4)).copy_from(&a);
        m.view_mut((0, 4), (4, 4)).copy_from(&(-&b * k));
        m.view_mut((4, 0), (4, 4)).copy_from(&(f * &c_q));
        m.view_mut((4, 4), (4, 4))
            .copy_from(&(&a - &b * k - f * &c_q));
        let mut rhs = DVector::zeros(8);
        rhs.rows_mut(4, 4).copy_from(&(-f.column(1) * b_roll));
        m.lu().solve(&rhs).unwrap()[0]
    }

    /// The frontal LQR on its own linear model, sampled at 2 ms, with a constant roll bias b on the
    /// measured pendulum angle. Without the correction it rests with the COP 20 b off its reference
    /// at the foundation's weights and 7.2 b at the full-body controller's (`frontal_q_cop`), and
    /// the simulated loop gets there; the low pass brings it back.
    #[test]
    fn a_roll_bias_moves_the_frontal_cop_and_its_low_pass_returns_it() {
        let b_roll = 0.005;
        let geometry = HumanoidGeometry::humanoid(Feet::Flat);
        let cyl = CylinderParams::solid(0.254, 157.0).unwrap();
        let models = SimplifiedModels::derive(&geometry, &cyl, 9.81);
        let model = Frontal::new(models.frontal);
        let l0 = models.frontal.l0;
        let foundation = LqrBalance::frontal(&model, &BalanceConfig::frontal_default()).unwrap();
        let rest = frontal_rest(&foundation, &model, b_roll);
        assert!((rest / b_roll + 20.0).abs() < 0.5, "{}", rest / b_roll);
        let config = FullBodyConfig {
            sensor_noise: 1.0,
            ..FullBodyConfig::default()
        };
        let c = config.frontal_loop();
        let mut lqr = LqrBalance::frontal(&model, &c).unwrap();
        lqr.set_cop_reference(0.0).unwrap();
        let rest = frontal_rest(&lqr, &model, b_roll);
        assert!((rest / b_roll + 7.24).abs() < 0.05, "{}", rest / b_roll);

        let (a, b) = model.state_space();
        let (phi, gamma) = discretize_zoh(&a, &b, c.dt).unwrap();
        let mut run = |correct: bool, seconds: f64| {
            let mut est = StateEstimate::new(&geometry);
            est.assume_sensor_noise(&config, &models, Control::Torque)
                .unwrap();
            lqr.reset(None).unwrap();
            let mut x = DVector::zeros(4);
            let mut u = [0.0];
            for step in 0..(seconds / c.dt) as usize {
                let mut y = [x[0], x[0] + l0 * (x[1] + b_roll)];
                if correct {
                    est.correct_frontal(&mut y, l0, step == 0);
                }
                lqr.act(&y, &mut u).unwrap();
                est.track_roll_bias(&y, l0);
                x = &phi * &x + &gamma * u[0];
            }
            (x, est.roll_bias())
        };
        let (x, _) = run(false, 60.0);
        assert!((x[0] / rest - 1.0).abs() < 1e-3, "{} vs {rest}", x[0]);
        let (x, b_hat) = run(true, 60.0);
        assert!(x[0].abs() < 0.02 * rest.abs(), "y_COP {}", x[0]);
        assert!((b_hat - b_roll).abs() < 0.02 * b_roll, "b̂ {b_hat}");
    }
}
