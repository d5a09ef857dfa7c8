//! sin and cos of one angle together, inlined: the planar models evaluate 2 angles per dynamics
//! evaluation, 8 per SagittalCylinder step, and libm's out-of-line `sin` and `cos` were 15% of the
//! step in the profile of `evals/reports/speed.md`.
//!
//! fdlibm's algorithm as in musl: Cody–Waite reduction by π/2 in three parts (exact to 151 bits for
//! |x| < 2²⁰·π/2), then its minimax kernels on [−π/4, π/4], within 1 ulp of the exact values. Larger or
//! non-finite arguments go to libm.

// The constants are fdlibm's published digits, which round to exactly the doubles it uses.
#![allow(clippy::excessive_precision)]

use std::f64::consts::{FRAC_2_PI as INV_PIO2, FRAC_PI_4 as PIO4};

/// 1.5·2⁵²: adding and subtracting it rounds to the nearest integer (ties to even), with no call
/// to libm's `rint` (baseline x86-64 has no rounding instruction).
const TO_INT: f64 = 6_755_399_441_055_744.0;
/// π/2 split into parts whose products with the quadrant count are exact (musl's `__rem_pio2`).
const PIO2_1: f64 = 1.570_796_326_734_125_614_17e0;
const PIO2_1T: f64 = 6.077_100_506_506_192_249_32e-11;
const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11;
const PIO2_2T: f64 = 2.022_266_248_795_950_631_54e-21;
const PIO2_3: f64 = 2.022_266_248_711_166_455_80e-21;
const PIO2_3T: f64 = 8.478_427_660_368_899_569_97e-32;
/// Past this the three-part reduction loses bits: 2²⁰·π/2.
const MEDIUM: f64 = 1_647_099.331_241_523_6;

const S1: f64 = -1.666_666_666_666_663_243_48e-1;
const S2: f64 = 8.333_333_333_322_489_461_24e-3;
const S3: f64 = -1.984_126_982_985_794_931_34e-4;
const S4: f64 = 2.755_731_370_707_006_767_89e-6;
const S5: f64 = -2.505_076_025_340_686_341_95e-8;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;

const C1: f64 = 4.166_666_666_666_660_190_37e-2;
const C2: f64 = -1.388_888_888_887_410_957_49e-3;
const C3: f64 = 2.480_158_728_947_672_941_78e-5;
const C4: f64 = -2.755_731_435_139_066_330_35e-7;
const C5: f64 = 2.087_572_321_298_174_827_90e-9;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// sin(x + y) for |x + y| ≤ π/4, y the tail of a reduced argument (musl's `__sin`).
#[inline(always)]
fn kernel_sin(x: f64, y: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    let v = z * x;
    x - ((z * (0.5 * y - v * r) - y) - v * S1)
}

/// cos(x + y) for |x + y| ≤ π/4 (musl's `__cos`).
#[inline(always)]
fn kernel_cos(x: f64, y: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    w + (((1.0 - w) - hz) + (z * r - x * y))
}

/// The exponent field of `x`, to see how many bits a reduction step cancelled.
#[inline(always)]
fn exponent(x: f64) -> i64 {
    ((x.to_bits() >> 52) & 0x7ff) as i64
}

/// (n mod 4, y0, y1) with x = n·π/2 + y0 + y1, |y0 + y1| ≤ π/4 (musl's medium-size `__rem_pio2`).
#[inline(always)]
fn reduce(x: f64) -> (u32, f64, f64) {
    let n = (x * INV_PIO2 + TO_INT) - TO_INT;
    let mut r = x - n * PIO2_1;
    let mut w = n * PIO2_1T;
    let mut y0 = r - w;
    let ex = exponent(x);
    if ex - exponent(y0) > 16 {
        // The first part cancelled many bits: a second, and if needed a third.
        let t = r;
        w = n * PIO2_2;
        r = t - w;
        w = n * PIO2_2T - ((t - r) - w);
        y0 = r - w;
        if ex - exponent(y0) > 49 {
            let t = r;
            w = n * PIO2_3;
            r = t - w;
            w = n * PIO2_3T - ((t - r) - w);
            y0 = r - w;
        }
    }
    let y1 = (r - y0) - w;
    ((n as i64 & 3) as u32, y0, y1)
}

/// (sin x, cos x), each within 1 ulp.
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    let a = x.abs();
    if a <= PIO4 {
        return (kernel_sin(x, 0.0), kernel_cos(x, 0.0));
    }
    if !a.is_finite() || a >= MEDIUM {
        return (x.sin(), x.cos());
    }
    let (n, y0, y1) = reduce(x);
    let (s, c) = (kernel_sin(y0, y1), kernel_cos(y0, y1));
    match n {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// How many doubles lie between a and b (0 when equal), across zero too.
    fn ulps(a: f64, b: f64) -> u64 {
        let key = |v: f64| {
            let bits = v.to_bits() as i64;
            if bits < 0 {
                i64::MIN - bits
            } else {
                bits
            }
        };
        key(a).abs_diff(key(b))
    }

    #[test]
    fn agrees_with_libm_within_one_ulp() {
        // Angles the models see (a few radians; the cylinder may roll many turns), the quadrant
        // boundaries, tiny and large arguments up to the reduction's limit and past it.
        let mut rng = Rng::new(11);
        let mut xs: Vec<f64> = (0..200_000).map(|_| rng.uniform_in(-10.0, 10.0)).collect();
        xs.extend((0..20_000).map(|_| rng.uniform_in(-1e6, 1e6)));
        xs.extend((0..2_000).map(|_| rng.uniform_in(-1e-6, 1e-6)));
        for k in -40..=40 {
            let b = k as f64 * std::f64::consts::FRAC_PI_4;
            xs.extend([b, b.next_up(), b.next_down()]);
        }
        xs.extend([0.0, 1e-300, MEDIUM, -MEDIUM, 1e7, 3e300]);
        for &x in &xs {
            let (s, c) = sin_cos(x);
            assert!(
                ulps(s, x.sin()) <= 1,
                "sin({x:e}) = {s:e}, libm {:e}",
                x.sin()
            );
            assert!(
                ulps(c, x.cos()) <= 1,
                "cos({x:e}) = {c:e}, libm {:e}",
                x.cos()
            );
        }
    }

    #[test]
    fn non_finite_arguments_give_nan() {
        for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let (s, c) = sin_cos(x);
            assert!(s.is_nan() && c.is_nan());
        }
        assert_eq!(sin_cos(-0.0).0.to_bits(), (-0.0f64).to_bits());
    }
}
