//! The environment trait every geta env implements, and the types that cross it.
//!
//! Actions are always scaled to [-1, 1]: an env documents the physical limit that 1 stands for.
//! Observations are written as f32 into caller-owned buffers, so a batch of envs can write straight
//! into one numpy array. Scalar info terms have fixed names per env (in [`EnvSpec::info_keys`]), so a
//! batch's infos are arrays too.

use std::fmt;

/// Static facts about an env: sizes, bounds, the control step and the names of its info terms.
#[derive(Clone, Debug)]
pub struct EnvSpec {
    pub id: &'static str,
    pub obs_low: Vec<f32>,
    pub obs_high: Vec<f32>,
    pub action_dim: usize,
    /// Control step in seconds (one `step` call).
    pub dt: f64,
    /// Names of the values `Env::info` writes, in order.
    pub info_keys: Vec<&'static str>,
    /// The default camera preset of `render`, and its distance from the tracked point (m).
    pub view: crate::render::View,
    pub camera_distance: f64,
}

impl EnvSpec {
    pub fn obs_dim(&self) -> usize {
        self.obs_low.len()
    }
}

/// What one step returns besides the observation and the info terms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutcome {
    pub reward: f64,
    pub terminated: bool,
    pub truncated: bool,
}

/// A configuration value as it comes from Python kwargs.
#[derive(Clone, Debug, PartialEq)]
pub enum ConfigValue {
    Float(f64),
    Int(i64),
    Bool(bool),
    Str(String),
}

impl ConfigValue {
    pub fn as_f64(&self, field: &str) -> Result<f64, EnvError> {
        match self {
            ConfigValue::Float(v) => Ok(*v),
            ConfigValue::Int(v) => Ok(*v as f64),
            _ => Err(EnvError::config(
                field,
                format!("must be a number, got {self}"),
            )),
        }
    }

    pub fn as_str(&self, field: &str) -> Result<&str, EnvError> {
        match self {
            ConfigValue::Str(s) => Ok(s),
            _ => Err(EnvError::config(
                field,
                format!("must be a string, got {self}"),
            )),
        }
    }

    pub fn as_bool(&self, field: &str) -> Result<bool, EnvError> {
        match self {
            ConfigValue::Bool(b) => Ok(*b),
            _ => Err(EnvError::config(
                field,
                format!("must be True or False, got {self}"),
            )),
        }
    }
}

impl fmt::Display for ConfigValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ConfigValue::Float(v) => write!(f, "{v}"),
            ConfigValue::Int(v) => write!(f, "{v}"),
            ConfigValue::Bool(v) => write!(f, "{v}"),
            ConfigValue::Str(s) => write!(f, "{s:?}"),
        }
    }
}

/// Errors an env reports; the Python layer raises them as `ValueError` with the same message.
#[derive(Clone, Debug, PartialEq)]
pub enum EnvError {
    ActionShape {
        expected: usize,
        got: usize,
    },
    InvalidAction {
        index: usize,
        value: f64,
    },
    InvalidConfig {
        field: String,
        reason: String,
    },
    UnknownKwarg {
        name: String,
        known: Vec<&'static str>,
    },
    /// The env cannot step: it was never reset, or its episode ended.
    NeedsReset {
        reason: &'static str,
    },
}

impl EnvError {
    pub fn config(field: &str, reason: impl Into<String>) -> Self {
        EnvError::InvalidConfig {
            field: field.to_string(),
            reason: reason.into(),
        }
    }
}

impl fmt::Display for EnvError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EnvError::ActionShape { expected, got } => {
                write!(f, "action must have shape ({expected},), got {got} values")
            }
            EnvError::InvalidAction { index, value } => {
                write!(f, "action[{index}] = {value} is not finite; actions must be finite numbers in [-1, 1]")
            }
            EnvError::InvalidConfig { field, reason } => write!(f, "invalid {field}: {reason}"),
            EnvError::UnknownKwarg { name, known } => {
                write!(
                    f,
                    "unknown keyword argument {name:?}; known: {}",
                    known.join(", ")
                )
            }
            EnvError::NeedsReset { reason } => write!(f, "{reason}; call reset() first"),
        }
    }
}

impl std::error::Error for EnvError {}

/// Where an env's episode stands. Every env keeps one, so that a `step` outside a running episode is
/// a `NeedsReset` error rather than a step from a stale or missing state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Episode {
    NotStarted,
    Running,
    Terminated,
    Truncated,
    Diverged,
}

