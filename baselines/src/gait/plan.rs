//! The gait plan behind `geta/CyclicGait-v0`: the env's nominal problem, solved once per
//! configuration and cached, since every env of a batch (and its baseline policy) asks for it.

use super::{optimize, GaitConfig, GaitError, OptimizeOptions};
use env_core::envs::{register_gait_designer, CyclicGaitConfig, GaitPlan};
use std::sync::Mutex;

/// Random starts and seed of the env's plan: the least-energy success among them is the gait.
pub const PLAN_STARTS: usize = 12;
pub const PLAN_SEED: u64 = 0;

/// The plan keeps the contact this fraction of the sole inside the heel and the toe, a margin for
/// the disturbances and model errors the env simulates. 0.1: at 0.25 the least-energy gait of
/// θ̇0^d = 0.4 rad/s, T = 0.2 s is a different gait, and under the chapter's model error (m2 = 80 kg)
/// the walk ends at its first landing; at 0.1 it is the family of the 0.2 rad/s gait, which
/// maintenance keeps for 100 cycles (evals/reports/cyclic_gait.md).
pub const SOLE_MARGIN: f64 = 0.1;

/// The plan's friction coefficient is this fraction of the env's, so that planned impulses stay
/// inside the simulated cones when the model is off.
pub const FRICTION_MARGIN: f64 = 0.7;

/// The gait problem of an env configuration: its nominal model, period, speed, and its sole
/// shortened by [`SOLE_MARGIN`] and friction reduced by [`FRICTION_MARGIN`].
pub fn gait_config(env: &CyclicGaitConfig) -> GaitConfig {
    let mut impact = env.nominal_impact();
    impact.mu *= FRICTION_MARGIN;
    GaitConfig {
        impact,
        period: env.period,
        speed: env.speed,
        heel_length: env.heel_length * (1.0 - SOLE_MARGIN),
        toe_length: env.toe_length * (1.0 - SOLE_MARGIN),
        ..GaitConfig::default()
    }
}

type Key = Vec<u64>;

static CACHE: Mutex<Vec<(Key, GaitPlan)>> = Mutex::new(Vec::new());

fn key(c: &GaitConfig) -> Key {
    let p = c.impact.model;
    let mut k: Key = [
        c.period,
        c.speed,
        c.heel_length,
        c.toe_length,
        c.impact.mu,
        p.m0,
        p.i0,
        p.m1,
        p.i1,
        p.m2,
        p.i2,
        p.r0,
        p.l0,
        p.g,
    ]
    .iter()
    .map(|v| v.to_bits())
    .collect();
    k.push(u64::from(
        c.impact.hip_mass == env_core::sim::models::impact::HipMass::Split,
    ));
    k
}

/// The least-energy cyclic gait of `PLAN_STARTS` seeded starts, with the LQR gain.
pub fn design_plan(env: &CyclicGaitConfig) -> Result<GaitPlan, GaitError> {
    let config = gait_config(env);
    let mut k = key(&config);
    k.push(u64::from(env.approximate_gait));
    if let Some((_, plan)) = CACHE
        .lock()
        .expect("the plan cache is never poisoned")
        .iter()
        .find(|(key, _)| *key == k)
    {
        return Ok(plan.clone());
    }
    let options = OptimizeOptions {
        n_starts: PLAN_STARTS,
        seed: PLAN_SEED,
        ..OptimizeOptions::default()
    };
    let out = optimize(&config, &options)?;
    let least_cost = out
        .states
        .iter()
        .filter(|s| s.violation < 1e-7)
        .min_by(|a, b| a.cost.total_cmp(&b.cost));
    let best = match (out.least_energy(), least_cost) {
        (Some(best), _) => best,
        (None, Some(approx)) if env.approximate_gait => approx,
        _ => {
            return Err(GaitError::NoGait {
                starts: PLAN_STARTS,
                best_cost: least_cost.map_or(f64::INFINITY, |s| s.cost),
            })
        }
    };
    let plan = GaitPlan {
        gain: out.closed_loop.gain,
        initial_state: best.x,
        swing: best.swing,
        cost: best.cost,
    };
    CACHE
        .lock()
        .expect("the plan cache is never poisoned")
        .push((k, plan.clone()));
    Ok(plan)
}

fn designer(env: &CyclicGaitConfig) -> Result<GaitPlan, String> {
    design_plan(env).map_err(|e| e.to_string())
}

/// Lets `env_core::envs::make` build `CyclicGait-v0` with [`design_plan`].
pub fn register_env_designer() {
    register_gait_designer(designer);
}
