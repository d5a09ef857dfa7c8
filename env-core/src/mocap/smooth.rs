//! Savitzky-Golay derivatives of a sampled signal: at each sample, the least-squares polynomial
//! (degree [`DEGREE`]) over a window of samples around it, differentiated at the sample.
//!
//! Retargeted joint angles are noisy at the mocap's sample rate (marker jitter through inverse
//! kinematics), and central differences amplify that noise twice: on the shipped clips
//! `|a_ref|` reached 400-870 rad/s², which a tracker turns into torque spikes. A cubic fit over
//! `2m + 1` samples passes the signal's low frequencies (below about `4 f_s / (3.2 (2m + 1))`,
//! ~6 Hz for a 0.2 s window, where human motion lives) and reproduces any cubic exactly. Near
//! the ends the window is shifted inside the clip (an asymmetric fit, as exact for cubics).

use nalgebra::{DMatrix, Vector3};

/// Degree of the local polynomial: cubic, so the second derivative is not biased by the
/// signal's own curvature change.
pub const DEGREE: usize = 3;

/// Weights `w_d[j]` such that `Σ_j w_d[j] y[lo + j]` is the d-th derivative (d = 0, 1, 2) at
/// each sample, for one window placement.
#[derive(Clone, Debug)]
pub struct Window {
    pub lo: usize,
    pub weights: [Vec<f64>; 3],
}

/// The window placements of `n` samples `dt` apart with half-width `half` samples: one per
/// sample. With fewer than two samples the derivatives are zero.
pub fn windows(n: usize, half: usize, dt: f64) -> Vec<Window> {
    let len = (2 * half + 1).min(n);
    let degree = DEGREE.min(len.saturating_sub(1));
    (0..n)
        .map(|k| {
            let lo = k.saturating_sub(half).min(n - len);
            // Vandermonde in sample offsets (not seconds) keeps it well conditioned.
            let a = DMatrix::from_fn(len, degree + 1, |j, p| {
                (lo as f64 + j as f64 - k as f64).powi(p as i32)
            });
            // Rows of the pseudo-inverse (AᵀA)⁻¹Aᵀ give the polynomial's coefficients.
            let ata = a.transpose() * &a;
            let pinv = ata
                .cholesky()
                .map(|c| c.inverse() * a.transpose())
                .unwrap_or_else(|| DMatrix::zeros(degree + 1, len));
            let row = |p: usize, scale: f64| -> Vec<f64> {
                if p > degree {
                    return vec![0.0; len];
                }
                pinv.row(p).iter().map(|w| w * scale).collect()
            };
            Window {
                lo,
                weights: [row(0, 1.0), row(1, 1.0 / dt), row(2, 2.0 / (dt * dt))],
            }
        })
        .collect()
}

impl Window {
    /// The `d`-th derivative of `y` (its samples `y(i)`) at this window's sample.
    pub fn apply(&self, d: usize, y: impl Fn(usize) -> f64) -> f64 {
        self.weights[d]
            .iter()
            .enumerate()
            .map(|(j, w)| w * y(self.lo + j))
            .sum()
    }

    /// As [`Window::apply`] for vector samples.
    pub fn apply_vec(&self, d: usize, y: impl Fn(usize) -> Vector3<f64>) -> Vector3<f64> {
        self.weights[d]
            .iter()
            .enumerate()
            .map(|(j, w)| y(self.lo + j) * *w)
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cubic_is_differentiated_exactly_inside_and_at_the_ends() {
        let dt = 0.01;
        let f = |t: f64| 0.3 - 1.2 * t + 2.0 * t * t - 4.0 * t * t * t;
        let df = |t: f64| -1.2 + 4.0 * t - 12.0 * t * t;
        let ddf = |t: f64| 4.0 - 24.0 * t;
        let ws = windows(40, 6, dt);
        for (k, w) in ws.iter().enumerate() {
            let t = k as f64 * dt;
            let y = |i: usize| f(i as f64 * dt);
            assert!((w.apply(0, y) - f(t)).abs() < 1e-12);
            assert!((w.apply(1, y) - df(t)).abs() < 1e-9, "v at {k}");
            assert!((w.apply(2, y) - ddf(t)).abs() < 1e-7, "a at {k}");
        }
    }

    #[test]
    fn a_noisy_sine_has_its_analytic_derivatives_where_central_differences_do_not() {
        // 60 Hz samples of sin(2π t) with ±1 mrad of deterministic jitter: central differences
        // give |a| errors of ~0.5 · 4 mrad / dt² ≈ 7 rad/s²; the 0.2 s cubic fit stays within
        // a small fraction of the true amplitude (4π² ≈ 39.5 rad/s²).
        let (dt, n) = (1.0 / 60.0, 180);
        let jitter = |i: usize| 1e-3 * if i % 2 == 0 { 1.0 } else { -1.0 };
        let y = |i: usize| (std::f64::consts::TAU * i as f64 * dt).sin() + jitter(i);
        let w = std::f64::consts::TAU;
        let ws = windows(n, 6, dt);
        let (mut worst_v, mut worst_a, mut worst_fd) = (0.0f64, 0.0f64, 0.0f64);
        for k in 6..n - 6 {
            let t = k as f64 * dt;
            worst_v = worst_v.max((ws[k].apply(1, y) - w * (w * t).cos()).abs());
            worst_a = worst_a.max((ws[k].apply(2, y) + w * w * (w * t).sin()).abs());
            let fd = (y(k + 1) - 2.0 * y(k) + y(k - 1)) / (dt * dt);
            worst_fd = worst_fd.max((fd + w * w * (w * t).sin()).abs());
        }
        assert!(worst_v < 0.05, "velocity error {worst_v}");
        assert!(worst_a < 1.5, "acceleration error {worst_a}");
        assert!(worst_fd > 10.0, "central differences error only {worst_fd}");
    }
}
