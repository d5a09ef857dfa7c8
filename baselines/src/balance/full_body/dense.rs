//! Dense kernels of the torque mapping on preallocated column-major matrices. Every inner loop is
//! an axpy down a contiguous column or a dot product with four independent partial sums, so the
//! compiler vectorizes it and no loop waits on a single running sum's add latency. (nalgebra's
//! `Cholesky::solve_mut` and `gemm_tr` took 80 µs and 27 µs for the mapping's 31 × 39 solve and
//! 39 × 39 product; sequential dot products took 105 µs for the whole control step.)

use nalgebra::DMatrix;

/// Factors the symmetric `a + shift·I` (n × n; only its lower triangle is read) as L Lᵀ into `l`:
/// L in the lower triangle and Lᵀ in the upper one, so both triangular solves of [`cholesky_solve`]
/// run down columns. Left-looking, column oriented. False if the matrix is not numerically positive
/// definite. `a` is left as it was, so a failed factorization can be retried with a larger shift.
pub(crate) fn cholesky(a: &DMatrix<f64>, shift: f64, l: &mut DMatrix<f64>) -> bool {
    let n = a.nrows();
    let sa = a.as_slice();
    let s = l.as_mut_slice();
    for j in 0..n {
        let (done, rest) = s.split_at_mut(j * n);
        let col = &mut rest[j..n];
        col.copy_from_slice(&sa[j * n + j..(j + 1) * n]);
        col[0] += shift;
        for k in 0..j {
            let ljk = done[k * n + j];
            if ljk != 0.0 {
                axpy(-ljk, &done[k * n + j..(k + 1) * n], col);
            }
        }
        let d = col[0];
        if d <= 0.0 || !d.is_finite() {
            return false;
        }
        let inv = 1.0 / d.sqrt();
        for x in col.iter_mut() {
            *x *= inv;
        }
        // Row j of Lᵀ: L[i, j] into (j, i) of the later columns i.
        for i in j + 1..n {
            rest[(i - j) * n + j] = rest[i];
        }
    }
    true
}

/// y += alpha·x.
#[inline]
fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// Solves L Lᵀ x = b in place, `l` from [`cholesky`], `b` one column of length n whose entries
/// before `first` are zero (a unit vector's forward sweep starts at its one).
pub(crate) fn cholesky_solve(l: &DMatrix<f64>, b: &mut [f64], first: usize) {
    let n = l.nrows();
    let s = l.as_slice();
    // L z = b: z_j, then remove it from the rows below, down column j of L.
    for j in first..n {
        let col = &s[j * n..(j + 1) * n];
        let x = b[j] / col[j];
        b[j] = x;
        if x != 0.0 {
            axpy(-x, &col[j + 1..], &mut b[j + 1..]);
        }
    }
    // Lᵀ x = z: x_j, then remove it from the rows above, down column j of Lᵀ (the upper triangle).
    for j in (0..n).rev() {
        let col = &s[j * n..(j + 1) * n];
        let x = b[j] / col[j];
        b[j] = x;
        if x != 0.0 {
            let (above, _) = b.split_at_mut(j);
            axpy(-x, &col[..j], above);
        }
    }
}

/// Solves L Lᵀ X = B in place for every column of the row-major `x` (n × m, row i is
/// `x[i * m..(i + 1) * m]`), `l` from [`cholesky`]. Each step is an axpy along a row of all the
/// right-hand sides at once. `first[c]` is the row above which column c of B is zero,
/// non-decreasing in c, so the forward sweep runs only over the columns already reached.
pub(crate) fn cholesky_solve_rows(l: &DMatrix<f64>, x: &mut [f64], first: &[usize]) {
    let n = l.nrows();
    let m = first.len();
    let s = l.as_slice();
    let mut active = 0;
    for j in 0..n {
        while active < m && first[active] <= j {
            active += 1;
        }
        let col = &s[j * n..(j + 1) * n];
        let (head, tail) = x.split_at_mut((j + 1) * m);
        let row = &mut head[j * m..j * m + active];
        let inv = 1.0 / col[j];
        for v in row.iter_mut() {
            *v *= inv;
        }
        for (i, below) in tail.chunks_exact_mut(m).enumerate() {
            let lij = col[j + 1 + i];
            if lij != 0.0 {
                axpy(-lij, row, &mut below[..active]);
            }
        }
    }
    for j in (0..n).rev() {
        let col = &s[j * n..(j + 1) * n];
        let (head, tail) = x.split_at_mut(j * m);
        let row = &mut tail[..m];
        let inv = 1.0 / col[j];
        for v in row.iter_mut() {
            *v *= inv;
        }
        // L[j, i] for i < j, from the mirrored upper triangle.
        for (i, above) in head.chunks_exact_mut(m).enumerate() {
            let lji = col[i];
            if lji != 0.0 {
                axpy(-lji, row, above);
            }
        }
    }
}

/// Σ aᵢbᵢ with four partial sums.
#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    let mut acc = [0.0; 4];
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    (acc[0] + acc[2]) + (acc[1] + acc[3]) + tail
}

/// The lower triangle of AᵀA (A: k × m, out: m × m; the upper triangle is not written).
pub(crate) fn gram_lower(a: &DMatrix<f64>, out: &mut DMatrix<f64>) {
    let k = a.nrows();
    let m = a.ncols();
    let sa = a.as_slice();
    let so = out.as_mut_slice();
    for j in 0..m {
        let aj = &sa[j * k..(j + 1) * k];
        for i in j..m {
            so[j * m + i] = dot(&sa[i * k..(i + 1) * k], aj);
        }
    }
}
