//! Dense kernels of the torque mapping on preallocated column-major matrices, written so every
//! inner loop runs down a contiguous column: Cholesky factorization and solves, and the products
//! AᵀB and AᵀA. (nalgebra's `Cholesky::solve_mut` and `gemm_tr` took 80 µs and 27 µs for the
//! mapping's 31 × 39 solve and 39 × 39 product; these take a fraction of that.)

use nalgebra::DMatrix;

/// Overwrites the lower triangle of `a` (n × n, symmetric) with L, a = L Lᵀ (left-looking, column
/// oriented). False if `a` is not numerically positive definite.
pub(crate) fn cholesky_in_place(a: &mut DMatrix<f64>) -> bool {
    let n = a.nrows();
    let s = a.as_mut_slice();
    for j in 0..n {
        for k in 0..j {
            let ljk = s[k * n + j];
            if ljk != 0.0 {
                for i in j..n {
                    s[j * n + i] -= ljk * s[k * n + i];
                }
            }
        }
        let d = s[j * n + j];
        if d <= 0.0 || !d.is_finite() {
            return false;
        }
        let inv = 1.0 / d.sqrt();
        for i in j..n {
            s[j * n + i] *= inv;
        }
    }
    true
}

/// Solves L Lᵀ x = b in place (`b` one column of length n).
pub(crate) fn cholesky_solve(l: &DMatrix<f64>, b: &mut [f64]) {
    let n = l.nrows();
    let s = l.as_slice();
    for j in 0..n {
        let col = &s[j * n..(j + 1) * n];
        b[j] /= col[j];
        let x = b[j];
        if x != 0.0 {
            for i in j + 1..n {
                b[i] -= x * col[i];
            }
        }
    }
    for j in (0..n).rev() {
        let col = &s[j * n..(j + 1) * n];
        let mut t = b[j];
        for i in j + 1..n {
            t -= col[i] * b[i];
        }
        b[j] = t / col[j];
    }
}

/// Solves L Lᵀ X = B in place for every column of `b`.
pub(crate) fn cholesky_solve_columns(l: &DMatrix<f64>, b: &mut DMatrix<f64>) {
    let n = b.nrows();
    for col in b.as_mut_slice().chunks_exact_mut(n) {
        cholesky_solve(l, col);
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// out = AᵀB (A: k × m, B: k × n, out: m × n).
pub(crate) fn tr_mul(a: &DMatrix<f64>, b: &DMatrix<f64>, out: &mut DMatrix<f64>) {
    let k = a.nrows();
    let m = a.ncols();
    let (sa, sb) = (a.as_slice(), b.as_slice());
    let so = out.as_mut_slice();
    for (j, bj) in sb.chunks_exact(k).enumerate() {
        for i in 0..m {
            so[j * m + i] = dot(&sa[i * k..(i + 1) * k], bj);
        }
    }
}

/// out = AᵀA (A: k × m, out: m × m, both triangles).
pub(crate) fn gram(a: &DMatrix<f64>, out: &mut DMatrix<f64>) {
    let k = a.nrows();
    let m = a.ncols();
    let sa = a.as_slice();
    for j in 0..m {
        let aj = &sa[j * k..(j + 1) * k];
        for i in j..m {
            let x = dot(&sa[i * k..(i + 1) * k], aj);
            out[(i, j)] = x;
            out[(j, i)] = x;
        }
    }
}
