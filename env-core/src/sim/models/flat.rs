//! Flat-foot sagittal model (spec §1): q = [θ0, θ1, θ2, l].
//!
//! θ0 rolls the cylinder, θ1 rolls the flat sole on the cylinder, θ2 is the ankle angle and l the
//! telescopic link's extension. The sole touches the cylinder r0·θ1 ahead of the ankle (involute).

use super::{
    mass_matrix, normal_tangent, Dynamics, Linearization, PlanarModel, SagittalParams, SpdFactor,
    Support,
};
use nalgebra::{DMatrix, Matrix2x4, Matrix4, Vector2, Vector4};

#[derive(Clone, Debug, PartialEq)]
pub struct FlatFoot {
    pub params: SagittalParams,
}

/// Kinematics of one configuration: point Jacobians J (2×4) and velocity-product terms b, so that a
/// point's acceleration is J q̈ + b (spec §1 Kane form).
pub struct FlatKinematics {
    pub ankle: Vector2<f64>,
    pub mass: Vector2<f64>,
    pub contact: Vector2<f64>,
    /// The sole's normal n(φ) and tangent t(φ), φ = θ0 + θ1.
    pub sole_n: Vector2<f64>,
    pub sole_t: Vector2<f64>,
    pub j_a: Matrix2x4<f64>,
    pub b_a: Vector2<f64>,
    pub j_p: Matrix2x4<f64>,
    pub b_p: Vector2<f64>,
}

impl FlatFoot {
    pub fn new(params: SagittalParams) -> Self {
        FlatFoot { params }
    }

    #[inline(always)]
    pub fn kinematics(&self, q: &Vector4<f64>, qd: &Vector4<f64>) -> FlatKinematics {
        let SagittalParams { r0, l0, .. } = self.params;
        let (th0, th1, l) = (q[0], q[1], q[3]);
        let phi = q[0] + q[1];
        let psi = phi + q[2];
        let (phid, psid) = (qd[0] + qd[1], qd[0] + qd[1] + qd[2]);
        let len = l0 + l;
        let ((nphi, tphi), (npsi, tpsi)) = (normal_tangent(phi), normal_tangent(psi));
        let ex = Vector2::new(1.0, 0.0);

        let centre = Vector2::new(r0 * th0, r0);
        let ankle = centre + nphi * r0 - tphi * (r0 * th1);
        let contact = ankle + tphi * (r0 * th1);
        let mass = ankle + npsi * len;

        let mut j_a = Matrix2x4::zeros();
        j_a.set_column(0, &((ex + tphi) * r0 + nphi * (r0 * th1)));
        j_a.set_column(1, &(nphi * (r0 * th1)));
        let b_a = nphi * (r0 * phid * (qd[1] - qd[0])) + tphi * (r0 * th1 * phid * phid);

        let mut j_p = j_a;
        for c in 0..3 {
            j_p.set_column(c, &(j_a.column(c) + tpsi * len));
        }
        j_p.set_column(3, &npsi);
        let b_p = b_a + tpsi * (2.0 * qd[3] * psid) - npsi * (len * psid * psid);

        FlatKinematics {
            ankle,
            mass,
            contact,
            sole_n: nphi,
            sole_t: tphi,
            j_a,
            b_a,
            j_p,
            b_p,
        }
    }

    /// Normal force of the cylinder on the sole (N), from the feet's and mass's accelerations given
    /// q̈: it must stay positive for the contact to hold.
    pub fn contact_normal_force(
        &self,
        q: &Vector4<f64>,
        qd: &Vector4<f64>,
        qdd: &Vector4<f64>,
        push: f64,
    ) -> f64 {
        self.dynamics(q, qd).support.at(qdd, push).0
    }

    /// M and h from the kinematics of their state.
    #[inline(always)]
    fn mass_bias_of(&self, k: &FlatKinematics) -> (Matrix4<f64>, Vector4<f64>) {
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
        // The rotational inertias, whose angular velocity weights are (1, 0, 0, 0) for the cylinder,
        // (1, 1, 0, 0) for the foot and (1, 1, 1, 0) for the body: entry (i, j) sums those of the
        // bodies turning with both i and j.
        let turning = [m0 * r0 * r0 + i0 + i1 + i2, i1 + i2, i2, 0.0];
        let m = mass_matrix(&k.j_a, m1, &k.j_p, m2, &turning);
        let ez = Vector2::new(0.0, g);
        let h = k.j_a.transpose() * (k.b_a + ez) * m1 + k.j_p.transpose() * (k.b_p + ez) * m2;
        (m, h)
    }
}

impl PlanarModel<4> for FlatFoot {
    const INPUTS: usize = 2;

