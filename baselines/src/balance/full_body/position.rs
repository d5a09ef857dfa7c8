//! The Sarcos position mapping (2.30): a PID on the COP error whose output, divided by R, is the
//! feet's rotation from their initial orientation. COP positions are offsets along the COP plane
//! from the model ankles' projection P0, so the law does not depend on where the robot is.

use super::config::PidGains;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionMapping {
    pub gains: PidGains,
    dt: f64,
    /// x⁰_COP: the COP at the start of the episode.
    initial: f64,
    integral: f64,
    previous_error: Option<f64>,
}

impl PositionMapping {
    pub fn new(gains: PidGains, dt: f64) -> Self {
        PositionMapping {
            gains,
            dt,
            initial: 0.0,
            integral: 0.0,
            previous_error: None,
        }
    }

    /// Starts an episode whose initial COP is `initial`.
    pub fn reset(&mut self, initial: f64) {
        self.initial = initial;
        self.integral = 0.0;
        self.previous_error = None;
    }

    /// u/R for the desired and measured COP: u = (x_d − x⁰) + K_p e + K_i ∫e + K_d ė, e = x_d − x.
    /// The derivative is a backward difference (zero on the first step).
    pub fn rotation(&mut self, desired: f64, measured: f64) -> f64 {
        let e = desired - measured;
        self.integral += e * self.dt;
        let de = self.previous_error.map_or(0.0, |p| (e - p) / self.dt);
        self.previous_error = Some(e);
        let g = &self.gains;
        let u = (desired - self.initial) + g.kp * e + g.ki * self.integral + g.kd * de;
        u / g.r
    }
}
