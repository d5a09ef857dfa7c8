//! The simplified planar models of spec §1-3: flat-foot and geta-foot sagittal models on a rolling
//! cylinder, and the frontal cart-pendulum.
//!
//! Each model gives its full nonlinear equations of motion M(q) q̈ + h(q, q̇) = Q, integrated by
//! fixed-step RK4 ([`rk4_step`]), and its exact linearization about upright, M θ̈ + G θ = S u
//! ([`Linearization`]), with the state space of spec §4. Angles are positive clockwise with x
//! forward and z up, as in the spec.
//!
//! Inputs `u` are in the linear model's units: for the sagittal models `u = [τ, f]`, the ankle torque
//! and the leg force's deviation from gravity compensation (f_act = m2 g + f, spec §1); for the
//! frontal model `u = [f_y]`, the force on the base.

mod flat;
mod frontal;
mod geta;
pub mod impact;
mod params;
mod spd;

pub use flat::FlatFoot;
pub use frontal::Frontal;
pub use geta::GetaFoot;
pub use params::{FrontalParams, GetaGeometry, SagittalParams};
pub use spd::SpdFactor;

use nalgebra::{DMatrix, SMatrix, SVector, Vector2};

/// n(φ) = (sin φ, cos φ): the unit vector at angle φ clockwise from vertical.
pub(crate) fn n(phi: f64) -> Vector2<f64> {
    Vector2::new(phi.sin(), phi.cos())
}

/// t(φ) = (cos φ, −sin φ) = n′(φ).
pub(crate) fn t(phi: f64) -> Vector2<f64> {
    Vector2::new(phi.cos(), -phi.sin())
}

/// The sagittal models' M = m1 J_aᵀ J_a + m2 J_pᵀ J_p + T (ankle and lump mass point Jacobians) with T(i, j) = `turning[max(i, j)]`, entry by entry over one
/// triangle and mirrored, so it is exactly symmetric (the matrix products and rank-one terms it
/// replaces cost more than the factorization).
pub(crate) fn mass_matrix<const N: usize>(
    j_a: &SMatrix<f64, 2, N>,
    m1: f64,
    j_p: &SMatrix<f64, 2, N>,
    m2: f64,
    turning: &[f64; N],
) -> SMatrix<f64, N, N> {
    let mut m = SMatrix::<f64, N, N>::zeros();
    for i in 0..N {
        for j in 0..=i {
            let v = (j_a[(0, i)] * j_a[(0, j)] + j_a[(1, i)] * j_a[(1, j)]) * m1
                + (j_p[(0, i)] * j_p[(0, j)] + j_p[(1, i)] * j_p[(1, j)]) * m2
                + turning[i];
            m[(i, j)] = v;
            m[(j, i)] = v;
        }
    }
    m
}

/// A planar model with `N` generalized coordinates.
pub trait PlanarModel<const N: usize> {
    /// Number of actuator inputs.
    const INPUTS: usize;

    /// M(q) and h(q, q̇) (Coriolis, centrifugal and gravity) of M q̈ + h = Q.
    fn mass_bias(
        &self,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
    ) -> (SMatrix<f64, N, N>, SVector<f64, N>);

    /// Generalized forces Q of the input `u` and a horizontal force `push` (N) on the lump mass.
    fn generalized_force(&self, q: &SVector<f64, N>, u: &[f64], push: f64) -> SVector<f64, N>;

