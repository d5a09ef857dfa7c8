//! The cyclic gait on the rolling cylinder (dissertation §3.4, spec §7.2-7.4).
//!
//! In single support the flat-foot model runs the LQR loop without observer, so a step is the flow
//! x(t) = e^{(A−BK)t} x0 (3.7) ([`ClosedLoop`]). At t = T the swing foot lands and the collision
//! model (env-core `sim::models::impact`) maps the state to the new support leg. A gait is cyclic when
//! that new state equals the step's initial state: [`optimize`] finds such states (3.35) from random
//! starts, and [`Maintenance`] re-plans the landing once per step under disturbances (3.36)-(3.43).
//!
//! Choices the dissertation leaves open (spec §7.3, §9), all fields of [`GaitConfig`]:
//! - the gain: LQR with Q = I8, R = I2 on the nominal model (the spec's reference numbers);
//! - W_P = I (COM error in m²); the velocity error of (3.31) is unweighted;
//! - the sole: l_h = 0.055 m, l_t = 0.197 m, the sole of `SagittalCylinder-v0` (Ch. 3 gives none);
//! - bounds [A]: the six printed entries on (θ0, θ1, θ2, θ̇0, θ̇1, θ̇2), and |l| ≤ 0.1, |l̇| ≤ 0.5;
//! - the friction coefficient μ = 1 and the split hip mass (see the impact module).

mod config;
mod flow;
mod impulse;
mod lm;
mod maintain;
mod optimize;
mod plan;
mod policy;

pub use config::{GaitConfig, GaitError};
pub use flow::ClosedLoop;
pub use impulse::{solve_impulse_qp, ImpulseSolution};
pub use lm::{LinearConstraints, Method};
pub use maintain::{Maintenance, MaintenanceStep};
pub use optimize::{evaluate, optimize, GaitEvaluation, OptimalState, OptimizeOptions, Optimum};
pub use plan::{design_plan, gait_config, register_env_designer, PLAN_SEED, PLAN_STARTS};
pub use policy::CyclicGaitPolicy;

#[cfg(test)]
mod tests;
