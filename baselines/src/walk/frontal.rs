//! The frontal COM planner of the static gait (dissertation §3.3.1, (3.1)-(3.5), spec §7.1), after
//! Yamane and Hodgins (2010): a reference COM trajectory that brings the COP under the support foot.
//!
//! The frontal closed loop without observer, ẋ = (A − BK)x + BKT y_ref (T = e1, the COP entry), is
//! discretized exactly over Δt (3.1): x_{k+1} = A_d x_k + B_d u_k, the input u_k being the reference
//! COM position and the output y_k = c x_k the COP (3.2), c = [1 0 0 0] (a row: the print's column is
//! a typo). Over n frames y_n = c(A_dⁿx0 + 𝕄u) = c A_dⁿ x0 + m u (3.3)-(3.4). Minimizing
//! Z_d = ½(y_ref − y_n)² + ½(û − u)ᵀW(û − u) (3.5) with W = w·I gives
//! u* = (W + mᵀm)⁻¹(Wû + mᵀ(y_ref − cA_dⁿx0)); by Sherman-Morrison this is
//! u* = û + mᵀ (y_ref − cA_dⁿx0 − m û)/(w + m mᵀ), O(n) instead of an n × n solve.
//! The nominal trajectory is the ramp û_k = y0 + k(y_ref − y0)/n from the initial COM y0 (the print's
//! "y_res" is y_ref and its "x0" is y0, spec [R]).

use crate::control::{discretize_zoh, ControlError};
use env_core::sim::models::{Frontal, FrontalParams, PlanarModel};
use nalgebra::{DMatrix, DVector, Matrix4, RowVector4, Vector2, Vector4};

/// Longest plan (frames): beyond this the n × 4 prediction rows are not a planning horizon.
pub const MAX_FRAMES: usize = 100_000;

#[derive(Clone, Debug)]
pub struct FrontalPlanner {
    pub model: Frontal,
    /// A_d = e^{(A − BK)Δt} and B_d = ∫₀^Δt e^{(A − BK)s} ds · BKT of (3.1).
    pub a_d: Matrix4<f64>,
    pub b_d: Vector4<f64>,
    pub dt: f64,
}

/// A planned reference COM trajectory and its predicted COP.
#[derive(Clone, Debug)]
pub struct FrontalPlan {
    /// u*_k, k = 0 … n−1 (m).
    pub com: DVector<f64>,
    /// The nominal ramp û.
    pub nominal: DVector<f64>,
    /// m of (3.3): ∂y_n/∂u.
    pub m: DVector<f64>,
    /// The predicted COP y_n under u* (m).
    pub final_cop: f64,
    /// Z_d at u*.
    pub cost: f64,
}

impl FrontalPlanner {
    /// The planner of the frontal model `params` under the state feedback `gain` (1 × 4, the
    /// balance controller's K), discretized over `dt`.
    pub fn new(
        params: FrontalParams,
        gain: &RowVector4<f64>,
        dt: f64,
    ) -> Result<Self, ControlError> {
        params.validate().map_err(|e| ControlError::InvalidValue {
            name: "params",
            reason: e.to_string(),
        })?;
        if gain.iter().any(|v| !v.is_finite()) {
            return Err(ControlError::NonFinite { name: "gain" });
        }
        let model = Frontal::new(params);
        let (a, b) = model.state_space();
        let k = DMatrix::from_row_slice(1, 4, gain.as_slice());
        let a_cl = &a - &b * &k;
        // B K T with T = e1: the reference enters where the COP state is fed back.
        let b_ref = &b * gain[0];
        let (phi, gamma) = discretize_zoh(&a_cl, &b_ref, dt)?;
        Ok(FrontalPlanner {
            model,
            a_d: Matrix4::from_iterator(phi.iter().copied()),
            b_d: Vector4::from_iterator(gamma.iter().copied()),
            dt,
        })
    }

    /// One frame of (3.1).
    pub fn step(&self, x: &Vector4<f64>, u: f64) -> Vector4<f64> {
        self.a_d * x + self.b_d * u
    }

    /// c A_dⁿ x0 and the row m = c 𝕄 = [c A_d^{n−1} B_d, …, c B_d] of (3.3)-(3.4).
    pub fn prediction(&self, x0: &Vector4<f64>, n: usize) -> (f64, DVector<f64>) {
        // Row c A_d^j, built from j = 0 upward: m_{n−1−j} = c A_d^j B_d.
        let mut row = RowVector4::new(1.0, 0.0, 0.0, 0.0);
        let mut m = DVector::zeros(n);
        for j in 0..n {
            m[n - 1 - j] = (row * self.b_d)[0];
            row *= self.a_d;
        }
        ((row * x0)[0], m)
    }

    /// u* of (3.5) over `n` frames from the state `x0` = [y, θ, ẏ, θ̇] to the COP target `y_ref`, with
    /// W = `w`·I; the nominal ramp starts at the model's COM y + l0 sin θ.
    pub fn plan(
        &self,
        x0: &Vector4<f64>,
        y_ref: f64,
        n: usize,
        w: f64,
    ) -> Result<FrontalPlan, ControlError> {
        let y0 = self.model.com_y(&Vector2::new(x0[0], x0[1]));
        self.plan_from_com(x0, y0, y_ref, n, w)
    }