    fn mass_bias(&self, q: &Vector4<f64>, qd: &Vector4<f64>) -> (Matrix4<f64>, Vector4<f64>) {
        self.mass_bias_of(&self.kinematics(q, qd))
    }

    fn generalized_force(&self, q: &Vector4<f64>, u: &[f64], push: f64) -> Vector4<f64> {
        let mut force = self.input_force(u);
        if push != 0.0 {
            let k = self.kinematics(q, &Vector4::zeros());
            force += k.j_p.transpose() * Vector2::new(push, 0.0);
        }
        force
    }

    #[inline(always)]
    fn input_force(&self, u: &[f64]) -> Vector4<f64> {
        Vector4::new(0.0, 0.0, u[0], self.params.gravity_compensation() + u[1])
    }

    #[inline(always)]
    fn dynamics(&self, q: &Vector4<f64>, qd: &Vector4<f64>) -> Dynamics<4> {
        let SagittalParams { m1, m2, g, .. } = self.params;
        let k = self.kinematics(q, qd);
        let (m, h) = self.mass_bias_of(&k);
        // The cylinder carries both point masses through the sole.
        let points = [(m1, &k.j_a, &k.b_a), (m2, &k.j_p, &k.b_p)];
        Dynamics {
            factor: SpdFactor::new(&m),
            h,
            push: k.j_p.row(0).transpose(),
            support: Support::of_points(&points, g, &k.sole_n, &k.sole_t),
        }
    }

