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
mod trig;

pub use flat::FlatFoot;
pub use frontal::Frontal;
pub use geta::GetaFoot;
pub use params::{FrontalParams, GetaGeometry, SagittalParams};
pub use spd::SpdFactor;
pub use trig::sin_cos;

use nalgebra::{DMatrix, SMatrix, SVector, Vector2};

/// (n(φ), t(φ)) from one [`sin_cos`]: n(φ) = (sin φ, cos φ) is the unit vector at angle φ clockwise
/// from vertical, t(φ) = (cos φ, −sin φ) = n′(φ).
#[inline(always)]
pub(crate) fn normal_tangent(phi: f64) -> (Vector2<f64>, Vector2<f64>) {
    let (s, c) = sin_cos(phi);
    (Vector2::new(s, c), Vector2::new(c, -s))
}

/// The sagittal models' M = m1 J_aᵀ J_a + m2 J_pᵀ J_p + T (ankle and lump mass point Jacobians) with T(i, j) = `turning[max(i, j)]`, entry by entry over one
/// triangle and mirrored, so it is exactly symmetric (the matrix products and rank-one terms it
/// replaces cost more than the factorization).
#[inline(always)]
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

    /// The part of Q that does not depend on the state: the input `u` alone (no push).
    fn input_force(&self, u: &[f64]) -> SVector<f64, N>;

    /// Total energy with `u = 0`, including the work potential of the constant inputs that `u = 0`
    /// stands for (gravity compensation of the leg), so it is conserved when `u = 0` and `push = 0`.
    fn energy(&self, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> f64;

    /// The exact linearization about upright rest.
    fn linearize(&self) -> Linearization;

    /// q̈ from the equations of motion. A singular M (only possible for a non-finite state) gives NaN,
    /// which the envs detect as divergence.
    #[inline(always)]
    fn acceleration(
        &self,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        u: &[f64],
        push: f64,
    ) -> SVector<f64, N> {
        self.dynamics(q, qd)
            .acceleration(&self.input_force(u), push)
    }

    /// The input-independent part of q̈ at (q, q̇), from one kinematics evaluation: M factored, h,
    /// the push's generalized force and the support force.
    fn dynamics(&self, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> Dynamics<N>;

    /// (A, B) of spec §4 from the linearization.
    fn state_space(&self) -> (DMatrix<f64>, DMatrix<f64>) {
        self.linearize().state_space()
    }
}

/// Everything of one state (q, q̇) that q̈ and the contact check need, whatever the input: M factored,
/// h, the push's generalized force and the support force, all from one kinematics evaluation. q̈ for
/// any input then costs two triangular solves. An env keeps it from the contact check at the end of a
/// step for the first RK4 stage of the next, which differs only in the input (bit-identical to
/// evaluating it afresh).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dynamics<const N: usize> {
    /// `None` when M is not positive definite (a non-finite state).
    pub factor: Option<SpdFactor<N>>,
    pub h: SVector<f64, N>,
    /// ∂Q/∂push: the generalized force of a unit horizontal push on the lump mass.
    pub push: SVector<f64, N>,
    pub support: Support<N>,
}

impl<const N: usize> Dynamics<N> {
    /// q̈ = M⁻¹(Q − h) with Q = `input` + `push` ∂Q/∂push; NaN when M was not positive definite,
    /// which the envs detect as divergence.
    #[inline(always)]
    pub fn acceleration(&self, input: &SVector<f64, N>, push: f64) -> SVector<f64, N> {
        match &self.factor {
            Some(f) => f.solve(&(input + self.push * push - self.h)),
            None => SVector::repeat(f64::NAN),
        }
    }
}

/// The force that the support (the cylinder under the sole, or the ankle for the geta's link) puts
/// on the robot, as components along the support's normal n and tangent t: affine in q̈ and the push,
/// (f_n, f_t) = rows q̈ + offset + push · per_push. It is the robot's m(p̈ + g e_z) summed over its
/// point masses, less the push (Newton, spec §1 Kane form p̈ = J q̈ + b).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Support<const N: usize> {
    rows: SMatrix<f64, 2, N>,
    offset: Vector2<f64>,
    per_push: Vector2<f64>,
}

impl<const N: usize> Support<N> {
    /// No support force (a model without a contact check).
    pub fn none() -> Self {
        Support {
            rows: SMatrix::zeros(),
            offset: Vector2::zeros(),
            per_push: Vector2::zeros(),
        }
    }

    /// From the point masses (m, J, b) and the support's unit normal and tangent.
    #[inline(always)]
    pub(crate) fn of_points(
        points: &[(f64, &SMatrix<f64, 2, N>, &Vector2<f64>)],
        g: f64,
        normal: &Vector2<f64>,
        tangent: &Vector2<f64>,
    ) -> Self {
        let mut jacobian = SMatrix::<f64, 2, N>::zeros();
        let mut offset = Vector2::zeros();
        for &(m, j, b) in points {
            jacobian += j * m;
            offset += (b + Vector2::new(0.0, g)) * m;
        }
        let mut rows = SMatrix::<f64, 2, N>::zeros();
        for c in 0..N {
            let col = jacobian.column(c);
            rows[(0, c)] = normal.dot(&col);
            rows[(1, c)] = tangent.dot(&col);
        }
        Support {
            rows,
            offset: Vector2::new(normal.dot(&offset), tangent.dot(&offset)),
            per_push: Vector2::new(-normal.x, -tangent.x),
        }
    }

    /// (normal, tangential) force at acceleration `qdd` under `push`.
    #[inline(always)]
    pub fn at(&self, qdd: &SVector<f64, N>, push: f64) -> (f64, f64) {
        let f = self.rows * qdd + self.offset + self.per_push * push;
        (f.x, f.y)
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
#[inline]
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
#[inline]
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
