//! Gait maintenance (3.36)-(3.43), once per step: where the swing foot lands and how fast the swing
//! leg must move before the impact, so that the next step heads back to the planned gait.
//!
//! 1. IK (3.37): the landing configuration θ_c0 whose COM is the actual p_sf, nearest θ_s0.
//! 2. The collision model with the swing leg at θ_c0 and the support leg at the actual x_sf.
//! 3. (3.43): over the swing velocity w (the null space of Q), minimize
//!    ½‖p(x_cf) − p̄‖²_{W_p} + ½‖P q̇ − θ̄̇‖²_{W_s} with x_cf = Φ(T)[θ_c0; P q̇] (3.40),
//!    p̄ = (1 − k_p) p_sf + k_p p*, θ̄̇ = (1 − k_s) θ̇_s0 + k_s θ̇*, subject to the speed row (3.38)
//!    a12ᵀ P q̇ = θ̇0^d T − (a11 − e1)ᵀ θ_c0 and the friction cones: a smooth NLP in w ∈ ℝ³ with one
//!    equality, solved by the constrained Gauss–Newton of [`super::lm`] from the QP (3.31) solution.
//!
//! [`Maintenance::plan`] takes the right side of the speed row as the next step's roll: θ̇0^d T in
//! (3.38); the policy's roll feedback ([`super::CyclicGaitPolicy`]) passes a corrected one.

use super::impulse::{best_impulse, FRICTION_TOL};
use super::lm::{minimize, LinearConstraints, LmOptions};
use super::{ClosedLoop, GaitConfig, GaitError};
use env_core::sim::models::impact::{
    com_position, landing_configuration, FlatState, Impact, ImpactModel,
};
use nalgebra::{DVector, Matrix2, RowVector3, Vector2, Vector3, Vector4};

/// IK tolerance on the configuration step (3.37).
pub const IK_TOL: f64 = 1e-12;

#[derive(Clone, Debug)]
pub struct Maintenance {
    pub config: GaitConfig,
    pub closed_loop: ClosedLoop,
    /// The planned optimal state x* and its COM p*.
    pub target: FlatState,
    pub target_com: Vector2<f64>,
    pub k_p: f64,
    pub k_s: f64,
    pub w_p: Matrix2<f64>,
    pub w_s: Vector4<f64>,
}

/// One step's plan.
#[derive(Clone, Debug)]
pub struct MaintenanceStep {
    pub theta_c: Vector4<f64>,
    /// The swing leg's pre-impact velocity [α̇_c⁻, θ̇_c2⁻, l̇_c⁻].
    pub swing: Vector3<f64>,
    pub impact: Impact,
    /// e_COM + e_state of (3.43) at the solution.
    pub cost: f64,
}

fn theta(x: &FlatState) -> Vector4<f64> {
    x.fixed_rows::<4>(0).into_owned()
}

impl Maintenance {
    pub fn new(
        config: &GaitConfig,
        target: &FlatState,
        k_p: f64,
        k_s: f64,
    ) -> Result<Self, GaitError> {
        for (name, k) in [("k_p", k_p), ("k_s", k_s)] {
            if !(0.0..=1.0).contains(&k) {
                return Err(env_core::env::EnvError::config(
                    name,
                    format!("must be in [0, 1], got {k}"),
                )
                .into());
            }
        }
        let closed_loop = ClosedLoop::new(config)?;
        Ok(Maintenance {
            config: config.clone(),
            closed_loop,
            target: *target,
            target_com: com_position(&config.impact.model, &theta(target)),
            k_p,
            k_s,
            w_p: config.w_p,
            w_s: Vector4::repeat(1.0),
        })
    }

    /// The roll θ̇0^d T that (3.38) asks of every step.
    pub fn step_roll(&self) -> f64 {
        self.config.speed * self.config.period
    }

