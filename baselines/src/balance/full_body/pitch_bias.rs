//! The IMU's pitch bias, estimated from the sagittal dynamics.
//!
//! A constant error b in the pelvis pitch adds b to the sagittal loop's measured θ0 (the sole
//! inclination; θ2 and l are rotation invariant). The loop then regulates the wrong state: with the
//! geta loop's gains (`FullBodyConfig::geta_torque_r`) its linear closed loop settles at
//! θ0 = −62 b, through a 0.6 rad/s pole, so the env's per-episode bias of 0.005 rad
//! (`sensor_noise=1`) rolls the cylinder by 0.3 rad and the robot falls in 3-5 s. The bias is
//! observable through gravity: a wrong vertical leaves the COM off the cylinder's support, and the
//! model's acceleration then disagrees with the measured motion. So the loop's observer is extended
//! by a constant bias state: z = [x; b], ż = [A 0; 0 0] z + [B; 0] u + w, y = [C e0] z + v, with
//! the steady-state Kalman gain of the augmented system (`crate::control::kalman_gain`). Q_o and
//! R_o on x are the loop's own; the bias gets a random walk of intensity 2σ_b²/T, a Gauss–Markov
//! process of stationary spread σ_b (the env's orientation bias spread) and correlation time T.
//! The controller subtracts b̂ from the pelvis pitch before measuring (see
//! `StateEstimate::fuse_imu`), so the loop, the COP plane and the mapping's gravity all see the
//! corrected vertical.

use crate::control::{kalman_gain, ControlError, DiscreteObserver};
use nalgebra::{DMatrix, DVector};

/// The augmented observer of the sagittal loop's state and the pitch bias.
#[derive(Clone, Debug)]
pub struct PitchBiasObserver {
    observer: DiscreteObserver,
    z: DVector<f64>,
    next: DVector<f64>,
    u: DVector<f64>,
    y: DVector<f64>,
}

impl PitchBiasObserver {
    /// For the loop's model (A, B) with y = q, its observer weights Q_o (n × n) and R_o (k × k),
    /// a bias random-walk intensity `q_bias` (rad² s⁻¹) and period `dt`.
    pub fn new(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        q_o: &DMatrix<f64>,
        r_o: &DMatrix<f64>,
        q_bias: f64,
        dt: f64,
    ) -> Result<Self, ControlError> {
        let n = a.nrows();
        let k = n / 2;
        let m = b.ncols();
        let mut a_z = DMatrix::zeros(n + 1, n + 1);
        a_z.view_mut((0, 0), (n, n)).copy_from(a);
        let mut b_z = DMatrix::zeros(n + 1, m);
        b_z.view_mut((0, 0), (n, m)).copy_from(b);
        let mut c_z = DMatrix::zeros(k, n + 1);
        c_z.view_mut((0, 0), (k, k)).fill_with_identity();
        c_z[(0, n)] = 1.0;
        let mut q_z = DMatrix::zeros(n + 1, n + 1);
        q_z.view_mut((0, 0), (n, n)).copy_from(q_o);
        q_z[(n, n)] = q_bias;
        let f = kalman_gain(&a_z, &c_z, &q_z, r_o)?;
        Ok(PitchBiasObserver {
            observer: DiscreteObserver::new(&a_z, &b_z, &c_z, &f, dt)?,
            z: DVector::zeros(n + 1),
            next: DVector::zeros(n + 1),
            u: DVector::zeros(m),
            y: DVector::zeros(k),
        })
    }

    /// Restarts at the uncorrected measurement `y` with zero rates and the prior bias `bias`.
    pub fn reset(&mut self, y: &[f64], bias: f64) {
        self.z.fill(0.0);
        self.z.rows_mut(0, y.len()).copy_from_slice(y);
        self.z[0] -= bias;
        let n = self.z.len();
        self.z[n - 1] = bias;
    }

    /// One step with the uncorrected measurement `y` (q as measured) and the applied input `u`.
    pub fn update(&mut self, y: &[f64], u: &[f64]) {
        self.y.copy_from_slice(y);
        self.u.copy_from_slice(u);
        self.observer
            .step_into(&self.z, &self.u, &self.y, &mut self.next);
        std::mem::swap(&mut self.z, &mut self.next);
    }

