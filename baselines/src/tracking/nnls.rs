//! Lawson–Hanson non-negative least squares, min ‖A c − b‖ s.t. c ≥ 0, for the at most seven
//! 6-vectors Algorithm 1 holds at a time. Fixed-size storage, no allocation; warm-started from the
//! caller's c so that each outer iteration of Algorithm 1 adds one column to an already optimal set.

use nalgebra::Vector6;

/// Most columns an NNLS problem may have: a full basis of ℝ⁶ plus the new support point.
pub const MAX_COLS: usize = 7;

/// Relative size below which a Householder pivot means the column is in the span of the others.
const RANK_TOL: f64 = 1e-12;

#[derive(Clone, Debug, Default)]
pub struct Nnls {
    passive: [bool; MAX_COLS],
    blocked: [bool; MAX_COLS],
    z: [f64; MAX_COLS],
}

impl Nnls {
    pub fn new() -> Self {
        Self::default()
    }

    /// Solves in place: `c` (length `a.len()`) holds a feasible start on entry (zeros, or the
    /// previous solution padded with zeros) and the solution on exit. Returns b − A c.
    pub fn solve(&mut self, a: &[Vector6<f64>], b: &Vector6<f64>, c: &mut [f64]) -> Vector6<f64> {
        let n = a.len();
        assert!(
            n <= MAX_COLS && c.len() == n,
            "NNLS takes at most {MAX_COLS} columns"
        );
        for j in 0..n {
            if c[j] < 0.0 {
                c[j] = 0.0;
            }
            self.passive[j] = c[j] > 0.0;
            self.blocked[j] = false;
        }
        // Each pass adds one column; a column that cannot enter (dependent, or a rounding-level
        // gradient) is blocked, so the loop ends within a few passes per column.
        for _ in 0..4 * MAX_COLS {
            let r = residual(a, b, c);
            let mut best = (0.0, usize::MAX);
            for j in 0..n {
                if !self.passive[j] && !self.blocked[j] {
                    let wj = a[j].dot(&r);
                    if wj > best.0 {
                        best = (wj, j);
                    }
                }
            }
            let t = best.1;
            if t == usize::MAX {
                return r;
            }
            self.passive[t] = true;
            let mut first = true;
            loop {
                if !least_squares(a, &self.passive[..n], b, &mut self.z) {
                    self.passive[t] = false;
                    self.blocked[t] = true;
                    break;
                }
                if (0..n).all(|j| !self.passive[j] || self.z[j] > 0.0) {
                    for j in 0..n {
                        c[j] = if self.passive[j] { self.z[j] } else { 0.0 };
                    }
                    break;
                }
                if first && self.z[t] <= 0.0 {
                    // The entering column's gradient was rounding noise.
                    self.passive[t] = false;
                    self.blocked[t] = true;
                    break;
                }
                first = false;
                // Step from c towards z until the first passive coefficient hits zero; that one
                // leaves the passive set (explicitly, so rounding cannot keep it at 1e-17).
                let (mut alpha, mut leaving) = (f64::INFINITY, usize::MAX);
                for j in 0..n {
                    if self.passive[j] && self.z[j] <= 0.0 {
                        let ratio = c[j] / (c[j] - self.z[j]);
                        if ratio < alpha {
                            (alpha, leaving) = (ratio, j);
                        }
                    }
                }
                if leaving == usize::MAX {
                    alpha = 0.0;
                }
                for j in 0..n {
                    if self.passive[j] {
                        c[j] += alpha * (self.z[j] - c[j]);
                        if j == leaving || c[j] <= 0.0 {
                            c[j] = 0.0;
                            self.passive[j] = false;
                        }
                    }
                }
            }
        }
        residual(a, b, c)
    }
}

fn residual(a: &[Vector6<f64>], b: &Vector6<f64>, c: &[f64]) -> Vector6<f64> {
    let mut r = *b;
    for (aj, &cj) in a.iter().zip(c) {
        if cj != 0.0 {
            r -= aj * cj;
        }
    }
    r
}

