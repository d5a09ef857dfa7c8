//! Pelvis orientation from the IMU: the noisy orientation fused with the integrated gyro.
//!
//! Per axis this is the steady-state Kalman filter of a random walk: the prediction integrates the
//! gyro over the step, x⁻ₖ = x̂ₖ₋₁ ⊕ ωₖΔt, whose error grows by q = (σ_ω Δt)² per step, and the
//! orientation sample corrects it with measurement variance r = σ_θ². The steady prior variance
//! P⁻ solves P⁻² − qP⁻ − qr = 0, so P⁻ = (q + √(q² + 4qr))/2 and the gain is k = P⁻/(P⁻ + r). At the
//! env's `sensor_noise=1` (σ_θ = 0.002 rad, σ_ω = 0.01 rad/s, Δt = 2 ms) k = 0.0100: a time
//! constant of Δt/k = 0.2 s and a posterior std of √(P⁻(1 − k)) = 2.0e-4 rad, a tenth of the raw
//! sample's, without lag (the gyro carries the fast motion). The gyro's bias b leaves a steady error
//! bΔt/k (4e-4 rad at the env's 0.002 rad/s); the orientation's own bias passes through unchanged.
//! With σ_θ = 0 the gain is 1 and the filter returns the measurement.
//!
//! The gyro sample is the pelvis angular velocity after the step, in the pelvis frame; rapier's
//! symplectic Euler integrates the orientation with that velocity, so the prediction is exact for
//! noise-free sensors up to the solver's own integration of the root joint.

use nalgebra::{UnitQuaternion, Vector3};

/// The steady-state gain k of the module doc for orientation noise `orientation_std` (rad), gyro
/// noise `gyro_std` (rad/s) and period `dt` (s). Both stds zero give k = 1 (trust the orientation).
pub fn fusion_gain(orientation_std: f64, gyro_std: f64, dt: f64) -> f64 {
    let r = orientation_std * orientation_std;
    if r == 0.0 {
        return 1.0;
    }
    let q = (gyro_std * dt).powi(2);
    let prior = 0.5 * (q + (q * q + 4.0 * q * r).sqrt());
    prior / (prior + r)
}

/// The fused pelvis orientation of one env.
#[derive(Clone, Debug)]
pub struct ImuFusion {
    gain: f64,
    dt: f64,
    orientation: UnitQuaternion<f64>,
}

impl ImuFusion {
    pub fn new(gain: f64, dt: f64) -> Self {
        ImuFusion {
            gain,
            dt,
            orientation: UnitQuaternion::identity(),
        }
    }

    /// Whether the gain is 1, i.e. the fusion returns the measurement.
    pub fn is_identity(&self) -> bool {
        self.gain == 1.0
    }

    /// Restarts at the measured orientation (the first sample of an episode).
    pub fn reset(&mut self, measured: UnitQuaternion<f64>) {
        self.orientation = measured;
    }

    /// One step: integrate `gyro` (pelvis frame) over dt, then move a fraction k of the way to the
    /// `measured` orientation. Returns the fused orientation (pelvis → world).
    pub fn update(
        &mut self,
        measured: UnitQuaternion<f64>,
        gyro: &Vector3<f64>,
    ) -> UnitQuaternion<f64> {
        let predicted = self.orientation * UnitQuaternion::from_scaled_axis(gyro * self.dt);
        let innovation = (predicted.inverse() * measured).scaled_axis();
        self.orientation = predicted * UnitQuaternion::from_scaled_axis(innovation * self.gain);
        self.orientation
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use env_core::rng::Rng;

    /// The steady-state Kalman gain against the Riccati recursion iterated to convergence, and the
    /// filter's error on a noisy rotation against the posterior std the gain predicts.
    #[test]
    fn fusion_gain_is_the_steady_kalman_gain_and_cuts_the_orientation_noise() {
        let (s_o, s_w, dt) = (0.002, 0.01, 0.002);
        let (q, r) = ((s_w * dt) * (s_w * dt), s_o * s_o);
        let mut p: f64 = r;
        for _ in 0..100_000 {
            let prior = p + q;
            p = prior * r / (prior + r);
        }
        let k_riccati = (p + q) / (p + q + r);
        let k = fusion_gain(s_o, s_w, dt);
        assert!((k - k_riccati).abs() < 1e-9 * k, "{k} vs {k_riccati}");
        assert!((k - 0.0100).abs() < 5e-5, "{k}");
        assert_eq!(fusion_gain(0.0, s_w, dt), 1.0);

        // A pelvis pitching at 1 rad/s ± 2 rad/s sinusoidally: truth from exact integration.
        let mut rng = Rng::new(7);
        let mut f = ImuFusion::new(k, dt);
        let mut truth = UnitQuaternion::identity();
        f.reset(truth);
        let (mut raw2, mut fused2, mut n) = (0.0, 0.0, 0.0);
        for step in 1..20_000 {
            let t = step as f64 * dt;
            let w = Vector3::new(0.3, 1.0 + 2.0 * (3.0 * t).sin(), -0.2);
            truth *= UnitQuaternion::from_scaled_axis(w * dt);
            let noise = Vector3::from_fn(|_, _| s_o * rng.normal());
            let measured = truth * UnitQuaternion::from_scaled_axis(noise);
            let gyro = w + Vector3::from_fn(|_, _| s_w * rng.normal());
            let fused = f.update(measured, &gyro);
            if step > 2_000 {
                raw2 += (truth.inverse() * measured).angle().powi(2);
                fused2 += (truth.inverse() * fused).angle().powi(2);
                n += 1.0;
            }
        }
        // Per axis: raw std s_o, fused √(P⁻(1 − k)); the angle sums three axes.
        let predicted = (3.0 * (p + q) * (1.0 - k)).sqrt();
        let (raw, fused) = ((raw2 / n).sqrt(), (fused2 / n).sqrt());
        assert!((raw / (3f64.sqrt() * s_o) - 1.0).abs() < 0.05, "raw {raw}");
        assert!(
            (fused / predicted - 1.0).abs() < 0.1,
            "fused {fused} vs {predicted}"
        );
        assert!(fused < 0.15 * raw);
    }
}
