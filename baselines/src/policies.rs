//! Baseline policies that act on a geta env's observations and return its scaled actions, for one
//! env or a whole batch in one call.

use crate::balance::{BalanceConfig, BalancePlane, LqrBalance};
use crate::control::ControlError;
use env_core::env::{ConfigValue, Configure, EnvError};
use env_core::envs::{
    Feet, FrontalBalance, FrontalConfig, Observe, SagittalConfig, SagittalCylinder,
};
use env_core::sim::models::{FlatFoot, Frontal, GetaFoot, PlanarModel};
use nalgebra::DMatrix;
use std::fmt;

#[derive(Clone, Debug, PartialEq)]
pub enum PolicyError {
    Env(EnvError),
    Control(ControlError),
    Shape {
        name: &'static str,
        expected: String,
        got: usize,
    },
    UnsupportedEnv(String),
}

impl fmt::Display for PolicyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PolicyError::Env(e) => e.fmt(f),
            PolicyError::Control(e) => e.fmt(f),
            PolicyError::Shape {
                name,
                expected,
                got,
            } => {
                write!(f, "{name} must have {expected} values, got {got}")
            }
            PolicyError::UnsupportedEnv(id) => write!(
                f,
                "LQRBalance supports {} and {}, got {id:?}",
                SagittalCylinder::ID,
                FrontalBalance::ID
            ),
        }
    }
}

impl std::error::Error for PolicyError {}

impl From<EnvError> for PolicyError {
    fn from(e: EnvError) -> Self {
        PolicyError::Env(e)
    }
}

impl From<ControlError> for PolicyError {
    fn from(e: ControlError) -> Self {
        PolicyError::Control(e)
    }
}

/// Optional overrides of the loop's default weights (see [`BalanceConfig`]).
#[derive(Clone, Debug, Default)]
pub struct Weights {
    pub q: Option<DMatrix<f64>>,
    pub r: Option<DMatrix<f64>>,
    pub q_o: Option<DMatrix<f64>>,
    pub r_o: Option<DMatrix<f64>>,
}

/// How an env's observation holds the loop's measurement y, and what an action of 1 stands for.
#[derive(Clone, Debug)]
enum Interface {
    /// y = q, the first `nq` entries of either observation mode.
    Sagittal { nq: usize, limits: [f64; 2] },
    /// y = [y_COP, y_COM]: given directly (`measured`) or from [y, θ] (`state`).
    Frontal {
        l0: f64,
        measured: bool,
        max_force: f64,
    },
}

/// The observer-based LQR balance loop (spec §2.4, §4) of each env in a batch.
pub struct LqrBalancePolicy {
    loops: Vec<LqrBalance>,
    interface: Interface,
    obs_dim: usize,
    action_dim: usize,
    y: Vec<f64>,
    u: Vec<f64>,
}

