//! The cyclic-gait optimization (3.35): find x_s0 whose step, landing and impact reproduce x_s0.
//!
//! E(x_s0) = e_COM + e_state (3.32): e_COM = ½Δpᵀ W_P Δp (3.26) with Δp = p(θ_sf) − p(θ_s0), and
//! e_state the optimum of the impulse QP (3.31) with the swing leg landing at θ_s0 and the support
//! leg at x_sf = Φ(T) x_s0. Both terms are halves of squared residuals, so the optimizer is a
//! constrained least-squares method ([`super::lm`]). Constraints: (3.33) as the two-sided bound
//! −l_h/r0 ≤ a2(t)ᵀx ≤ l_t/r0 on the grid, (3.34) (a1(T) − e1)ᵀx = θ̇0^d T, and the bounds.

use super::impulse::{best_impulse, ImpulseSolution, CONE_PENALTY};
use super::lm::{check_feasible, minimize, LinearConstraints, LmOptions, Method};
use super::{ClosedLoop, GaitConfig, GaitError};
use env_core::rng::Rng;
use env_core::sim::models::impact::{com_position, FlatState};
use nalgebra::{DVector, SVector, Vector3, Vector4};
use std::time::Instant;

#[derive(Clone, Copy, Debug)]
pub struct OptimizeOptions {
    pub n_starts: usize,
    pub seed: u64,
    pub method: Method,
    pub max_iter: usize,
    /// A start succeeds when it ends with E below this.
    pub success_cost: f64,
}

impl Default for OptimizeOptions {
    fn default() -> Self {
        OptimizeOptions {
            n_starts: 20,
            seed: 0,
            method: Method::Sqp,
            max_iter: 100,
            success_cost: 1e-8,
        }
    }
}

/// E and its parts at one initial state.
#[derive(Clone, Debug)]
pub struct GaitEvaluation {
    pub cost: f64,
    pub e_com: f64,
    pub e_state: f64,
    pub final_state: FlatState,
    pub impulse: ImpulseSolution,
    /// [L_Pᵀ Δp; P q̇ − θ̇_s0; √ρ s] with W_P = L_P L_Pᵀ and the cone slacks s: E = ½‖residual‖².
    pub residual: SVector<f64, 13>,
}

fn theta(x: &FlatState) -> Vector4<f64> {
    x.fixed_rows::<4>(0).into_owned()
}

fn rates(x: &FlatState) -> Vector4<f64> {
    x.fixed_rows::<4>(4).into_owned()
}

/// E(x_s0) of (3.32).
pub fn evaluate(
    cl: &ClosedLoop,
    config: &GaitConfig,
    x: &FlatState,
) -> Result<GaitEvaluation, GaitError> {
    let model = &config.impact.model;
    let final_state = cl.final_state(x);
    let dp = com_position(model, &theta(&final_state)) - com_position(model, &theta(x));
    let l_p = config
        .w_p
        .cholesky()
        .expect("validated positive definite")
        .l();
    let com_residual = l_p.transpose() * dp;
    let (_, impulse) = best_impulse(
        &config.impact,
        &theta(x),
        &final_state,
        &rates(x),
        &Vector4::repeat(1.0),
        |_| None,
    )?;
    let state_residual = impulse.velocity - rates(x);
    let mut residual = SVector::<f64, 13>::zeros();
    residual.fixed_rows_mut::<2>(0).copy_from(&com_residual);
    residual.fixed_rows_mut::<4>(2).copy_from(&state_residual);
    residual
        .fixed_rows_mut::<7>(6)
        .copy_from(&(impulse.slack * CONE_PENALTY.sqrt()));
    let e_com = 0.5 * com_residual.norm_squared();
    let e_state = impulse.cost;
    Ok(GaitEvaluation {
        cost: e_com + e_state,
        e_com,
        e_state,
        final_state,
        impulse,
        residual,
    })
}

