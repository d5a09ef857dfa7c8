//! Gains and weights of the full-body controller, with documented defaults (MuJoCo-Playground style
//! `default_config`: one struct, every field public, `FullBodyConfig::default()` is the baseline).

use super::mapping::{MappingWeights, CONTACT_ROWS, CYLINDER_NV, WRENCH_UNKNOWNS};
use crate::balance::BalanceConfig;
use crate::control::ControlError;
use env_core::model::humanoid::Feet;
use env_core::model::BASE_NV;

/// The PID of the position mapping (2.30): u = (x_d − x_0) + K_p e + K_i ∫e + K_d ė, and the foot
/// rotation u/R. The print gives no values: these are ours.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PidGains {
    pub kp: f64,
    pub ki: f64,
    pub kd: f64,
    /// The COP-to-rotation ratio R (m/rad).
    pub r: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct FullBodyConfig {
    /// Control period (s): the env's control step. 2 ms = 500 Hz, the dissertation's Ch. 4 rate.
    pub dt: f64,
    pub gravity: f64,
    /// Posture PD (2.22) on the joints towards the episode's initial pose: k_p = 100 s⁻², k_d = 20 s⁻¹
    /// (critically damped, 10 rad/s).
    pub kp_joint: f64,
    pub kd_joint: f64,
    /// The same on the pelvis orientation towards its initial orientation.
    pub kp_base: f64,
    pub kd_base: f64,
    /// Damping of the contact rows' relative velocity, r̂̈ = −k_dc ṙ (s⁻¹).
    pub kd_contact: f64,
    /// W_q on the joints (1), on the ankle pitch and roll joints (1e-2: the COP term, not the posture,
    /// decides their torque), on the pelvis translation (0: the balance decides where the body goes),
    /// on the pelvis orientation (1) and on the cylinder's coordinates (1e-2: it follows the sagittal
    /// loop's θ̂̈0).
    pub w_joint: f64,
    pub w_ankle: f64,
    pub w_base_linear: f64,
    pub w_base_angular: f64,
    pub w_cylinder: f64,
    /// W_c on the feet's acceleration relative to the cylinder (1e3) and on the floor contact (1e3):
    /// the contacts are near-constraints.
    pub w_contact: f64,
    pub w_floor: f64,
    /// W_P on the sagittal and lateral in-plane moments about the desired COP ((N·m)⁻²).
    pub w_cop: [f64; 2],
    /// W_τ = w_tau / τ_max² per joint, W_f = w_force (forces) and w_moment (moments) per component:
    /// small regularisers that pick one solution among the statically indeterminate ones.
    pub w_tau: f64,
    pub w_force: f64,
    pub w_moment: f64,
    /// Flat-foot sagittal loop weights R = flat_r·I and R_o = flat_r_o·I (the loop runs the flat
    /// model's I1 → 0 limit, see `super::geometry`). The observer must be slow: the sole's COP
    /// follows a commanded COP with ~20 ms of rolling lag, and with the geta default R_o = 1e-4
    /// (10 rad/s) the loop fell within 0.3 s on CylinderBalance-v0 (flat, torque, 20 N at 1 s,
    /// seed 1), for every R from 1e-3 to 10; R_o = 1e-3 (5.6 rad/s) held 20 s. R = 0.1.
    pub flat_r: f64,
    pub flat_r_o: f64,
    /// Geta loop weights under torque control: R = geta_torque_r·I and the weight Q on the cylinder's
    /// roll rate θ̇0 (position control keeps the foundation's R = 1e-3 and Q = I, which its PID
    /// gains were tuned with). With the foundation's weights the 40 N push rolls the cylinder to
    /// θ0 ≈ 0.2 rad, where the loop no longer recovers. Measured with `FullBodyBalance` on
    /// CylinderBalance-v0 (geta, torque, sensors, 40 N x 100 ms at a random time, 5 s, see
    /// evals/reports/full_body_push.md): seeds 30-49, R = 1e-3 held 11/20, 1e-4
    /// 17/20, 3e-5 18/20, 1e-5 18/20; at R = 3e-5 the observer's R_o = 1e-5 held 12/20 and 1e-3
    /// 12/20 (default 1e-4: 18/20); Q_θ̇0 = 10 held 18/20 there and, with the simulated robot 10%
    /// heavier (`mass_scale=1.1`, seeds 0-9), 10/10 against 8/10 at Q_θ̇0 = 1. Over 20 s, seeds
    /// 0-99: 93/100 (80/100 before).
    pub geta_torque_r: f64,
    pub geta_torque_q_roll_rate: f64,
    /// Below this normal load (N) the feet have no COP and the measurement falls back to P0.
    pub min_normal_force: f64,
    /// The fraction of the sole's support (`HumanoidGeometry::support`) the desired COP may use,
    /// and with it the sagittal loop's ankle-torque limit m g · cop_margin · (support half-width):
    /// the closed-form mapping has no inequalities, so a desired COP past the tooth edge tips the
    /// foot on the cylinder, which the geta model (feet rigid on the cylinder) cannot see. 1: up to
    /// the edge. The limit uses the controller's model mass, so a heavier robot has support to
    /// spare that a margin below 1 withholds. Measured (100 ms push at a random time, 20 s): at 0.8
    /// (the former default) geta torque with the robot 10% heavier (`mass_scale=1.1`, 40 N, seeds
    /// 0-19) held 8/20, at 0.9 16/20, 0.95 18/20 (8 s), 1 20/20; at 1, seeds 0-99, geta torque
    /// 40 N 100/100 (as at 0.8), flat torque 20 N 100/100 (as), geta position 40 N 99/100 (87 at
    /// 0.8), flat position 20 N 93/100 (94); geta with sensor noise, no push, seeds 0-9: 7/10 at
    /// either.
    pub cop_margin: f64,
    /// Sagittal and lateral PIDs of the position mapping, the sagittal one per feet. The env's
    /// ankle servos (5 × 100 N·m/rad each) shift the static COP by 1000 N·m/rad / 637.6 N =
    /// 1.57 m/rad of both ankles' rotation; the loops run faster than that static inverse.
    /// Geta feet: R = 0.64 m/rad (2.45 × the static gain), and K_i = 40 s⁻¹ removes the COP lag
    /// that otherwise lets the geta loop drift off. With too little K_i the cylinder and the
    /// pelvis rock with a ~5 s period and growing amplitude until the robot falls. Measured on
    /// CylinderBalance-v0 (geta, 40 N x 100 ms at a random time, 20 seeds of 20 s): K_i = 20 held
    /// 16/20 before the rapier root frame fix (688e9ab) and 9/20 after it (falls at 6-8 s), K_i =
    /// 40 and 60 held 20/20; K_i = 10 fell on 8 of 8 seeds in 3-5 s. The flat gains below fail on
    /// geta (0/40).
    /// Flat feet: R = 0.16 m/rad, K_p = 1, K_i = 120 s⁻¹ (9.8 × the static gain: a flat sole rocks
    /// on the cylinder under ankle torque, so its COP follows the servos less than a geta tooth).
    /// At the geta gains a ~1.5 Hz sway of the body and the cylinder grows from the start and the
    /// robot falls at 3-7 s, with or without a push (0/100, 20 N x 100 ms, 20 s). Screens (flat,
    /// 20 N, 20 s, no feedforward ramp): R = 0.32 11/20, 0.24 14/20, 0.16 17/20, 0.1 18/20 at K_i = 40; K_i = 80 or
    /// 120 and K_p = 0.5 or 1 at R = 0.1-0.32 11-20/20; over seeds 0-99 R = 0.16, K_p = 1, K_i =
    /// 120 held 90/100, R = 0.2 90, R = 0.1 with K_p = 0.5 89. A ~0.04 rad/s sway of the cylinder
    /// remains (it does not settle), and the falls come from it at 12-20 s.
    /// Lateral: the print's form with our K_p.
    pub pid_sagittal: PidGains,
    pub pid_sagittal_flat: PidGains,
    pub pid_lateral: PidGains,
    /// Seconds over which both PIDs' feedforward (x_d − x⁰) ramps in at an episode's start. The
    /// joint reset noise (0.005 rad) makes the first desired COP 2 cm off the measured one, and the
    /// full feedforward turned that into ~0.03 rad of ankle pitch at once, which set the cylinder
    /// rocking before the push (with `reset_noise_scale=0` geta held 60/60). Measured (40 N geta /
    /// 20 N flat x 100 ms at a random time in [0.5, 2) s, 20 s, seeds 0-99): 0 s geta 61/100, flat
    /// 90/100; 2 s geta 87/100, flat 94/100; seeds 0-39 geta 27 (0 s), 27 (0.1), 28 (0.3), 32 (1),
    /// 35 (2), 34 (3), 35 (5) of 40.
    pub pid_feedforward_ramp: f64,
    /// The sensor noise the estimator assumes, in units of the env's `sensor_noise` (the levels of
    /// `env_core::sensors::SensorNoise::typical`): it sets the IMU fusion gain (`super::imu`) and
    /// turns on the pitch-bias state (`super::pitch_bias`) and the roll-bias low pass
    /// (`roll_bias_time`). 0 (the default) takes the orientation as sampled. Set it to the env's
    /// `sensor_noise`: on noise-free sensors the bias prior reads the reset's sole inclination as
    /// bias (geta 40 N x 100 ms, seeds 0-19, 20 s: 15/20 at 1, 20/20 at 0); on the noisy env, no
    /// push, 20 s, seeds 0-9: 6/10 at 1, 3/10 at 0.
    pub sensor_noise: f64,
    /// Correlation time T (s) of the pitch bias in its observer (`super::pitch_bias`) under torque
    /// control: the bias is a random walk of intensity 2σ_b²/T, σ_b the assumed orientation bias
    /// spread. A short T learns a large bias before the loop has rolled the cylinder away: on the
    /// loop's linear model a bias b peaks at θ0 = 42 b at T = 1 s and 30 b at 0.1 s. Measured (default
    /// noise, no push, 60 s, seeds 0-29): geta 28/30 at 1 s, 29/30 at 0.1; flat 20/30 and 22/30.
    pub pitch_bias_time: f64,
    /// T under position control. The observer's model takes the loop's input as applied, which
    /// the servos only approach with a lag, so a short T chases that lag: geta (seeds 0-19, as
    /// above) 19/20 at 1 s, 4/20 at 0.1 (flat 10/20 and 13/20).
    pub position_pitch_bias_time: f64,
    /// Spread (rad) of the soles' true inclination at an episode's first step, the prior that
    /// starts the pitch-bias estimate. Over seeds 0-99 of CylinderBalance-v0 (noise-free sensors,
    /// the env's `reset_noise_scale`) the inclination is 0.0005 ± 0.0039 rad on geta feet and
    /// 0.0034 ± 0.0034 rad (RMS 0.0048) on flat feet; 0.005 is the upper end. The earlier 0.0025,
    /// from seeds 0-9, took 83% of a seed's start inclination for bias, and its first desired
    /// COP then set the loop swinging (default noise, no push, 20 s, seeds 0-39: flat 13/40 at
    /// 0.0025, 18/40 at 0.005; geta 27/40 either way).
    pub start_pitch_std: f64,
    /// Time constant τ (s) of the roll-bias estimate (`super::estimate`, `correct_frontal`): a low
    /// pass of the frontal loop's measured pendulum angle, which a standing robot holds at zero
    /// on average. Measured (default noise, no push, 20 s, seeds 0-39, with `start_pitch_std` =
    /// 0.005): without it flat 18/40, geta 27/40; τ = 3 s 22/40 and 30/40; τ = 5 s 21/40 and
    /// 30/40; τ = 1 s 0/20 and 0/20 (seeds 0-19: the low pass then fights the loop).
    pub roll_bias_time: f64,
    /// The frontal LQR's weight on the COP position (Q = diag(q, 1, 1, 1), R = 1e-3; the
    /// foundation's `FrontalBalance` default is 100). The loop holds its pendulum still only at the
    /// true θ = 0, so an error b in the measured θ (the IMU's roll bias, see
    /// `StateEstimate::correct_frontal`) rests the COP where its COP term cancels its θ term: 20 b
    /// from the feet's midpoint at q = 100 (10 cm for the env's 0.005 rad spread), 7.2 b at 1e4.
    /// Measured (default noise, no push, 20 s, seeds 0-39): flat / geta 22/40 and 30/40 at 100,
    /// 29 and 34 at 1e3, 31 and 36 at 3e3, 31 and 36 at 1e4; noise-free pushes at 1e4 (flat 20 N,
    /// geta 40 N, seeds 0-99, 20 s): see `evals/reports/full_body_push.md`.
    pub frontal_q_cop: f64,
}

