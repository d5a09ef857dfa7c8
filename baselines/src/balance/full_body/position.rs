//! The Sarcos position mapping (2.30): a PID on the COP error whose output, divided by R, is the
//! feet's rotation from their initial orientation. COP positions are offsets along the COP plane
//! from the model ankles' projection P0, so the law does not depend on where the robot is.
//! The feedforward (x_d − x⁰) ramps in over the episode's first seconds (ours, not the print's):
//! the loops start from a noisy reset, and its first desired COP is centimetres off the measured one.

use super::config::PidGains;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionMapping {
    pub gains: PidGains,
    dt: f64,
    /// x⁰_COP: the COP at the start of the episode.
    initial: f64,
    integral: f64,
    previous_error: Option<f64>,
    /// Seconds over which the feedforward ramps in from 0 (0: at once).
    ramp: f64,
    /// Time since the episode started (s).
    elapsed: f64,
}

impl PositionMapping {
    pub fn new(gains: PidGains, dt: f64, ramp: f64) -> Self {
        PositionMapping {
            gains,
            dt,
            initial: 0.0,
            integral: 0.0,
            previous_error: None,
            ramp,
            elapsed: 0.0,
        }
    }

    /// Starts an episode whose initial COP is `initial`.
    pub fn reset(&mut self, initial: f64) {
        self.rebase(initial);
        self.elapsed = 0.0;
    }

    /// Restarts the PID from the COP `initial` within an episode (a change of support), keeping
    /// the ramp's clock.
    pub fn rebase(&mut self, initial: f64) {
        self.initial = initial;
        self.integral = 0.0;
        self.previous_error = None;
    }

    /// u/R for the desired and measured COP: u = w (x_d − x⁰) + K_p e + K_i ∫e + K_d ė, e = x_d − x,
    /// with the ramp's weight w = min(t / ramp, 1). The derivative is a backward difference (zero on
    /// the first step).
    pub fn rotation(&mut self, desired: f64, measured: f64) -> f64 {
        let e = desired - measured;
        self.integral += e * self.dt;
        let de = self.previous_error.map_or(0.0, |p| (e - p) / self.dt);
        self.previous_error = Some(e);
        let g = &self.gains;
        let w = if self.ramp > 0.0 {
            (self.elapsed / self.ramp).min(1.0)
        } else {
            1.0
        };
        self.elapsed += self.dt;
        let u = w * (desired - self.initial) + g.kp * e + g.ki * self.integral + g.kd * de;
        u / g.r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PURE_FEEDFORWARD: PidGains = PidGains {
        kp: 0.0,
        ki: 0.0,
        kd: 0.0,
        r: 0.5,
    };

    #[test]
    fn the_feedforward_ramps_in_linearly_and_a_rebase_keeps_the_clock() {
        let (dt, ramp) = (0.01, 0.5);
        let mut pid = PositionMapping::new(PURE_FEEDFORWARD, dt, ramp);
        pid.reset(0.01);
        for k in 0..100 {
            let t = k as f64 * dt;
            let want = (t / ramp).min(1.0) * (0.03 - 0.01) / 0.5;
            if k == 30 {
                pid.rebase(0.01);
            }
            assert!((pid.rotation(0.03, 0.0) - want).abs() < 1e-15, "t = {t}");
        }
        pid.reset(0.01);
        assert_eq!(pid.rotation(0.03, 0.0), 0.0);
        let mut at_once = PositionMapping::new(PURE_FEEDFORWARD, dt, 0.0);
        at_once.reset(0.01);
        assert!((at_once.rotation(0.03, 0.0) - 0.04).abs() < 1e-15);
    }
}