    /// [`Self::plan`] with the ramp starting at the COM `y0` given: a kinematic reference whose
    /// COM is its last u (the IK puts it there) starts from it, so u has no jump.
    pub fn plan_from_com(
        &self,
        x0: &Vector4<f64>,
        y0: f64,
        y_ref: f64,
        n: usize,
        w: f64,
    ) -> Result<FrontalPlan, ControlError> {
        if !(1..=MAX_FRAMES).contains(&n) {
            return Err(ControlError::InvalidValue {
                name: "n",
                reason: format!("must be in 1..={MAX_FRAMES} frames, got {n}"),
            });
        }
        if !(w.is_finite() && w > 0.0) {
            return Err(ControlError::InvalidValue {
                name: "w",
                reason: format!("must be a finite weight > 0, got {w}"),
            });
        }
        if !(y_ref.is_finite() && y0.is_finite()) || x0.iter().any(|v| !v.is_finite()) {
            return Err(ControlError::NonFinite {
                name: "x0, y0, y_ref",
            });
        }
        let nominal = DVector::from_fn(n, |k, _| y0 + k as f64 * (y_ref - y0) / n as f64);
        let (free, m) = self.prediction(x0, n);
        let gap = y_ref - free - m.dot(&nominal);
        let com = &nominal + &m * (gap / (w + m.norm_squared()));
        let final_cop = free + m.dot(&com);
        let cost = 0.5 * (y_ref - final_cop).powi(2) + 0.5 * w * (&nominal - &com).norm_squared();
        Ok(FrontalPlan {
            com,
            nominal,
            m,
            final_cop,
            cost,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::lqr;

    fn planner() -> FrontalPlanner {
        let model = Frontal::new(FrontalParams::default());
        let (a, b) = model.state_space();
        let k = lqr(&a, &b, &DMatrix::identity(4, 4), &DMatrix::identity(1, 1))
            .unwrap()
            .k;
        let gain = RowVector4::from_iterator(k.iter().copied());
        FrontalPlanner::new(FrontalParams::default(), &gain, 0.01).unwrap()
    }

    fn x0() -> Vector4<f64> {
        Vector4::new(0.01, -0.02, 0.03, 0.05)
    }

    #[test]
    fn closed_form_is_the_least_squares_minimizer() {
        let p = planner();
        let (n, w, y_ref) = (120, 0.3, 0.09);
        let plan = p.plan(&x0(), y_ref, n, w).unwrap();
        // Z_d as the stacked least squares ½‖[√w I; m] u − [√w û; y_ref − c A_dⁿ x0]‖², by SVD.
        let (free, m) = p.prediction(&x0(), n);
        let mut a = DMatrix::zeros(n + 1, n);
        let mut b = DVector::zeros(n + 1);
        for k in 0..n {
            a[(k, k)] = w.sqrt();
            b[k] = w.sqrt() * plan.nominal[k];
            a[(n, k)] = m[k];
        }
        b[n] = y_ref - free;
        let u = a.svd(true, true).solve(&b, 1e-14).unwrap();
        let err = (&u - &plan.com).amax() / u.amax();
        assert!(err < 1e-10, "closed form vs SVD: {err:e}");
        // The nominal ramp starts at the initial COM y + l0 sin θ and heads for y_ref.
        let y0 = x0()[0] + 0.8 * x0()[1].sin();
        assert!((plan.nominal[0] - y0).abs() < 1e-15);
        assert!(
            (plan.nominal[n - 1] - (y0 + (n - 1) as f64 * (y_ref - y0) / n as f64)).abs() < 1e-15
        );
    }

    #[test]
    fn prediction_is_the_simulated_recursion() {
        let p = planner();
        let plan = p.plan(&x0(), 0.09, 80, 0.3).unwrap();
        let mut x = x0();
        for &u in plan.com.iter() {
            x = p.step(&x, u);
        }
        assert!(
            (x[0] - plan.final_cop).abs() < 1e-12,
            "{} vs {}",
            x[0],
            plan.final_cop
        );
    }

    #[test]
    fn a_held_reference_brings_the_cop_to_it() {
        // The closed loop's equilibrium under a constant reference r is [r, 0, 0, 0]: upright, at
        // rest, and zero feedback force only when the COP is at r. So (I − A_d)⁻¹ B_d = e1.
        let p = planner();
        let x_eq = (Matrix4::identity() - p.a_d).try_inverse().unwrap() * p.b_d;
        assert!(
            (x_eq - Vector4::new(1.0, 0.0, 0.0, 0.0)).amax() < 1e-9,
            "{x_eq}"
        );
    }

    #[test]
    fn weight_trades_the_cop_error_against_the_ramp() {
        // At the optimum the COP error is the ramp's error shrunk by w / (w + ‖m‖²).
        let p = planner();
        let (n, y_ref) = (60, 0.09);
        let ramp = p.plan(&x0(), y_ref, n, 1e12).unwrap();
        for w in [1e-6, 0.01, 1.0] {
            let plan = p.plan(&x0(), y_ref, n, w).unwrap();
            let ratio = w / (w + plan.m.norm_squared());
            let expected = (y_ref - ramp.final_cop) * ratio;
            assert!(
                ((y_ref - plan.final_cop) - expected).abs() < 1e-9,
                "w = {w}"
            );
        }
        // The ramp alone misses the target, so the identity above is not trivially 0 = 0.
        assert!((y_ref - ramp.final_cop).abs() > 1e-3, "{}", ramp.final_cop);
    }

    #[test]
    fn bad_arguments_name_the_parameter() {
        let p = planner();
        for (res, name) in [
            (p.plan(&x0(), 0.1, 0, 1.0), "n"),
            (p.plan(&x0(), 0.1, 10, 0.0), "w"),
            (p.plan(&x0(), 0.1, 10, f64::NAN), "w"),
        ] {
            let e = res.unwrap_err().to_string();
            assert!(e.starts_with(&format!("invalid {name}:")), "{e}");
        }
        let bad = FrontalParams {
            m_p: -1.0,
            ..FrontalParams::default()
        };
        let e = FrontalPlanner::new(bad, &RowVector4::zeros(), 0.01).unwrap_err();
        assert!(e.to_string().contains("m_p"), "{e}");
    }
}