impl Default for FullBodyConfig {
    fn default() -> Self {
        FullBodyConfig {
            dt: 0.002,
            gravity: 9.81,
            kp_joint: 100.0,
            kd_joint: 20.0,
            kp_base: 100.0,
            kd_base: 20.0,
            kd_contact: 20.0,
            w_joint: 1.0,
            w_ankle: 1e-2,
            w_base_linear: 0.0,
            w_base_angular: 1.0,
            w_cylinder: 1e-2,
            w_contact: 1e3,
            w_floor: 1e3,
            w_cop: [1.0, 1.0],
            w_tau: 1e-4,
            w_force: 1e-8,
            w_moment: 1e-6,
            flat_r: 0.1,
            flat_r_o: 1e-3,
            geta_torque_r: 3e-5,
            geta_torque_q_roll_rate: 10.0,
            min_normal_force: 20.0,
            cop_margin: 1.0,
            pid_sagittal: PidGains {
                kp: 0.5,
                ki: 40.0,
                kd: 0.0,
                r: 0.64,
            },
            pid_sagittal_flat: PidGains {
                kp: 1.0,
                ki: 120.0,
                kd: 0.0,
                r: 0.16,
            },
            pid_lateral: PidGains {
                kp: 0.5,
                ki: 0.0,
                kd: 0.0,
                r: 1.0,
            },
            pid_feedforward_ramp: 2.0,
            sensor_noise: 0.0,
            pitch_bias_time: 0.1,
            position_pitch_bias_time: 1.0,
            start_pitch_std: 0.005,
            roll_bias_time: 5.0,
            frontal_q_cop: 1e4,
        }
    }
}

