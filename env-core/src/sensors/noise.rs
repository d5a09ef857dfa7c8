//! Sensor noise: white Gaussian noise on every sample plus a constant bias drawn at each reset, both
//! from the env's seeded [`Rng`].

use crate::env::{require_non_negative, EnvError};
use crate::rng::Rng;

/// Standard deviations of one sensor channel's noise.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NoiseSpec {
    /// Per-sample white noise.
    pub std: f64,
    /// Spread of the constant bias drawn per episode (each component ~ N(0, bias²)).
    pub bias: f64,
}

impl NoiseSpec {
    pub const NONE: NoiseSpec = NoiseSpec {
        std: 0.0,
        bias: 0.0,
    };

    pub fn scaled(&self, s: f64) -> NoiseSpec {
        NoiseSpec {
            std: self.std * s,
            bias: self.bias * s,
        }
    }

    pub fn validate(&self, field: &str) -> Result<(), EnvError> {
        require_non_negative(&format!("{field}.std"), self.std)?;
        require_non_negative(&format!("{field}.bias"), self.bias)
    }
}

/// A noisy channel of `N` components: its spec and the current episode's bias.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Channel<const N: usize> {
    pub spec: NoiseSpec,
    bias: [f64; N],
}

impl<const N: usize> Channel<N> {
    pub fn new(spec: NoiseSpec) -> Self {
        Channel {
            spec,
            bias: [0.0; N],
        }
    }

    /// Draws this episode's bias (no draw for a zero spread, so noise-free sensors leave the random
    /// stream untouched).
    pub fn reset(&mut self, rng: &mut Rng) {
        for b in &mut self.bias {
            *b = if self.spec.bias > 0.0 {
                self.spec.bias * rng.normal()
            } else {
                0.0
            };
        }
    }

    /// Adds bias and fresh white noise to `value`.
    pub fn corrupt(&self, value: &mut [f64; N], rng: &mut Rng) {
        for (v, b) in value.iter_mut().zip(&self.bias) {
            *v += b;
            if self.spec.std > 0.0 {
                *v += self.spec.std * rng.normal();
            }
        }
    }

    pub fn bias(&self) -> &[f64; N] {
        &self.bias
    }
}

/// A noisy channel whose size is known at run time (joint encoders).
#[derive(Clone, Debug, PartialEq)]
pub struct VecChannel {
    pub spec: NoiseSpec,
    bias: Vec<f64>,
}

impl VecChannel {
    pub fn new(spec: NoiseSpec, n: usize) -> Self {
        VecChannel {
            spec,
            bias: vec![0.0; n],
        }
    }

    pub fn reset(&mut self, rng: &mut Rng) {
        for b in &mut self.bias {
            *b = if self.spec.bias > 0.0 {
                self.spec.bias * rng.normal()
            } else {
                0.0
            };
        }
    }

    pub fn corrupt(&self, value: &mut [f64], rng: &mut Rng) {
        for (v, b) in value.iter_mut().zip(&self.bias) {
            *v += b;
            if self.spec.std > 0.0 {
                *v += self.spec.std * rng.normal();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bias_is_constant_within_an_episode_and_noise_has_its_spread() {
        let mut rng = Rng::new(3);
        let mut c = Channel::<1>::new(NoiseSpec {
            std: 0.5,
            bias: 2.0,
        });
        c.reset(&mut rng);
        let b = c.bias()[0];
        assert!(b != 0.0);
        let n = 20_000;
        let (mut s, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let mut v = [0.0];
            c.corrupt(&mut v, &mut rng);
            s += v[0];
            s2 += (v[0] - b) * (v[0] - b);
        }
        let n = n as f64;
        // Standard error of the mean 0.5/sqrt(n) = 3.5e-3.
        assert!((s / n - b).abs() < 0.02);
        assert!(((s2 / n).sqrt() - 0.5).abs() < 0.02);
        let mut quiet = Channel::<3>::new(NoiseSpec::NONE);
        let before = rng.clone().next_u64();
        quiet.reset(&mut rng);
        let mut v = [1.0, 2.0, 3.0];
        quiet.corrupt(&mut v, &mut rng);
        assert_eq!(v, [1.0, 2.0, 3.0]);
        assert_eq!(rng.next_u64(), before, "noise-free channels draw nothing");
    }
}