    /// The cylinder roll (a1(T) − e1)ᵀ x0 of a step from x0 under the nominal flow (3.7).
    pub fn nominal_roll(&self, x0: &FlatState) -> f64 {
        self.closed_loop.phi.row(0).transpose().dot(x0) - x0[0]
    }

    /// The landing and swing velocity for the actual pre-impact state `x_sf` of a step that started
    /// at `x_s0`, such that the next step rolls the cylinder by `roll` under the nominal model
    /// ((3.38) has `roll` = [`Self::step_roll`]).
    pub fn plan(
        &self,
        x_sf: &FlatState,
        x_s0: &FlatState,
        roll: f64,
    ) -> Result<MaintenanceStep, GaitError> {
        let model = &self.config.impact.model;
        let p_sf = com_position(model, &theta(x_sf));
        let theta_c = landing_configuration(model, &p_sf, &theta(x_s0), IK_TOL)?;

        // (3.38) on w: a12ᵀ P (q_p + Z w) = roll − (a11 − e1)ᵀ θ_c0.
        let a1 = self.closed_loop.phi.row(0).transpose();
        let (mut a11, a12) = (
            a1.fixed_rows::<4>(0).into_owned(),
            a1.fixed_rows::<4>(4).into_owned(),
        );
        a11[0] -= 1.0;
        let rhs = roll - a11.dot(&theta_c);
        let speed_row = |m: &ImpactModel| -> Option<(RowVector3<f64>, f64)> {
            let e: RowVector3<f64> = a12.transpose() * m.selector * m.null_basis;
            Some((e, rhs - a12.dot(&(m.selector * m.particular))))
        };

        let p_bar = p_sf * (1.0 - self.k_p) + self.target_com * self.k_p;
        let rates_s0 = x_s0.fixed_rows::<4>(4).into_owned();
        let rates_star = self.target.fixed_rows::<4>(4).into_owned();
        let rate_bar = rates_s0 * (1.0 - self.k_s) + rates_star * self.k_s;

        let (impact, start) = best_impulse(
            &self.config.impact,
            &theta_c,
            x_sf,
            &rate_bar,
            &self.w_s,
            speed_row,
        )?;
        let (e, c) = speed_row(&impact).expect("always a row");
        let l_p = self
            .w_p
            .cholesky()
            .expect("validated positive definite")
            .l();
        let s_s = self.w_s.map(f64::sqrt);
        let phi = self.closed_loop.phi;
        let residual = |w: &Vector3<f64>| -> Option<DVector<f64>> {
            let rates = impact.selector * impact.velocities(w);
            let mut x0 = FlatState::zeros();
            x0.fixed_rows_mut::<4>(0).copy_from(&theta_c);
            x0.fixed_rows_mut::<4>(4).copy_from(&rates);
            let x_cf = phi * x0;
            let dp = l_p.transpose() * (com_position(model, &theta(&x_cf)) - p_bar);
            let dv = (rates - rate_bar).component_mul(&s_s);
            Some(DVector::from_column_slice(&[
                dp[0], dp[1], dv[0], dv[1], dv[2], dv[3],
            ]))
        };
        let mut cons = LinearConstraints::<3>::unbounded();
        cons.equalities.push((e.transpose(), c));
        let nz = impact.friction * impact.null_basis;
        let np = impact.friction * impact.particular;
        for i in 0..7 {
            // N (q_p + Z w) ≥ 0  ⇔  −(N Z)_i w ≤ (N q_p)_i.
            cons.inequalities
                .push((-nz.row(i).transpose(), np[i] + FRICTION_TOL));
        }
        let out = minimize(residual, &start.w, &cons, &LmOptions::default())?;
        let impact_out = impact.impact(&out.x);
        if !impact_out.feasible(1e-6) {
            return Err(GaitError::FrictionInfeasible);
        }
        Ok(MaintenanceStep {
            theta_c,
            swing: out.x,
            impact: impact_out,
            cost: out.cost,
        })
    }
}