impl Episode {
    /// `Ok` while the episode runs; otherwise the error saying why `reset` must come first.
    pub fn ensure_running(self) -> Result<(), EnvError> {
        let reason = match self {
            Episode::Running => return Ok(()),
            Episode::NotStarted => "step() called before reset()",
            Episode::Terminated | Episode::Truncated | Episode::Diverged => "the episode has ended",
        };
        Err(EnvError::NeedsReset { reason })
    }
}

/// Checks an action's length and finiteness, and clips it to [-1, 1] into `out`.
pub fn validate_action(action: &[f64], out: &mut [f64]) -> Result<(), EnvError> {
    if action.len() != out.len() {
        return Err(EnvError::ActionShape {
            expected: out.len(),
            got: action.len(),
        });
    }
    for (index, (&a, o)) in action.iter().zip(out.iter_mut()).enumerate() {
        if !a.is_finite() {
            return Err(EnvError::InvalidAction { index, value: a });
        }
        *o = a.clamp(-1.0, 1.0);
    }
    Ok(())
}

/// A configuration struct that Python kwargs map onto by name.
pub trait Configure: Default {
    /// The accepted kwarg names, for error messages and documentation.
    const KEYS: &'static [&'static str];
    /// Sets one field; an unknown name is an [`EnvError::UnknownKwarg`].
    fn set(&mut self, key: &str, value: &ConfigValue) -> Result<(), EnvError>;
    /// Checks the whole configuration once all fields are set.
    fn validate(&self) -> Result<(), EnvError>;

    /// Builds a validated configuration from `(name, value)` pairs over the defaults.
    fn from_kwargs(kwargs: &[(String, ConfigValue)]) -> Result<Self, EnvError> {
        let mut c = Self::default();
        for (k, v) in kwargs {
            c.set(k, v)?;
        }
        c.validate()?;
        Ok(c)
    }

    fn unknown(key: &str) -> EnvError {
        EnvError::UnknownKwarg {
            name: key.to_string(),
            known: Self::KEYS.to_vec(),
        }
    }
}

/// Rejects a non-finite or non-positive physical parameter.
pub fn require_positive(field: &str, v: f64) -> Result<(), EnvError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(EnvError::config(
            field,
            format!("must be a finite number > 0, got {v}"),
        ))
    }
}

/// Rejects a non-finite or negative parameter.
pub fn require_non_negative(field: &str, v: f64) -> Result<(), EnvError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(EnvError::config(
            field,
            format!("must be a finite number >= 0, got {v}"),
        ))
    }
}

/// A geta environment: the Rust side of one gymnasium env.
pub trait Env: Send + Sync {
    fn spec(&self) -> &EnvSpec;
    /// Starts an episode. `None` keeps the env's random stream going (gymnasium's semantics).
    fn reset(&mut self, seed: Option<u64>) -> Result<(), EnvError>;
    /// Applies one action (already scaled to [-1, 1]). A diverging simulation ends the episode with
    /// `truncated = true` and the info term `diverged = 1`.
    fn step(&mut self, action: &[f64]) -> Result<StepOutcome, EnvError>;
    /// Writes the observation into `out` (length `spec().obs_dim()`).
    fn observe(&self, out: &mut [f32]);
    /// Writes the info terms into `out`, in the order of `spec().info_keys`.
    fn info(&self, out: &mut [f64]);
    /// Draws the current state into `scene` (cleared by the caller) and returns the point the
    /// camera tracks.
    fn draw(&self, scene: &mut crate::render::Scene) -> nalgebra::Point3<f64>;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn action_validation_names_the_problem() {
        let mut out = [0.0; 2];
        assert_eq!(
            validate_action(&[0.0], &mut out),
            Err(EnvError::ActionShape {
                expected: 2,
                got: 1
            })
        );
        let e = validate_action(&[0.0, f64::NAN], &mut out).unwrap_err();
        assert!(matches!(e, EnvError::InvalidAction { index: 1, .. }));
        assert!(e.to_string().contains("action[1]"));
        assert!(validate_action(&[f64::INFINITY, 0.0], &mut out).is_err());
        validate_action(&[3.0, -0.5], &mut out).unwrap();
        assert_eq!(out, [1.0, -0.5]);
    }
}