    fn energy(&self, q: &Vector4<f64>, qd: &Vector4<f64>) -> f64 {
        let SagittalParams { m1, m2, g, .. } = self.params;
        let (m, _) = self.mass_bias(q, qd);
        let k = self.kinematics(q, qd);
        0.5 * qd.dot(&(m * qd)) + g * (m1 * k.ankle.y + m2 * k.mass.y)
            - self.params.gravity_compensation() * q[3]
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
        let l1 = 2.0 * r0 + l0;
        let mm1 = m0 * r0 * r0 + 4.0 * m1 * r0 * r0 + m2 * l1 * l1;
        let mm2 = m2 * l0 * l1 + i2;
        let mm3 = m2 * l0 * l0 + i2;
        let inertia = i0 + i1 + i2;
        let g1 = (m1 + m2) * g * r0;
        let k = m2 * g * l0;
        #[rustfmt::skip]
        let m = DMatrix::from_row_slice(4, 4, &[
            mm1 + inertia, mm2 + i1, mm2, 0.0,
            mm2 + i1, mm3 + i1, mm3, 0.0,
            mm2, mm3, mm3, 0.0,
            0.0, 0.0, 0.0, m2,
        ]);
        #[rustfmt::skip]
        let gm = -DMatrix::from_row_slice(4, 4, &[
            g1 + k, k, k, 0.0,
            k, k - g1, k, 0.0,
            k, k, k, 0.0,
            0.0, 0.0, 0.0, 0.0,
        ]);
        #[rustfmt::skip]
        let s = DMatrix::from_row_slice(4, 2, &[0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0]);
        Linearization { m, g: gm, s }
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::*;
    use super::*;
    use nalgebra::SVector;

    fn model() -> FlatFoot {
        FlatFoot::new(SagittalParams::default())
    }

    /// Half a unit in the last printed digit, the strictest check that printed numbers allow.
    fn assert_printed(value: f64, printed: f64, decimals: i32) {
        let tol = 0.5 * 10f64.powi(-decimals) * (1.0 + 1e-9);
        assert!(
            (value - printed).abs() <= tol,
            "{value} vs printed {printed} (±{tol})"
        );
    }

    #[test]
    fn spec_test_vector_mass_matrix_and_bias() {
        let q = Vector4::new(0.1, -0.05, 0.2, 0.03);
        let qd = Vector4::new(0.3, -0.2, 0.5, 0.1);
        let (m, h) = model().mass_bias(&q, &qd);
        #[rustfmt::skip]
        let m_spec = [277.42143, 103.914252, 103.612769, 12.110634, 103.914252, 54.616456, 54.274366,
            -1.494602, 103.612769, 54.274366, 54.0229, 0.0, 12.110634, -1.494602, 0.0, 61.0];
        let decimals = [5, 6, 6, 6, 6, 6, 6, 6, 6, 6, 4, 0, 6, 6, 0, 0];
        for i in 0..16 {
            assert_printed(m[(i / 4, i % 4)], m_spec[i], decimals[i]);
        }
        let h_spec = [-144.887209, -131.963771, -116.566012, 560.082451];
        for i in 0..4 {
            assert_printed(h[i], h_spec[i], 6);
        }
    }

    #[test]
    fn linearization_matches_spec_and_nonlinear_model() {
        let f = model();
        let lin = f.linearize();
        let m_spec = [
            272.94, 99.89, 99.84, 0.0, 99.89, 51.09, 51.04, 0.0, 99.84, 51.04, 51.04, 0.0, 0.0,
            0.0, 0.0, 61.0,
        ];
        #[rustfmt::skip]
        let g_spec = [-797.553, -478.728, -478.728, 0.0, -478.728, -159.903, -478.728, 0.0,
            -478.728, -478.728, -478.728, 0.0, 0.0, 0.0, 0.0, 0.0];
        for i in 0..16 {
            assert_printed(lin.m[(i / 4, i % 4)], m_spec[i], 2);
            assert_printed(lin.g[(i / 4, i % 4)], g_spec[i], 3);
        }
        // The closed forms equal the nonlinear model's M(0) and ∂h/∂q at rest.
        let (m0, _) = f.mass_bias(&Vector4::zeros(), &Vector4::zeros());
        assert_close(
            &DMatrix::from_iterator(4, 4, m0.iter().copied()),
            &lin.m,
            1e-12,
            "M(0)",
        );
        assert_close(&numeric_g(&f), &lin.g, 1e-7, "G");
    }

    #[test]
    fn state_space_matches_spec() {
        let (a, b) = model().state_space();
        #[rustfmt::skip]
        let a21 = [(-1.79005, 5), (-1.79005, 5), (-5.89906, 5), (0.0, 0), (1.79005, 5), (-6374.71, 2),
            (5.89906, 5), (0.0, 0), (11.0910, 4), (6387.59, 2), (15.0196, 4), (0.0, 0),
            (0.0, 0), (0.0, 0), (0.0, 0), (0.0, 0)];
        for (i, &(v, d)) in a21.iter().enumerate() {
            assert_printed(a[(4 + i / 4, i % 4)], v, d);
        }
        let b2 = [
            (-0.0123224, 7),
            (0.0, 0),
            (-19.9877, 4),
            (0.0, 0),
            (20.0314, 4),
            (0.0, 0),
            (0.0, 0),
            (0.0163934, 7),
        ];
        for (i, &(v, d)) in b2.iter().enumerate() {
            assert_printed(b[(4 + i / 2, i % 2)], v, d);
        }
        // Open-loop eigenvalues: ±4.102985, ±1.512579, ±79.878675j, 0, 0.
        let eig = a.complex_eigenvalues();
        let mut re: Vec<f64> = eig.iter().map(|z| z.re).collect();
        re.sort_by(f64::total_cmp);
        for (got, want) in re
            .iter()
            .zip([-4.102985, -1.512579, 0.0, 0.0, 0.0, 0.0, 1.512579, 4.102985])
        {
            assert!((got - want).abs() < 5e-6, "{re:?}");
        }
        let max_im = eig.iter().map(|z| z.im.abs()).fold(0.0, f64::max);
        assert_printed(max_im, 79.878675, 6);
    }

    #[test]
    fn energy_is_conserved_without_input() {
        // A small lean falls over and keeps swinging: a large-motion test of the conservative model.
        let q = SVector::<f64, 4>::new(0.0, 0.01, 0.02, 0.0);
        let drift = energy_drift(&model(), q, SVector::zeros(), 5e-4, 10.0);
        assert!(drift < 1e-6, "relative energy drift {drift:e}");
    }

    #[test]
    fn small_motions_follow_the_linear_model() {
        let x0 = SVector::<f64, 4>::new(0.0, 1.0, 1.0, 0.0);
        let e1 = linear_mismatch(&model(), &x0, 1e-4, 0.5);
        let e2 = linear_mismatch(&model(), &x0, 2e-4, 0.5);
        assert!(e1 < 1e-3, "relative mismatch {e1:e}");
        // The mismatch is the quadratic term: it grows in proportion to the offset.
        assert!(e2 / e1 > 1.7 && e2 / e1 < 2.3, "{e1:e} -> {e2:e}");
    }

    #[test]
    fn standing_upright_is_loaded_and_pushes_move_the_mass() {
        let f = model();
        let z = Vector4::zeros();
        let qdd = f.acceleration(&z, &z, &[0.0, 0.0], 0.0);
        assert!(qdd.amax() < 1e-12, "upright rest is an equilibrium: {qdd}");
        let weight = (f.params.m1 + f.params.m2) * f.params.g;
        assert!((f.contact_normal_force(&z, &z, &qdd, 0.0) - weight).abs() < 1e-9);
        // A forward push tips the link forward (ψ̈ > 0, clockwise).
        let qdd = f.acceleration(&z, &z, &[0.0, 0.0], 20.0);
        assert!(qdd[0] + qdd[1] + qdd[2] > 0.0);
    }
}
