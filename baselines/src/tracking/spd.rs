//! In-place Cholesky factorization and solves on preallocated dense matrices (step 2's hot path;
//! nalgebra's decompositions take their input by value).

use nalgebra::{DMatrix, DVector};

/// Overwrites the lower triangle of `a` with L, a = L Lᵀ. False if `a` is not positive definite.
pub(crate) fn factor(a: &mut DMatrix<f64>) -> bool {
    let n = a.nrows();
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= a[(j, k)] * a[(j, k)];
        }
        if d <= 0.0 || !d.is_finite() {
            return false;
        }
        let d = d.sqrt();
        a[(j, j)] = d;
        for i in j + 1..n {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= a[(i, k)] * a[(j, k)];
            }
            a[(i, j)] = s / d;
        }
    }
    true
}

/// Solves L Lᵀ x = b in place for every column of `b`.
pub(crate) fn solve_columns(l: &DMatrix<f64>, b: &mut DMatrix<f64>) {
    for c in 0..b.ncols() {
        solve_slice(l, b.column_mut(c).as_mut_slice());
    }
}

pub(crate) fn solve_vector(l: &DMatrix<f64>, b: &mut DVector<f64>) {
    solve_slice(l, b.as_mut_slice());
}

fn solve_slice(l: &DMatrix<f64>, x: &mut [f64]) {
    let n = l.nrows();
    for i in 0..n {
        let mut s = x[i];
        for k in 0..i {
            s -= l[(i, k)] * x[k];
        }
        x[i] = s / l[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = x[i];
        for k in i + 1..n {
            s -= l[(k, i)] * x[k];
        }
        x[i] = s / l[(i, i)];
    }
}