    /// The current bias estimate b̂ (rad).
    pub fn bias(&self) -> f64 {
        self.z[self.z.len() - 1]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::balance::full_body::{CylinderParams, HumanoidGeometry, SimplifiedModels};
    use crate::balance::{BalanceConfig, LqrBalance, DEFAULT_R_O};
    use crate::control::discretize_zoh;
    use env_core::model::humanoid::Feet;
    use env_core::sim::models::{GetaFoot, PlanarModel};

    /// The geta torque loop (the controller's weights) on its own linear model, sampled at 2 ms,
    /// with a constant bias on the measured θ0 and the bias's correlation time `bias_time`: θ0 at
    /// the end of `seconds`, b̂, and the largest |θ0| on the way.
    fn run(bias: f64, correct: bool, seconds: f64, bias_time: f64) -> (f64, f64, f64) {
        let g = HumanoidGeometry::humanoid(Feet::Geta);
        let cyl = CylinderParams::solid(0.254, 157.0).unwrap();
        let models = SimplifiedModels::derive(&g, &cyl, 9.81);
        let model = GetaFoot::new(models.sagittal, models.sagittal_hinge());
        let (a, b) = model.state_space();
        let mut c = BalanceConfig::sagittal_geta_default();
        c.r.fill_diagonal(3e-5);
        c.q[(3, 3)] = 10.0;
        let mut lqr = LqrBalance::geta(&model, &c).unwrap();
        lqr.reset(None).unwrap();
        let q_b = 2.0 * 0.005 * 0.005 / bias_time;
        let r_o = DMatrix::identity(3, 3) * DEFAULT_R_O;
        let mut obs = PitchBiasObserver::new(&a, &b, &c.q_o, &r_o, q_b, c.dt).unwrap();
        obs.reset(&[bias, 0.0, 0.0], 0.0);
        let (phi, gamma) = discretize_zoh(&a, &b, c.dt).unwrap();
        let mut x = DVector::zeros(6);
        let mut u = [0.0; 2];
        let mut b_hat = 0.0;
        let mut peak = 0.0f64;
        for _ in 0..(seconds / c.dt) as usize {
            let raw = [x[0] + bias, x[1], x[2]];
            let y = [raw[0] - if correct { b_hat } else { 0.0 }, raw[1], raw[2]];
            lqr.act(&y, &mut u).unwrap();
            obs.update(&raw, &u);
            b_hat = obs.bias();
            x = &phi * &x + &gamma * DVector::from_row_slice(&u);
            peak = peak.max(x[0].abs());
        }
        (x[0], b_hat, peak)
    }

    /// Without the bias state the loop settles at θ0 ≈ −62 b (the cylinder rolled 0.3 rad for the
    /// env's 0.005 rad spread); with it b̂ converges on b and θ0 on 0 (the bias mode's pole is at
    /// −0.12 rad/s, so after 60 s a twentieth of the −40 b peak remains).
    #[test]
    fn the_bias_state_removes_the_loops_offset_from_a_pitch_bias() {
        let bias = 0.005;
        let (theta0, _, _) = run(bias, false, 60.0, 1.0);
        assert!((theta0 / bias + 62.5).abs() < 1.0, "{}", theta0 / bias);
        let (theta0, b_hat, _) = run(bias, true, 60.0, 1.0);
        assert!(theta0.abs() < 0.1 * bias, "θ0 {theta0}");
        assert!((b_hat - bias).abs() < 0.05 * bias, "b̂ {b_hat}");
    }

    /// The torque default's shorter correlation time (`FullBodyConfig::pitch_bias_time`) learns
    /// the bias with a smaller excursion of the cylinder: a 2σ bias (0.0105 rad, episode 0 of
    /// CylinderBalance-v0 with `sensor_noise=1`) peaks at θ0 = 42 b at T = 1 s and 30 b at 0.1 s.
    #[test]
    fn a_shorter_bias_time_learns_the_bias_with_less_roll() {
        let bias = 0.0105;
        let (_, _, slow) = run(bias, true, 20.0, 1.0);
        let (theta0, b_hat, fast) = run(bias, true, 20.0, 0.1);
        assert!((slow / bias - 42.5).abs() < 1.0, "T = 1 s: {}", slow / bias);
        assert!(
            (fast / bias - 30.1).abs() < 1.0,
            "T = 0.1 s: {}",
            fast / bias
        );
        assert!(theta0.abs() < 0.1 * bias, "θ0 {theta0}");
        assert!((b_hat - bias).abs() < 0.05 * bias, "b̂ {b_hat}");
    }
}