/// Unconstrained least squares on the columns with `use_col[j]`, by Householder QR; writes the
/// coefficients into `out` (zeros elsewhere). False if those columns are (numerically) dependent.
pub(crate) fn least_squares(
    a: &[Vector6<f64>],
    use_col: &[bool],
    b: &Vector6<f64>,
    out: &mut [f64; MAX_COLS],
) -> bool {
    let mut idx = [0usize; MAX_COLS];
    let mut p = 0;
    for (j, &u) in use_col.iter().enumerate() {
        if u {
            idx[p] = j;
            p += 1;
        }
    }
    out.fill(0.0);
    if p == 0 {
        return true;
    }
    if p > 6 {
        return false;
    }
    let mut m = [[0.0f64; 6]; MAX_COLS];
    let mut col_norm = [0.0f64; MAX_COLS];
    for k in 0..p {
        m[k].copy_from_slice(a[idx[k]].as_slice());
        col_norm[k] = a[idx[k]].norm();
    }
    let mut rhs = [0.0f64; 6];
    rhs.copy_from_slice(b.as_slice());
    for k in 0..p {
        let norm = (k..6).map(|i| m[k][i] * m[k][i]).sum::<f64>().sqrt();
        if norm <= RANK_TOL * col_norm[k] || norm == 0.0 {
            return false;
        }
        let alpha = if m[k][k] > 0.0 { -norm } else { norm };
        let mut v = [0.0f64; 6];
        v[k..6].copy_from_slice(&m[k][k..6]);
        v[k] -= alpha;
        let vv: f64 = (k..6).map(|i| v[i] * v[i]).sum();
        let reflect = |x: &mut [f64; 6]| {
            let s = 2.0 * (k..6).map(|i| v[i] * x[i]).sum::<f64>() / vv;
            for i in k..6 {
                x[i] -= s * v[i];
            }
        };
        for col in m.iter_mut().take(p).skip(k + 1) {
            reflect(col);
        }
        reflect(&mut rhs);
        m[k][k] = alpha;
    }
    for k in (0..p).rev() {
        let mut s = rhs[k];
        for l in k + 1..p {
            s -= m[l][k] * out[idx[l]];
        }
        out[idx[k]] = s / m[k][k];
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use env_core::rng::Rng;

    fn random_cols(rng: &mut Rng, n: usize) -> Vec<Vector6<f64>> {
        (0..n)
            .map(|_| Vector6::from_fn(|_, _| rng.normal()))
            .collect()
    }

    /// KKT conditions of NNLS: c ≥ 0, gradient Aᵀr ≤ 0 on zero coefficients and = 0 on positive ones.
    #[test]
    fn solutions_satisfy_kkt() {
        let mut rng = Rng::new(11);
        let mut nnls = Nnls::new();
        for trial in 0..2000 {
            let n = 1 + trial % MAX_COLS;
            let a = random_cols(&mut rng, n);
            let b = Vector6::from_fn(|_, _| rng.normal());
            let mut c = vec![0.0; n];
            let r = nnls.solve(&a, &b, &mut c);
            assert!(
                (b - a
                    .iter()
                    .zip(&c)
                    .fold(Vector6::zeros(), |s, (aj, cj)| s + aj * *cj)
                    - r)
                    .norm()
                    < 1e-12
            );
            for j in 0..n {
                let g = a[j].dot(&r);
                assert!(c[j] >= 0.0);
                if c[j] > 0.0 {
                    assert!(
                        g.abs() < 1e-10,
                        "trial {trial}: gradient {g} on active column {j}"
                    );
                } else {
                    assert!(g < 1e-10, "trial {trial}: gradient {g} on zero column {j}");
                }
            }
        }
    }

    /// Warm starts from a previous optimum reach the same optimum as a cold start.
    #[test]
    fn warm_start_matches_cold_start() {
        let mut rng = Rng::new(5);
        let mut nnls = Nnls::new();
        for _ in 0..500 {
            let a = random_cols(&mut rng, 6);
            let b = Vector6::from_fn(|_, _| rng.normal());
            let mut c5 = vec![0.0; 5];
            nnls.solve(&a[..5], &b, &mut c5);
            let mut warm = c5.clone();
            warm.push(0.0);
            let rw = nnls.solve(&a, &b, &mut warm);
            let mut cold = vec![0.0; 6];
            let rc = nnls.solve(&a, &b, &mut cold);
            assert!((rw.norm() - rc.norm()).abs() < 1e-12);
        }
    }

    #[test]
    fn least_squares_matches_nalgebra_svd() {
        let mut rng = Rng::new(3);
        for p in 1..=6 {
            let a = random_cols(&mut rng, p);
            let b = Vector6::from_fn(|_, _| rng.normal());
            let mut out = [0.0; MAX_COLS];
            assert!(least_squares(&a, &vec![true; p], &b, &mut out));
            let m = nalgebra::DMatrix::from_fn(6, p, |i, j| a[j][i]);
            let reference = m
                .svd(true, true)
                .solve(&nalgebra::DVector::from_column_slice(b.as_slice()), 1e-14)
                .unwrap();
            for j in 0..p {
                assert!((out[j] - reference[j]).abs() < 1e-10);
            }
        }
        // A dependent column is reported, not solved.
        let a = [Vector6::repeat(1.0), Vector6::repeat(2.0)];
        let mut out = [0.0; MAX_COLS];
        assert!(!least_squares(
            &a,
            &[true, true],
            &Vector6::repeat(1.0),
            &mut out
        ));
    }
}