impl LqrBalancePolicy {
    /// Builds the loop from the same kwargs as the env `id`, so the controller's model is the env's.
    pub fn for_env(
        id: &str,
        kwargs: &[(String, ConfigValue)],
        num_envs: usize,
        weights: &Weights,
    ) -> Result<Self, PolicyError> {
        if num_envs == 0 {
            return Err(EnvError::config("num_envs", "must be >= 1, got 0").into());
        }
        let (plane, (a, b), mut config, interface, obs_dim, frontal_l0) = match id {
            SagittalCylinder::ID => {
                let c = SagittalConfig::from_kwargs(kwargs)?;
                let (plane, ab) = match c.feet {
                    Feet::Flat => (
                        BalancePlane::SagittalFlat,
                        FlatFoot::new(c.params).state_space(),
                    ),
                    Feet::Geta => (
                        BalancePlane::SagittalGeta,
                        GetaFoot::new(c.params, c.geta).state_space(),
                    ),
                };
                let mut config = BalanceConfig::default_for(plane);
                config.dt = c.dt;
                config.u_limit = vec![c.max_torque, c.max_force];
                let nq = c.nq();
                let obs_dim = if c.observe == Observe::State {
                    2 * nq
                } else {
                    nq
                };
                let interface = Interface::Sagittal {
                    nq,
                    limits: [c.max_torque, c.max_force],
                };
                (plane, ab, config, interface, obs_dim, 0.0)
            }
            FrontalBalance::ID => {
                let c = FrontalConfig::from_kwargs(kwargs)?;
                let plane = BalancePlane::Frontal;
                let mut config = BalanceConfig::default_for(plane);
                config.dt = c.dt;
                config.u_limit = vec![c.max_force];
                let measured = c.observe == Observe::Measured;
                let interface = Interface::Frontal {
                    l0: c.params.l0,
                    measured,
                    max_force: c.max_force,
                };
                let obs_dim = if measured { 2 } else { 4 };
                (
                    plane,
                    Frontal::new(c.params).state_space(),
                    config,
                    interface,
                    obs_dim,
                    c.params.l0,
                )
            }
            _ => return Err(PolicyError::UnsupportedEnv(id.to_string())),
        };
        for (slot, value) in [
            (&mut config.q, &weights.q),
            (&mut config.r, &weights.r),
            (&mut config.q_o, &weights.q_o),
            (&mut config.r_o, &weights.r_o),
        ] {
            if let Some(v) = value {
                *slot = v.clone();
            }
        }
        let first = LqrBalance::new(plane, &a, &b, &config, frontal_l0)?;
        let (ny, nu) = (first.measurement_dim(), first.input_dim());
        Ok(LqrBalancePolicy {
            loops: vec![first; num_envs],
            interface,
            obs_dim,
            action_dim: nu,
            y: vec![0.0; ny],
            u: vec![0.0; nu],
        })
    }

    pub fn num_envs(&self) -> usize {
        self.loops.len()
    }

    /// The loop of env `i` (gains, estimate, last input).
    pub fn controller(&self, i: usize) -> &LqrBalance {
        &self.loops[i]
    }

    /// One action per env from its observation row. An env whose `episode_start` is true starts
    /// its estimate at the measured configuration with zero velocity.
    pub fn act(
        &mut self,
        obs: &[f32],
        episode_start: &[bool],
        actions: &mut [f32],
    ) -> Result<(), PolicyError> {
        let n = self.loops.len();
        let check = |name, expected: usize, got: usize| {
            if expected == got {
                Ok(())
            } else {
                Err(PolicyError::Shape {
                    name,
                    expected: format!("{n} × {}", expected / n),
                    got,
                })
            }
        };
        check("obs", n * self.obs_dim, obs.len())?;
        check("episode_start", n, episode_start.len())?;
        check("actions", n * self.action_dim, actions.len())?;
        for (i, ctrl) in self.loops.iter_mut().enumerate() {
            let row = &obs[i * self.obs_dim..(i + 1) * self.obs_dim];
            measurement(&self.interface, row, &mut self.y);
            if episode_start[i] {
                let mut x0 = vec![0.0; ctrl.state_dim()];
                let k = x0.len() / 2;
                let q0 = ctrl.measurement_map() * nalgebra::DVector::from_column_slice(&self.y);
                x0[..k].copy_from_slice(q0.as_slice());
                ctrl.reset(Some(&x0))?;
            }
            ctrl.act(&self.y, &mut self.u)?;
            let out = &mut actions[i * self.action_dim..(i + 1) * self.action_dim];
            match &self.interface {
                Interface::Sagittal { limits, .. } => {
                    out[0] = (self.u[0] / limits[0]) as f32;
                    out[1] = (self.u[1] / limits[1]) as f32;
                }
                Interface::Frontal { max_force, .. } => out[0] = (self.u[0] / max_force) as f32,
            }
        }
        Ok(())
    }
}

/// The loop's measurement y from one observation row.
fn measurement(interface: &Interface, row: &[f32], y: &mut [f64]) {
    match *interface {
        Interface::Sagittal { nq, .. } => {
            for j in 0..nq {
                y[j] = f64::from(row[j]);
            }
        }
        Interface::Frontal { measured: true, .. } => {
            y[0] = f64::from(row[0]);
            y[1] = f64::from(row[1]);
        }
        Interface::Frontal {
            l0,
            measured: false,
            ..
        } => {
            let (base, theta) = (f64::from(row[0]), f64::from(row[1]));
            y[0] = base;
            y[1] = base + l0 * theta.sin();
        }
    }
}
