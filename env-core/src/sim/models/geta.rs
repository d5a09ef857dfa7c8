//! Geta-foot sagittal model (spec §2): q = [θ0, θ2, l].
//!
//! The geta teeth hold the foot rigidly to the cylinder, so the robot is hinged at the ankle, at
//! distance ρ from the cylinder axis; the foot turns with the cylinder.

use super::{
    mass_matrix, normal_tangent, Dynamics, GetaGeometry, Linearization, PlanarModel,
    SagittalParams, SpdFactor, Support,
};
use nalgebra::{DMatrix, Matrix2x3, Matrix3, Vector2, Vector3};

#[derive(Clone, Debug, PartialEq)]
pub struct GetaFoot {
    pub params: SagittalParams,
    pub geometry: GetaGeometry,
}

pub struct GetaKinematics {
    pub ankle: Vector2<f64>,
    pub mass: Vector2<f64>,
    /// The foot's normal n(θ0) and tangent t(θ0): it turns with the cylinder.
    pub foot_n: Vector2<f64>,
    pub foot_t: Vector2<f64>,
    pub j_a: Matrix2x3<f64>,
    pub b_a: Vector2<f64>,
    pub j_p: Matrix2x3<f64>,
    pub b_p: Vector2<f64>,
}

impl GetaFoot {
    pub fn new(params: SagittalParams, geometry: GetaGeometry) -> Self {
        GetaFoot { params, geometry }
    }

    pub fn rho(&self) -> f64 {
        self.geometry.rho(self.params.r0)
    }

    #[inline(always)]
    pub fn kinematics(&self, q: &Vector3<f64>, qd: &Vector3<f64>) -> GetaKinematics {
        let SagittalParams { r0, l0, .. } = self.params;
        let rho = self.rho();
        let (th0, l) = (q[0], q[2]);
        let psi = q[0] + q[1];
        let psid = qd[0] + qd[1];
        let len = l0 + l;
        let ((npsi, tpsi), (n0, t0)) = (normal_tangent(psi), normal_tangent(th0));
        let ex = Vector2::new(1.0, 0.0);

        let ankle = Vector2::new(r0 * th0, r0) + n0 * rho;
        let mass = ankle + npsi * len;
        let mut j_a = Matrix2x3::zeros();
        j_a.set_column(0, &(ex * r0 + t0 * rho));
        let b_a = -n0 * (rho * qd[0] * qd[0]);
        let mut j_p = j_a;
        j_p.set_column(0, &(j_a.column(0) + tpsi * len));
        j_p.set_column(1, &(tpsi * len));
        j_p.set_column(2, &npsi);
        let b_p = b_a + tpsi * (2.0 * qd[2] * psid) - npsi * (len * psid * psid);
        GetaKinematics {
            ankle,
            mass,
            foot_n: n0,
            foot_t: t0,
            j_a,
            b_a,
            j_p,
            b_p,
        }
    }

    /// The contact force (f_x, f_z) = m2(p̈ + g e_z) − push that the link puts through the ankle, and the
    /// COP offset s along the tooth plane from the moment balance about the ankle (spec §4 step 5).
    /// The COP must stay between the teeth (|s| ≤ a_t) and the normal load positive.
    pub fn cop_offset(
        &self,
        q: &Vector3<f64>,
        qd: &Vector3<f64>,
        qdd: &Vector3<f64>,
        tau: f64,
        push: f64,
    ) -> (f64, f64) {
        let (normal, tangential) = self.dynamics(q, qd).support.at(qdd, push);
        (self.cop(normal, tangential, tau), normal)
    }

    /// Moment balance about the ankle for the foot's COP plane h_t below the ankle (spec §4, (2.15)
    /// with the f_z repair): the COP offset s along the plane, from the link's force through the
    /// ankle along the foot's normal and tangent (a [`Dynamics::support`]) and the ankle torque.
    #[inline(always)]
    pub fn cop(&self, normal: f64, tangential: f64, tau: f64) -> f64 {
        -(tangential * self.geometry.h_t + tau) / normal
    }

    /// M and h from the kinematics of their state.
    #[inline(always)]
    fn mass_bias_of(&self, k: &GetaKinematics) -> (Matrix3<f64>, Vector3<f64>) {
        let SagittalParams {
            m0,
            i0,
            m1,
            i1,
            m2,
            i2,
            r0,
            g,
            ..
        } = self.params;
        // Cylinder and foot turn together with weights (1, 0, 0), the body with (1, 1, 0).
        let turning = [m0 * r0 * r0 + i0 + i1 + i2, i2, 0.0];
        let m = mass_matrix(&k.j_a, m1, &k.j_p, m2, &turning);
        let ez = Vector2::new(0.0, g);
        let h = k.j_a.transpose() * (k.b_a + ez) * m1 + k.j_p.transpose() * (k.b_p + ez) * m2;
        (m, h)
    }
}

impl PlanarModel<3> for GetaFoot {
    const INPUTS: usize = 2;

