//! The spec's linear models built from its printed formulas (spec §1–3) and numbers (spec §6), and
//! small numeric helpers, for the integration tests.
#![allow(dead_code)]

use env_core::rng::Rng;
use nalgebra::{DMatrix, DVector};

pub const G: f64 = 9.81;

/// Ch. 3 parameters (spec §6).
pub struct Ch3 {
    pub m0: f64,
    pub i0: f64,
    pub m1: f64,
    pub i1: f64,
    pub m2: f64,
    pub i2: f64,
    pub r0: f64,
    pub l0: f64,
}

pub const CH3: Ch3 = Ch3 {
    m0: 157.0,
    i0: 20.0,
    m1: 4.0,
    i1: 0.05,
    m2: 61.0,
    i2: 12.0,
    r0: 0.5,
    l0: 0.8,
};

/// A = [[0, I], [−M⁻¹G, 0]], B = [0; M⁻¹S] (spec §4).
pub fn state_space(
    m: &DMatrix<f64>,
    g: &DMatrix<f64>,
    s: &DMatrix<f64>,
) -> (DMatrix<f64>, DMatrix<f64>) {
    let k = m.nrows();
    let minv = m.clone().try_inverse().unwrap();
    let mut a = DMatrix::zeros(2 * k, 2 * k);
    a.view_mut((0, k), (k, k)).fill_with_identity();
    a.view_mut((k, 0), (k, k)).copy_from(&(-&minv * g));
    let mut b = DMatrix::zeros(2 * k, s.ncols());
    b.view_mut((k, 0), (k, s.ncols())).copy_from(&(&minv * s));
    (a, b)
}

/// Flat-foot sagittal linearization (spec §1), q = [θ0, θ1, θ2, l].
pub fn flat_mgs(p: &Ch3) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let l1 = 2.0 * p.r0 + p.l0;
    let m1 = p.m0 * p.r0 * p.r0 + 4.0 * p.m1 * p.r0 * p.r0 + p.m2 * l1 * l1;
    let m2 = p.m2 * p.l0 * l1 + p.i2;
    let m3 = p.m2 * p.l0 * p.l0 + p.i2;
    let i = p.i0 + p.i1 + p.i2;
    let g1 = (p.m1 + p.m2) * G * p.r0;
    let k = p.m2 * G * p.l0;
    #[rustfmt::skip]
    let m = DMatrix::from_row_slice(4, 4, &[
        m1 + i, m2 + p.i1, m2, 0.0,
        m2 + p.i1, m3 + p.i1, m3, 0.0,
        m2, m3, m3, 0.0,
        0.0, 0.0, 0.0, p.m2,
    ]);
    #[rustfmt::skip]
    let g = -DMatrix::from_row_slice(4, 4, &[
        g1 + k, k, k, 0.0,
        k, k - g1, k, 0.0,
        k, k, k, 0.0,
        0.0, 0.0, 0.0, 0.0,
    ]);
    #[rustfmt::skip]
    let s = DMatrix::from_row_slice(4, 2, &[0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0]);
    (m, g, s)
}

pub fn flat_ab() -> (DMatrix<f64>, DMatrix<f64>) {
    let (m, g, s) = flat_mgs(&CH3);
    state_space(&m, &g, &s)
}

/// Geta-foot sagittal linearization (spec §2), q = [θ0, θ2, l], ankle at distance ρ from the axis.
pub fn geta_ab(p: &Ch3, rho: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let lg = p.r0 + rho + p.l0;
    let m1 = p.m0 * p.r0 * p.r0 + p.m1 * (p.r0 + rho).powi(2) + p.m2 * lg * lg;
    let m2 = p.m2 * p.l0 * lg + p.i2;
    let m3 = p.m2 * p.l0 * p.l0 + p.i2;
    let i = p.i0 + p.i1 + p.i2;
    let g1 = (p.m1 + p.m2) * G * rho;
    let k = p.m2 * G * p.l0;
    #[rustfmt::skip]
    let m = DMatrix::from_row_slice(3, 3, &[m1 + i, m2, 0.0, m2, m3, 0.0, 0.0, 0.0, p.m2]);
    #[rustfmt::skip]
    let g = -DMatrix::from_row_slice(3, 3, &[g1 + k, k, 0.0, k, k, 0.0, 0.0, 0.0, 0.0]);
    let s = DMatrix::from_row_slice(3, 2, &[0.0, 0.0, 1.0, 0.0, 0.0, 1.0]);
    state_space(&m, &g, &s)
}

/// Frontal cart-pendulum (spec §3), x = [y, θ, ẏ, θ̇].
pub fn frontal_ab(m_b: f64, m_p: f64, i_p: f64, l0: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let m = DMatrix::from_row_slice(2, 2, &[m_b + m_p, m_p * l0, m_p * l0, m_p * l0 * l0 + i_p]);
    let g = DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 0.0, -m_p * G * l0]);
    let s = DMatrix::from_row_slice(2, 1, &[1.0, 0.0]);
    state_space(&m, &g, &s)
}

/// C = [I 0].
pub fn config_output(k: usize) -> DMatrix<f64> {
    let mut c = DMatrix::zeros(k, 2 * k);
    c.view_mut((0, 0), (k, k)).fill_with_identity();
    c
}

pub fn random_matrix(rng: &mut Rng, r: usize, c: usize) -> DMatrix<f64> {
    DMatrix::from_fn(r, c, |_, _| rng.uniform_in(-1.0, 1.0))
}

/// One classical RK4 step of ẋ = f(x).
pub fn rk4(x: &DVector<f64>, h: f64, f: impl Fn(&DVector<f64>) -> DVector<f64>) -> DVector<f64> {
    let k1 = f(x);
    let k2 = f(&(x + &k1 * (h / 2.0)));
    let k3 = f(&(x + &k2 * (h / 2.0)));
    let k4 = f(&(x + &k3 * h));
    x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
}

pub fn rel_err(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).norm() / b.norm().max(f64::MIN_POSITIVE)
}
