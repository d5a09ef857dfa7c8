//! Horizontal push disturbances on the lump mass (simplified models) or the hip (full body).

use crate::env::{require_non_negative, ConfigValue, EnvError};
use crate::rng::Rng;

/// When the push starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PushTime {
    /// At a fixed time after reset (s).
    At(f64),
    /// Uniformly at random in `[lo, hi)` seconds, drawn at each reset.
    Random { lo: f64, hi: f64 },
}

/// `push_force` N for `push_duration` s, starting at `push_time`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PushConfig {
    pub force: f64,
    pub duration: f64,
    pub time: PushTime,
}

impl Default for PushConfig {
    fn default() -> Self {
        // The dissertation's flat-foot test push: 20 N for 100 ms, at a random time.
        PushConfig {
            force: 20.0,
            duration: 0.1,
            time: PushTime::Random { lo: 0.5, hi: 2.0 },
        }
    }
}

impl PushConfig {
    /// Sets a `push_*` kwarg; returns Ok(false) for a name that is not a push field.
    pub fn set(&mut self, key: &str, value: &ConfigValue) -> Result<bool, EnvError> {
        match key {
            "push_force" => {
                self.force = value.as_f64(key)?;
                if !self.force.is_finite() {
                    return Err(EnvError::config(
                        key,
                        format!("must be a finite number (N), got {}", self.force),
                    ));
                }
            }
            "push_duration" => {
                self.duration = value.as_f64(key)?;
                require_non_negative(key, self.duration)?;
            }
            "push_time" => {
                self.time = match value {
                    ConfigValue::Str(s) if s == "random" => match self.time {
                        PushTime::Random { .. } => self.time,
                        PushTime::At(_) => PushConfig::default().time,
                    },
                    ConfigValue::Str(s) => {
                        return Err(EnvError::config(
                            key,
                            format!("must be a time in s or \"random\", got {s:?}"),
                        ))
                    }
                    v => {
                        let t = v.as_f64(key)?;
                        require_non_negative(key, t)?;
                        PushTime::At(t)
                    }
                }
            }
            "push_time_low" | "push_time_high" => {
                let v = value.as_f64(key)?;
                require_non_negative(key, v)?;
                let (mut lo, mut hi) = match self.time {
                    PushTime::Random { lo, hi } => (lo, hi),
                    PushTime::At(_) => (0.5, 2.0),
                };
                if key == "push_time_low" {
                    lo = v;
                } else {
                    hi = v;
                }
                self.time = PushTime::Random { lo, hi };
            }
            _ => return Ok(false),
        }
        Ok(true)
    }

    pub const KEYS: [&'static str; 5] = [
        "push_force",
        "push_duration",
        "push_time",
        "push_time_low",
        "push_time_high",
    ];

    pub fn validate(&self) -> Result<(), EnvError> {
        if let PushTime::Random { lo, hi } = self.time {
            if lo > hi {
                return Err(EnvError::config(
                    "push_time_low",
                    format!("must be <= push_time_high ({hi}), got {lo}"),
                ));
            }
        }
        Ok(())
    }

    /// The start time of this episode's push.
    pub fn draw_start(&self, rng: &mut Rng) -> f64 {
        match self.time {
            PushTime::At(t) => t,
            PushTime::Random { lo, hi } => rng.uniform_in(lo, hi),
        }
    }

    /// The force at time `t` of an episode whose push starts at `start`.
    pub fn force_at(&self, t: f64, start: f64) -> f64 {
        // Half-open window with a small tolerance, so a 100 ms push at 2 ms steps spans exactly 50 steps.
        let eps = 1e-9;
        if t + eps >= start && t + eps < start + self.duration {
            self.force
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_push_lasts_its_duration() {
        let p = PushConfig {
            force: 20.0,
            duration: 0.1,
            time: PushTime::At(1.0),
        };
        let dt = 0.002;
        let steps = (0..2000)
            .filter(|&k| p.force_at(k as f64 * dt, 1.0) != 0.0)
            .count();
        assert_eq!(steps, 50);
    }

    #[test]
    fn bad_push_kwargs_are_named() {
        let mut p = PushConfig::default();
        let e = p
            .set("push_time", &ConfigValue::Str("soon".into()))
            .unwrap_err();
        assert!(e.to_string().contains("push_time"));
        assert!(p.set("push_duration", &ConfigValue::Float(-1.0)).is_err());
        assert!(p.set("push_force", &ConfigValue::Float(f64::NAN)).is_err());
        assert_eq!(p.set("feet", &ConfigValue::Str("flat".into())), Ok(false));
    }
}