impl FullBodyConfig {
    /// The sagittal PID of the position mapping for these feet.
    pub fn pid_sagittal_for(&self, feet: Feet) -> PidGains {
        match feet {
            Feet::Flat => self.pid_sagittal_flat,
            Feet::Geta => self.pid_sagittal,
        }
    }

    /// The names [`Self::set`] accepts.
    pub const FIELDS: [&'static str; 44] = [
        "dt",
        "gravity",
        "kp_joint",
        "kd_joint",
        "kp_base",
        "kd_base",
        "kd_contact",
        "w_joint",
        "w_ankle",
        "w_base_linear",
        "w_base_angular",
        "w_cylinder",
        "w_contact",
        "w_floor",
        "w_cop_sagittal",
        "w_cop_lateral",
        "w_tau",
        "w_force",
        "w_moment",
        "flat_r",
        "flat_r_o",
        "geta_torque_r",
        "geta_torque_q_roll_rate",
        "min_normal_force",
        "cop_margin",
        "pid_sagittal_kp",
        "pid_sagittal_ki",
        "pid_sagittal_kd",
        "pid_sagittal_r",
        "pid_sagittal_flat_kp",
        "pid_sagittal_flat_ki",
        "pid_sagittal_flat_kd",
        "pid_sagittal_flat_r",
        "pid_lateral_kp",
        "pid_lateral_ki",
        "pid_lateral_kd",
        "pid_lateral_r",
        "pid_feedforward_ramp",
        "sensor_noise",
        "pitch_bias_time",
        "position_pitch_bias_time",
        "start_pitch_std",
        "roll_bias_time",
        "frontal_q_cop",
    ];

