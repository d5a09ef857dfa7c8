//! Frontal cart-pendulum (spec §3): q = [y, θ], the base (COP) position and the pendulum angle.

use super::{sin_cos, Dynamics, FrontalParams, Linearization, PlanarModel, SpdFactor, Support};
use nalgebra::{DMatrix, Matrix2, Vector2};

#[derive(Clone, Debug, PartialEq)]
pub struct Frontal {
    pub params: FrontalParams,
}

impl Frontal {
    pub fn new(params: FrontalParams) -> Self {
        Frontal { params }
    }

    /// M and h at pendulum angle θ given as (sin θ, cos θ).
    #[inline(always)]
    fn mass_bias_at(&self, (s, c): (f64, f64), qd: &Vector2<f64>) -> (Matrix2<f64>, Vector2<f64>) {
        let FrontalParams {
            m_b,
            m_p,
            i_p,
            l0,
            g,
        } = self.params;
        let m = Matrix2::new(m_b + m_p, m_p * l0 * c, m_p * l0 * c, m_p * l0 * l0 + i_p);
        let h = Vector2::new(-m_p * l0 * s * qd[1] * qd[1], -m_p * g * l0 * s);
        (m, h)
    }

    /// Lateral position of the pendulum mass (the COM of the body above the feet).
    pub fn com_y(&self, q: &Vector2<f64>) -> f64 {
        q[0] + self.params.l0 * q[1].sin()
    }
}

impl PlanarModel<2> for Frontal {
    const INPUTS: usize = 1;

    fn mass_bias(&self, q: &Vector2<f64>, qd: &Vector2<f64>) -> (Matrix2<f64>, Vector2<f64>) {
        self.mass_bias_at(sin_cos(q[1]), qd)
    }

    fn generalized_force(&self, q: &Vector2<f64>, u: &[f64], push: f64) -> Vector2<f64> {
        Vector2::new(u[0] + push, push * self.params.l0 * sin_cos(q[1]).1)
    }

    #[inline(always)]
    fn input_force(&self, u: &[f64]) -> Vector2<f64> {
        Vector2::new(u[0], 0.0)
    }

    #[inline(always)]
    fn dynamics(&self, q: &Vector2<f64>, qd: &Vector2<f64>) -> Dynamics<2> {
        let (s, c) = sin_cos(q[1]);
        let (m, h) = self.mass_bias_at((s, c), qd);
        Dynamics {
            factor: SpdFactor::new(&m),
            h,
            push: Vector2::new(1.0, self.params.l0 * c),
            // The base is the COP itself: the env bounds its position, not a force.
            support: Support::none(),
        }
    }

    fn energy(&self, q: &Vector2<f64>, qd: &Vector2<f64>) -> f64 {
        let FrontalParams { m_p, l0, g, .. } = self.params;
        let (m, _) = self.mass_bias(q, qd);
        0.5 * qd.dot(&(m * qd)) + m_p * g * l0 * q[1].cos()
    }

    fn linearize(&self) -> Linearization {
        let FrontalParams {
            m_b,
            m_p,
            i_p,
            l0,
            g,
        } = self.params;
        let m =
            DMatrix::from_row_slice(2, 2, &[m_b + m_p, m_p * l0, m_p * l0, m_p * l0 * l0 + i_p]);
        let gm = DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 0.0, -m_p * g * l0]);
        let s = DMatrix::from_row_slice(2, 1, &[1.0, 0.0]);
        Linearization { m, g: gm, s }
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::*;
    use super::*;

    fn model() -> Frontal {
        Frontal::new(FrontalParams::default())
    }

    #[test]
    fn linearization_equals_the_nonlinear_model_at_rest() {
        let f = model();
        let lin = f.linearize();
        let (m0, _) = f.mass_bias(&Vector2::zeros(), &Vector2::zeros());
        assert_close(
            &DMatrix::from_iterator(2, 2, m0.iter().copied()),
            &lin.m,
            1e-12,
            "M(0)",
        );
        assert_close(&numeric_g(&f), &lin.g, 1e-7, "G");
    }

    #[test]
    fn energy_is_conserved_without_input() {
        let drift = energy_drift(
            &model(),
            Vector2::new(0.0, 0.02),
            Vector2::zeros(),
            5e-4,
            10.0,
        );
        assert!(drift < 1e-6, "relative energy drift {drift:e}");
    }

    #[test]
    fn small_motions_follow_the_linear_model() {
        let x0 = Vector2::new(0.0, 1.0);
        let e1 = linear_mismatch(&model(), &x0, 1e-3, 0.5);
        let e2 = linear_mismatch(&model(), &x0, 2e-3, 0.5);
        assert!(e1 < 1e-3, "relative mismatch {e1:e}");
        // The model is odd in θ, so the mismatch is third order: it grows at least in proportion.
        assert!(e2 / e1 > 1.7, "{e1:e} -> {e2:e}");
    }

    #[test]
    fn the_equations_are_the_printed_ones() {
        // (m_b+m_p)ÿ + m_p l0(cos θ θ̈ − sin θ θ̇²) = f_y and m_p l0 cos θ ÿ + (m_p l0²+I_p)θ̈ − m_p g l0 sin θ = 0.
        let f = model();
        let FrontalParams {
            m_b,
            m_p,
            i_p,
            l0,
            g,
        } = f.params;
        let (q, qd) = (Vector2::new(0.1, 0.3), Vector2::new(-0.2, 0.7));
        let qdd = f.acceleration(&q, &qd, &[12.0], 0.0);
        let (s, c) = q[1].sin_cos();
        let r1 = (m_b + m_p) * qdd[0] + m_p * l0 * (c * qdd[1] - s * qd[1] * qd[1]) - 12.0;
        let r2 = m_p * l0 * c * qdd[0] + (m_p * l0 * l0 + i_p) * qdd[1] - m_p * g * l0 * s;
        assert!(r1.abs() < 1e-10 && r2.abs() < 1e-10, "{r1} {r2}");
    }
}