    /// Total energy with `u = 0`, including the work potential of the constant inputs that `u = 0`
    /// stands for (gravity compensation of the leg), so it is conserved when `u = 0` and `push = 0`.
    fn energy(&self, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> f64;

    /// The exact linearization about upright rest.
    fn linearize(&self) -> Linearization;

    /// q̈ from the equations of motion. A singular M (only possible for a non-finite state) gives NaN,
    /// which the envs detect as divergence.
    fn acceleration(
        &self,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        u: &[f64],
        push: f64,
    ) -> SVector<f64, N> {
        self.dynamics(q, qd)
            .acceleration(&self.generalized_force(q, u, push))
    }

    /// The input-independent part of q̈ at (q, q̇): M factored, and h.
    fn dynamics(&self, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> Dynamics<N> {
        let (m, h) = self.mass_bias(q, qd);
        Dynamics {
            factor: SpdFactor::new(&m),
            h,
        }
    }

    /// (A, B) of spec §4 from the linearization.
    fn state_space(&self) -> (DMatrix<f64>, DMatrix<f64>) {
        self.linearize().state_space()
    }
}

/// M(q) factored and h(q, q̇) at one state: q̈ for any generalized force there costs two triangular
/// solves. An env keeps it from the contact check at the end of a step for the first RK4 stage of the
/// next, which differs only in the input (bit-identical to evaluating it afresh).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dynamics<const N: usize> {
    /// `None` when M is not positive definite (a non-finite state).
    pub factor: Option<SpdFactor<N>>,
    pub h: SVector<f64, N>,
}

impl<const N: usize> Dynamics<N> {
    /// q̈ = M⁻¹(Q − h); NaN when M was not positive definite, which the envs detect as divergence.
    pub fn acceleration(&self, force: &SVector<f64, N>) -> SVector<f64, N> {
        match &self.factor {
            Some(f) => f.solve(&(force - self.h)),
            None => SVector::repeat(f64::NAN),
        }
    }
}

/// M θ̈ + G θ = S u about upright rest.
#[derive(Clone, Debug, PartialEq)]
pub struct Linearization {
    pub m: DMatrix<f64>,
    pub g: DMatrix<f64>,
    pub s: DMatrix<f64>,
}

impl Linearization {
    /// A = [[0, I], [−M⁻¹G, 0]], B = [0; M⁻¹S] for the state x = [θ; θ̇] (spec §4).
    pub fn state_space(&self) -> (DMatrix<f64>, DMatrix<f64>) {
        let n = self.m.nrows();
        let inputs = self.s.ncols();
        let m_inv = self
            .m
            .clone()
            .cholesky()
            .expect("a model's mass matrix is positive definite")
            .inverse();
        let mut a = DMatrix::zeros(2 * n, 2 * n);
        a.view_mut((0, n), (n, n)).fill_with_identity();
        a.view_mut((n, 0), (n, n)).copy_from(&(-&m_inv * &self.g));
        let mut b = DMatrix::zeros(2 * n, inputs);
        b.view_mut((n, 0), (n, inputs))
            .copy_from(&(&m_inv * &self.s));
        (a, b)
    }
}

/// One classical RK4 step of length `h` with the input and push held constant (zero-order hold).
pub fn rk4_step<const N: usize, M: PlanarModel<N>>(
    model: &M,
    q: &mut SVector<f64, N>,
    qd: &mut SVector<f64, N>,
    u: &[f64],
    push: f64,
    h: f64,
) {
    let k1v = model.acceleration(q, qd, u, push);
    rk4_step_from(model, q, qd, k1v, u, push, h);
}

/// [`rk4_step`] with its first stage's acceleration `k1v` at (q, q̇) already known.
pub fn rk4_step_from<const N: usize, M: PlanarModel<N>>(
    model: &M,
    q: &mut SVector<f64, N>,
    qd: &mut SVector<f64, N>,
    k1v: SVector<f64, N>,
    u: &[f64],
    push: f64,
    h: f64,
) {
    let k1q = *qd;
    let q2 = *q + k1q * (h / 2.0);
    let v2 = *qd + k1v * (h / 2.0);
    let k2v = model.acceleration(&q2, &v2, u, push);
    let q3 = *q + v2 * (h / 2.0);
    let v3 = *qd + k2v * (h / 2.0);
    let k3v = model.acceleration(&q3, &v3, u, push);
    let q4 = *q + v3 * h;
    let v4 = *qd + k3v * h;
    let k4v = model.acceleration(&q4, &v4, u, push);
    *q += (k1q + v2 * 2.0 + v3 * 2.0 + v4) * (h / 6.0);
    *qd += (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (h / 6.0);
}

#[cfg(test)]
pub(crate) mod testing {
    use super::*;

    /// Central-difference ∂h/∂q at upright rest with u = 0: the G of the linearization.
    pub fn numeric_g<const N: usize, M: PlanarModel<N>>(model: &M) -> DMatrix<f64> {
        let eps = 1e-6;
        let zero = SVector::<f64, N>::zeros();
        let u = vec![0.0; M::INPUTS];
        let mut g = DMatrix::zeros(N, N);
        for j in 0..N {
            let mut qp = zero;
            qp[j] = eps;
            let mut qm = zero;
            qm[j] = -eps;
            // Q − h is the net generalized force; its negative derivative is G.
            let fp = model.generalized_force(&qp, &u, 0.0) - model.mass_bias(&qp, &zero).1;
            let fm = model.generalized_force(&qm, &u, 0.0) - model.mass_bias(&qm, &zero).1;
            for i in 0..N {
                g[(i, j)] = -(fp[i] - fm[i]) / (2.0 * eps);
            }
        }
        g
    }

    /// Largest relative energy change over `seconds` of free motion from (q, q̇), relative to the
    /// largest kinetic energy seen.
    pub fn energy_drift<const N: usize, M: PlanarModel<N>>(
        model: &M,
        mut q: SVector<f64, N>,
        mut qd: SVector<f64, N>,
        h: f64,
        seconds: f64,
    ) -> f64 {
        let u = vec![0.0; M::INPUTS];
        let e0 = model.energy(&q, &qd);
        let (mut worst, mut peak_kinetic) = (0.0f64, 0.0f64);
        for _ in 0..(seconds / h).round() as usize {
            rk4_step(model, &mut q, &mut qd, &u, 0.0, h);
            let (m, _) = model.mass_bias(&q, &qd);
            peak_kinetic = peak_kinetic.max(0.5 * qd.dot(&(m * qd)));
            worst = worst.max((model.energy(&q, &qd) - e0).abs());
        }
        worst / peak_kinetic
    }

    /// Relative difference of the nonlinear and linear responses to a small initial offset,
    /// `scale` times the base offset `x0`, after `seconds`.
    pub fn linear_mismatch<const N: usize, M: PlanarModel<N>>(
        model: &M,
        x0: &SVector<f64, N>,
        scale: f64,
        seconds: f64,
    ) -> f64 {
        let h = 1e-4;
        let steps = (seconds / h).round() as usize;
        let u = vec![0.0; M::INPUTS];
        let (mut q, mut qd) = (x0 * scale, SVector::<f64, N>::zeros());
        for _ in 0..steps {
            rk4_step(model, &mut q, &mut qd, &u, 0.0, h);
        }
        let (a, _) = model.state_space();
        let mut x = DMatrix::zeros(2 * N, 1);
        x.view_mut((0, 0), (N, 1)).copy_from(&(x0 * scale));
        let phi = (a * seconds).exp();
        let xl = phi * x;
        let mut diff = 0.0f64;
        let mut norm = 0.0f64;
        for i in 0..N {
            diff += (q[i] - xl[i]).powi(2);
            norm += xl[i].powi(2);
        }
        (diff / norm).sqrt()
    }

    pub fn assert_close(a: &DMatrix<f64>, b: &DMatrix<f64>, tol: f64, what: &str) {
        let err = (a - b).amax();
        let scale = b.amax().max(1.0);
        assert!(
            err <= tol * scale,
            "{what}: max abs diff {err:e} (scale {scale})\n{a}\n{b}"
        );
    }
}