    /// Sets one field by name (the PID gains as `pid_<plane>_<gain>`, W_P as `w_cop_<plane>`);
    /// [`Self::validate`] checks the values.
    pub fn set(&mut self, key: &str, value: f64) -> Result<(), ControlError> {
        let slot = match key {
            "dt" => &mut self.dt,
            "gravity" => &mut self.gravity,
            "kp_joint" => &mut self.kp_joint,
            "kd_joint" => &mut self.kd_joint,
            "kp_base" => &mut self.kp_base,
            "kd_base" => &mut self.kd_base,
            "kd_contact" => &mut self.kd_contact,
            "w_joint" => &mut self.w_joint,
            "w_ankle" => &mut self.w_ankle,
            "w_base_linear" => &mut self.w_base_linear,
            "w_base_angular" => &mut self.w_base_angular,
            "w_cylinder" => &mut self.w_cylinder,
            "w_contact" => &mut self.w_contact,
            "w_floor" => &mut self.w_floor,
            "w_cop_sagittal" => &mut self.w_cop[0],
            "w_cop_lateral" => &mut self.w_cop[1],
            "w_tau" => &mut self.w_tau,
            "w_force" => &mut self.w_force,
            "w_moment" => &mut self.w_moment,
            "flat_r" => &mut self.flat_r,
            "flat_r_o" => &mut self.flat_r_o,
            "geta_torque_r" => &mut self.geta_torque_r,
            "geta_torque_q_roll_rate" => &mut self.geta_torque_q_roll_rate,
            "min_normal_force" => &mut self.min_normal_force,
            "cop_margin" => &mut self.cop_margin,
            "pid_sagittal_kp" => &mut self.pid_sagittal.kp,
            "pid_sagittal_ki" => &mut self.pid_sagittal.ki,
            "pid_sagittal_kd" => &mut self.pid_sagittal.kd,
            "pid_sagittal_r" => &mut self.pid_sagittal.r,
            "pid_sagittal_flat_kp" => &mut self.pid_sagittal_flat.kp,
            "pid_sagittal_flat_ki" => &mut self.pid_sagittal_flat.ki,
            "pid_sagittal_flat_kd" => &mut self.pid_sagittal_flat.kd,
            "pid_sagittal_flat_r" => &mut self.pid_sagittal_flat.r,
            "pid_lateral_kp" => &mut self.pid_lateral.kp,
            "pid_lateral_ki" => &mut self.pid_lateral.ki,
            "pid_lateral_kd" => &mut self.pid_lateral.kd,
            "pid_lateral_r" => &mut self.pid_lateral.r,
            "pid_feedforward_ramp" => &mut self.pid_feedforward_ramp,
            "sensor_noise" => &mut self.sensor_noise,
            "pitch_bias_time" => &mut self.pitch_bias_time,
            "position_pitch_bias_time" => &mut self.position_pitch_bias_time,
            "start_pitch_std" => &mut self.start_pitch_std,
            "roll_bias_time" => &mut self.roll_bias_time,
            "frontal_q_cop" => &mut self.frontal_q_cop,
            _ => {
                return Err(ControlError::InvalidValue {
                    name: "config",
                    reason: format!("unknown key {key:?}; known: {}", Self::FIELDS.join(", ")),
                })
            }
        };
        *slot = value;
        Ok(())
    }