    fn mass_bias(&self, q: &Vector3<f64>, qd: &Vector3<f64>) -> (Matrix3<f64>, Vector3<f64>) {
        self.mass_bias_of(&self.kinematics(q, qd))
    }

    #[inline(always)]
    fn input_force(&self, u: &[f64]) -> Vector3<f64> {
        Vector3::new(0.0, u[0], self.params.gravity_compensation() + u[1])
    }

    #[inline(always)]
    fn dynamics(&self, q: &Vector3<f64>, qd: &Vector3<f64>) -> Dynamics<3> {
        let SagittalParams { m2, g, .. } = self.params;
        let k = self.kinematics(q, qd);
        let (m, h) = self.mass_bias_of(&k);
        // The link's force through the ankle, seen in the foot's frame (the COP's moment balance).
        Dynamics {
            factor: SpdFactor::new(&m),
            h,
            push: k.j_p.row(0).transpose(),
            support: Support::of_points(&[(m2, &k.j_p, &k.b_p)], g, &k.foot_n, &k.foot_t),
        }
    }

    fn generalized_force(&self, q: &Vector3<f64>, u: &[f64], push: f64) -> Vector3<f64> {
        let mut force = self.input_force(u);
        if push != 0.0 {
            force +=
                self.kinematics(q, &Vector3::zeros()).j_p.transpose() * Vector2::new(push, 0.0);
        }
        force
    }

    fn energy(&self, q: &Vector3<f64>, qd: &Vector3<f64>) -> f64 {
        let SagittalParams { m1, m2, g, .. } = self.params;
        let (m, _) = self.mass_bias(q, qd);
        let k = self.kinematics(q, qd);
        0.5 * qd.dot(&(m * qd)) + g * (m1 * k.ankle.y + m2 * k.mass.y)
            - self.params.gravity_compensation() * q[2]
    }

    fn linearize(&self) -> Linearization {
        let SagittalParams {
            m0,
            i0,
            m1,
            i1,
            m2,
            i2,
            r0,
            l0,
            g,
        } = self.params;
        let rho = self.rho();
        let mm1 = m0 * r0 * r0 + m1 * (r0 + rho).powi(2) + m2 * (r0 + rho + l0).powi(2);
        let mm2 = m2 * l0 * (r0 + rho + l0) + i2;
        let mm3 = m2 * l0 * l0 + i2;
        let inertia = i0 + i1 + i2;
        let g1 = (m1 + m2) * g * rho;
        let k = m2 * g * l0;
        let m = DMatrix::from_row_slice(
            3,
            3,
            &[mm1 + inertia, mm2, 0.0, mm2, mm3, 0.0, 0.0, 0.0, m2],
        );
        let gm = -DMatrix::from_row_slice(3, 3, &[g1 + k, k, 0.0, k, k, 0.0, 0.0, 0.0, 0.0]);
        let s = DMatrix::from_row_slice(3, 2, &[0.0, 0.0, 1.0, 0.0, 0.0, 1.0]);
        Linearization { m, g: gm, s }
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::*;
    use super::*;

    fn model() -> GetaFoot {
        GetaFoot::new(SagittalParams::default(), GetaGeometry::default())
    }

    #[test]
    fn linearization_equals_the_nonlinear_model_at_rest() {
        let f = model();
        let lin = f.linearize();
        let (m0, _) = f.mass_bias(&Vector3::zeros(), &Vector3::zeros());
        assert_close(
            &DMatrix::from_iterator(3, 3, m0.iter().copied()),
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
            Vector3::new(0.0, 0.02, 0.0),
            Vector3::zeros(),
            5e-4,
            10.0,
        );
        assert!(drift < 1e-6, "relative energy drift {drift:e}");
    }

    #[test]
    fn small_motions_follow_the_linear_model() {
        let x0 = Vector3::new(0.5, 1.0, 0.0);
        let e1 = linear_mismatch(&model(), &x0, 1e-4, 0.5);
        let e2 = linear_mismatch(&model(), &x0, 2e-4, 0.5);
        assert!(e1 < 1e-3, "relative mismatch {e1:e}");
        assert!(e2 / e1 > 1.7 && e2 / e1 < 2.3, "{e1:e} -> {e2:e}");
    }

    #[test]
    fn cop_is_under_the_ankle_at_rest_and_moves_with_torque() {
        let f = model();
        let z = Vector3::zeros();
        let (s, normal) = f.cop_offset(&z, &z, &z, 0.0, 0.0);
        assert!(s.abs() < 1e-12);
        assert!((normal - f.params.m2 * f.params.g).abs() < 1e-9);
        // A positive (clockwise, toe-down) ankle torque on the link pushes the COP back: s < 0.
        let (s, _) = f.cop_offset(&z, &z, &z, 10.0, 0.0);
        assert!((s + 10.0 / (f.params.m2 * f.params.g)).abs() < 1e-12);
    }
}
