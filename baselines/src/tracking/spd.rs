//! In-place Cholesky factorization and solves on preallocated dense matrices (step 2's hot path;
//! nalgebra's decompositions take their input by value). Column-oriented throughout, so every
//! inner loop runs down a contiguous column of the column-major storage.

use nalgebra::{DMatrix, DVector};

/// Overwrites the lower triangle of `a` with L, a = L Lᵀ (left-looking, column by column). False
/// if `a` is not positive definite.
pub(crate) fn factor(a: &mut DMatrix<f64>) -> bool {
    let n = a.nrows();
    let s = a.as_mut_slice();
    for j in 0..n {
        // Column j, rows j..n: a[j.., j] −= Σ_{k<j} L[j, k] L[j.., k].
        for k in 0..j {
            let ljk = s[k * n + j];
            if ljk != 0.0 {
                let (left, right) = s.split_at_mut(j * n);
                let src = &left[k * n + j..k * n + n];
                for (d, l) in right[j..n].iter_mut().zip(src) {
                    *d -= ljk * l;
                }
            }
        }
        let d = s[j * n + j];
        if d <= 0.0 || !d.is_finite() {
            return false;
        }
        let d = d.sqrt();
        s[j * n + j] = d;
        let inv = 1.0 / d;
        for x in &mut s[j * n + j + 1..(j + 1) * n] {
            *x *= inv;
        }
    }
    true
}

/// Solves L Lᵀ x = b in place for every column of `b`.
pub(crate) fn solve_columns(l: &DMatrix<f64>, b: &mut DMatrix<f64>) {
    let n = l.nrows();
    for c in 0..b.ncols() {
        solve_slice(l.as_slice(), n, &mut b.as_mut_slice()[c * n..(c + 1) * n]);
    }
}

pub(crate) fn solve_vector(l: &DMatrix<f64>, b: &mut DVector<f64>) {
    solve_slice(l.as_slice(), l.nrows(), b.as_mut_slice());
}

fn solve_slice(l: &[f64], n: usize, x: &mut [f64]) {
    // L y = b, column-oriented: y_k = b_k / L_kk, then b_{k+1..} −= L_{k+1.., k} y_k.
    for k in 0..n {
        let col = &l[k * n..(k + 1) * n];
        let yk = x[k] / col[k];
        x[k] = yk;
        if yk != 0.0 {
            for (xi, lik) in x[k + 1..].iter_mut().zip(&col[k + 1..]) {
                *xi -= lik * yk;
            }
        }
    }
    // Lᵀ x = y: x_i = (y_i − L_{i+1.., i} · x_{i+1..}) / L_ii.
    for i in (0..n).rev() {
        let col = &l[i * n..(i + 1) * n];
        let s: f64 = col[i + 1..]
            .iter()
            .zip(&x[i + 1..])
            .map(|(a, b)| a * b)
            .sum();
        x[i] = (x[i] - s) / col[i];
    }
}