    pub fn validate(&self) -> Result<(), ControlError> {
        let positive = [("dt", self.dt), ("gravity", self.gravity)];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(ControlError::InvalidValue {
                    name,
                    reason: format!("must be finite and > 0, got {v}"),
                });
            }
        }
        let non_negative = [
            ("kp_joint", self.kp_joint),
            ("kd_joint", self.kd_joint),
            ("kp_base", self.kp_base),
            ("kd_base", self.kd_base),
            ("kd_contact", self.kd_contact),
            ("w_joint", self.w_joint),
            ("w_ankle", self.w_ankle),
            ("w_base_linear", self.w_base_linear),
            ("w_base_angular", self.w_base_angular),
            ("w_cylinder", self.w_cylinder),
            ("w_contact", self.w_contact),
            ("w_floor", self.w_floor),
            ("w_cop", self.w_cop[0]),
            ("w_cop", self.w_cop[1]),
            ("w_tau", self.w_tau),
            ("w_force", self.w_force),
            ("w_moment", self.w_moment),
            ("min_normal_force", self.min_normal_force),
            ("geta_torque_q_roll_rate", self.geta_torque_q_roll_rate),
            ("pid_sagittal_kp", self.pid_sagittal.kp),
            ("pid_sagittal_ki", self.pid_sagittal.ki),
            ("pid_sagittal_kd", self.pid_sagittal.kd),
            ("pid_sagittal_flat_kp", self.pid_sagittal_flat.kp),
            ("pid_sagittal_flat_ki", self.pid_sagittal_flat.ki),
            ("pid_sagittal_flat_kd", self.pid_sagittal_flat.kd),
            ("pid_lateral_kp", self.pid_lateral.kp),
            ("pid_lateral_ki", self.pid_lateral.ki),
            ("pid_lateral_kd", self.pid_lateral.kd),
            ("pid_feedforward_ramp", self.pid_feedforward_ramp),
            ("sensor_noise", self.sensor_noise),
            ("start_pitch_std", self.start_pitch_std),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ControlError::InvalidValue {
                    name,
                    reason: format!("must be finite and >= 0, got {v}"),
                });
            }
        }
        for (name, v) in [
            ("w_tau", self.w_tau),
            ("w_force", self.w_force),
            ("w_moment", self.w_moment),
            ("flat_r", self.flat_r),
            ("flat_r_o", self.flat_r_o),
            ("geta_torque_r", self.geta_torque_r),
            ("pitch_bias_time", self.pitch_bias_time),
            ("position_pitch_bias_time", self.position_pitch_bias_time),
            ("roll_bias_time", self.roll_bias_time),
            ("frontal_q_cop", self.frontal_q_cop),
            ("pid_sagittal_r", self.pid_sagittal.r),
            ("pid_sagittal_flat_r", self.pid_sagittal_flat.r),
            ("pid_lateral_r", self.pid_lateral.r),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ControlError::InvalidValue {
                    name,
                    reason: format!("must be finite and > 0, got {v}"),
                });
            }
        }
        if !(self.cop_margin > 0.0 && self.cop_margin <= 1.0) {
            return Err(ControlError::InvalidValue {
                name: "cop_margin",
                reason: format!("must be in (0, 1], got {}", self.cop_margin),
            });
        }
        Ok(())
    }

    /// The frontal loop's LQR settings: the foundation's, at this config's period and COP weight.
    pub fn frontal_loop(&self) -> BalanceConfig {
        let mut c = BalanceConfig::frontal_default();
        c.dt = self.dt;
        c.q[(0, 0)] = self.frontal_q_cop;
        c
    }

    /// The mapping's diagonal weights for a robot with `nj` joints whose ankle pitch and roll joints
    /// are `ankles` and efforts `effort`.
    pub fn mapping_weights(&self, nj: usize, ankles: &[usize], effort: &[f64]) -> MappingWeights {
        let nv = BASE_NV + nj;
        let mut w_q = vec![self.w_joint; nv + CYLINDER_NV];
        w_q[..3].fill(self.w_base_linear);
        w_q[3..6].fill(self.w_base_angular);
        for &j in ankles {
            w_q[BASE_NV + j] = self.w_ankle;
        }
        w_q[nv..].fill(self.w_cylinder);
        let mut w_c = vec![self.w_contact; CONTACT_ROWS];
        w_c[12..].fill(self.w_floor);
        let w_tau = effort
            .iter()
            .map(|e| {
                if e.is_finite() && *e > 0.0 {
                    self.w_tau / (e * e)
                } else {
                    self.w_tau
                }
            })
            .collect();
        let mut w_f = vec![self.w_force; WRENCH_UNKNOWNS];
        for side in 0..2 {
            w_f[6 * side + 3..6 * side + 6].fill(self.w_moment);
        }
        MappingWeights {
            w_q,
            w_c,
            w_cop: self.w_cop,
            w_tau,
            w_f,
        }
    }
}