/// (3.33) on the grid, (3.34) and the bounds.
pub fn constraints(cl: &ClosedLoop, config: &GaitConfig) -> LinearConstraints<8> {
    let r0 = config.impact.model.r0;
    let mut cons = LinearConstraints::unbounded();
    let mut normal = cl.phi.row(0).transpose();
    normal[0] -= 1.0;
    cons.equalities.push((normal, config.speed * config.period));
    for row in &cl.theta1_rows {
        cons.inequalities.push((*row, config.toe_length / r0));
        cons.inequalities.push((-row, config.heel_length / r0));
    }
    cons.lower = SVector::from_column_slice(&config.lower);
    cons.upper = SVector::from_column_slice(&config.upper);
    cons
}

/// One local optimum of (3.35).
#[derive(Clone, Debug)]
pub struct OptimalState {
    pub x: FlatState,
    pub start: FlatState,
    pub cost: f64,
    pub e_com: f64,
    pub e_state: f64,
    /// ∫₀ᵀ τ² dt of the step ([`ClosedLoop::energy`]).
    pub energy: f64,
    /// The swing leg's pre-impact velocity [α̇_c⁻, θ̇_c2⁻, l̇_c⁻] of the cyclic impact.
    pub swing: Vector3<f64>,
    /// Largest violation of the linear constraints.
    pub violation: f64,
    pub success: bool,
    pub iterations: usize,
    pub evaluations: usize,
    pub seconds: f64,
}

/// Every start's result.
#[derive(Clone, Debug)]
pub struct Optimum {
    pub closed_loop: ClosedLoop,
    pub states: Vec<OptimalState>,
    /// Starts whose residual was undefined (no impulses inside the friction cones) from the start.
    pub failed_starts: usize,
    pub seconds: f64,
}

impl Optimum {
    pub fn successes(&self) -> impl Iterator<Item = &OptimalState> {
        self.states.iter().filter(|s| s.success)
    }

    /// The successful state of least energy.
    pub fn least_energy(&self) -> Option<&OptimalState> {
        self.successes()
            .min_by(|a, b| a.energy.total_cmp(&b.energy))
    }
}

/// Solves (3.35) from `options.n_starts` uniform random starts inside the bounds.
///
/// Returns [`GaitError::Infeasible`] when the linear constraints have no common point (no gait of
/// this period reaches this speed within the bounds and the sole).
pub fn optimize(config: &GaitConfig, options: &OptimizeOptions) -> Result<Optimum, GaitError> {
    let t0 = Instant::now();
    let cl = ClosedLoop::new(config)?;
    let cons = constraints(&cl, config);
    let lm = LmOptions {
        method: options.method,
        max_iter: options.max_iter,
        tol_cost: 1e-24,
        ..LmOptions::default()
    };
    check_feasible(&cons, &SVector::from_column_slice(&config.lower))?;
    let mut rng = Rng::new(options.seed);
    let mut states = Vec::with_capacity(options.n_starts);
    let mut failed_starts = 0;
    for _ in 0..options.n_starts {
        let start = FlatState::from_fn(|i, _| rng.uniform_in(config.lower[i], config.upper[i]));
        let t_start = Instant::now();
        let residual = |x: &FlatState| -> Option<DVector<f64>> {
            evaluate(&cl, config, x)
                .ok()
                .map(|e| DVector::from_column_slice(e.residual.as_slice()))
        };
        let out = match minimize(residual, &start, &cons, &lm) {
            Ok(out) => out,
            Err(_) => {
                failed_starts += 1;
                continue;
            }
        };
        let Ok(eval) = evaluate(&cl, config, &out.x) else {
            failed_starts += 1;
            continue;
        };
        let feasible = out.violation < 1e-7;
        states.push(OptimalState {
            x: out.x,
            start,
            cost: eval.cost,
            e_com: eval.e_com,
            e_state: eval.e_state,
            energy: cl.energy(&out.x),
            swing: eval.impulse.w,
            violation: out.violation,
            success: feasible && eval.cost < options.success_cost,
            iterations: out.iterations,
            evaluations: out.evaluations,
            seconds: t_start.elapsed().as_secs_f64(),
        });
    }
    Ok(Optimum {
        closed_loop: cl,
        states,
        failed_starts,
        seconds: t0.elapsed().as_secs_f64(),
    })
}
