//! The matrix exponential by Padé approximation with scaling and squaring (Higham 2005, "The
//! scaling and squaring method for the matrix exponential revisited", Algorithm 2.3): the degree
//! m ∈ {3, 5, 7, 9, 13} is the lowest whose backward-error bound θ_m covers ‖A‖₁, and above θ₁₃
//! the matrix is scaled by 2⁻ˢ and the result squared s times.

use super::{validate, ControlError};
use nalgebra::DMatrix;

const THETA: [(usize, f64); 4] = [
    (3, 1.495_585_217_958_292e-2),
    (5, 2.539_398_330_063_23e-1),
    (7, 9.504_178_996_162_932e-1),
    (9, 2.097_847_961_257_068),
];
const THETA_13: f64 = 5.371_920_351_148_152;

const B3: [f64; 4] = [120.0, 60.0, 12.0, 1.0];
const B5: [f64; 6] = [30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0];
const B7: [f64; 8] = [
    17_297_280.0,
    8_648_640.0,
    1_995_840.0,
    277_200.0,
    25_200.0,
    1_512.0,
    56.0,
    1.0,
];
const B9: [f64; 10] = [
    17_643_225_600.0,
    8_821_612_800.0,
    2_075_673_600.0,
    302_702_400.0,
    30_270_240.0,
    2_162_160.0,
    110_880.0,
    3_960.0,
    90.0,
    1.0,
];
const B13: [f64; 14] = [
    64_764_752_532_480_000.0,
    32_382_376_266_240_000.0,
    7_771_770_303_897_600.0,
    1_187_353_796_428_800.0,
    129_060_195_264_000.0,
    10_559_470_521_600.0,
    670_442_572_800.0,
    33_522_128_640.0,
    1_323_241_920.0,
    40_840_800.0,
    960_960.0,
    16_380.0,
    182.0,
    1.0,
];

fn norm1(a: &DMatrix<f64>) -> f64 {
    a.column_iter()
        .map(|c| c.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// e^A of a square matrix.
pub fn expm(a: &DMatrix<f64>) -> Result<DMatrix<f64>, ControlError> {
    let n = validate::square("A", a)?;
    let id = DMatrix::<f64>::identity(n, n);
    let norm = norm1(a);
    for &(m, theta) in &THETA {
        if norm <= theta {
            let coeffs: &[f64] = match m {
                3 => &B3,
                5 => &B5,
                7 => &B7,
                _ => &B9,
            };
            let (u, v) = pade_low(a, coeffs, &id);
            return pade_quotient(&u, &v);
        }
    }
    let s = if norm > THETA_13 {
        (norm / THETA_13).log2().ceil() as i32
    } else {
        0
    };
    let scaled = a * 2f64.powi(-s);
    let (u, v) = pade_13(&scaled, &id);
    let mut r = pade_quotient(&u, &v)?;
    for _ in 0..s {
        r = &r * &r;
    }
    Ok(r)
}

/// Odd and even parts U, V of the degree-m Padé numerator for m ≤ 9.
fn pade_low(a: &DMatrix<f64>, b: &[f64], id: &DMatrix<f64>) -> (DMatrix<f64>, DMatrix<f64>) {
    let a2 = a * a;
    let mut u_even = id * b[1];
    let mut v = id * b[0];
    let mut power = id.clone();
    for k in 1..b.len() / 2 {
        power = &power * &a2;
        u_even += &power * b[2 * k + 1];
        v += &power * b[2 * k];
    }
    (a * u_even, v)
}

fn pade_13(a: &DMatrix<f64>, id: &DMatrix<f64>) -> (DMatrix<f64>, DMatrix<f64>) {
    let b = &B13;
    let a2 = a * a;
    let a4 = &a2 * &a2;
    let a6 = &a4 * &a2;
    let u_inner = &a6 * (&a6 * b[13] + &a4 * b[11] + &a2 * b[9])
        + &a6 * b[7]
        + &a4 * b[5]
        + &a2 * b[3]
        + id * b[1];
    let u = a * u_inner;
    let v = &a6 * (&a6 * b[12] + &a4 * b[10] + &a2 * b[8])
        + &a6 * b[6]
        + &a4 * b[4]
        + &a2 * b[2]
        + id * b[0];
    (u, v)
}

/// r = (V − U)⁻¹ (V + U).
fn pade_quotient(u: &DMatrix<f64>, v: &DMatrix<f64>) -> Result<DMatrix<f64>, ControlError> {
    (v - u)
        .lu()
        .solve(&(v + u))
        .ok_or_else(|| ControlError::InvalidValue {
            name: "A",
            reason: "the Padé denominator is singular (the matrix is too badly scaled for expm)"
                .into(),
        })
}

/// Zero-order-hold discretization (spec §4): [[Φ, Γ], [0, I]] = expm([[A, B], [0, 0]] Δt), so that
/// x_{k+1} = Φ x_k + Γ u_k is exact for u held constant over the step.
pub fn discretize_zoh(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    dt: f64,
) -> Result<(DMatrix<f64>, DMatrix<f64>), ControlError> {
    let n = validate::square("A", a)?;
    if b.nrows() != n || b.ncols() == 0 {
        return Err(ControlError::Shape {
            name: "B",
            expected: format!("({n}, m) with m >= 1"),
            got: b.shape(),
        });
    }
    validate::finite("B", b)?;
    validate::positive_dt(dt)?;
    let m = b.ncols();
    let mut aug = DMatrix::<f64>::zeros(n + m, n + m);
    aug.view_mut((0, 0), (n, n)).copy_from(&(a * dt));
    aug.view_mut((0, n), (n, m)).copy_from(&(b * dt));
    let e = expm(&aug)?;
    Ok((
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, m)).into_owned(),
    ))
}
