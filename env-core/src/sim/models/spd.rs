//! Factorization and solve of the small symmetric positive definite mass matrices of the planar models.
//!
//! nalgebra's `cholesky()` is generic over storage and sizes; for the 2×2 to 4×4 matrices here it cost
//! more than building M and h together (profile of the SagittalCylinder-v0 batch). This fixed-size
//! version unrolls completely and reads only the lower triangle, and its factor can be kept for
//! another right-hand side at the same state (see [`super::Dynamics`]).

use nalgebra::{SMatrix, SVector};

/// M = L D Lᵀ (unit lower L, diagonal D) of a symmetric positive definite M, kept to solve for several
/// right-hand sides. LDLᵀ rather than Cholesky's L Lᵀ: no square roots, whose latency, one per column
/// in series, dominated the factorization.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpdFactor<const N: usize> {
    /// Strictly lower part of L, row-major.
    l: [[f64; N]; N],
    /// 1 / D_jj, so the solve multiplies instead of divides.
    inv_d: [f64; N],
}

impl<const N: usize> SpdFactor<N> {
    /// The factor of M's lower triangle; `None` when M is not positive definite (only possible for a
    /// non-finite state).
    #[inline(always)]
    pub fn new(m: &SMatrix<f64, N, N>) -> Option<Self> {
        let mut l = [[0.0f64; N]; N];
        // ld[i][k] = L_ik D_k, the products every later entry of row i needs.
        let mut ld = [[0.0f64; N]; N];
        let mut inv_d = [0.0f64; N];
        for j in 0..N {
            let mut d = m[(j, j)];
            for k in 0..j {
                d -= l[j][k] * ld[j][k];
            }
            if d.is_nan() || d <= 0.0 {
                return None;
            }
            inv_d[j] = 1.0 / d;
            for i in j + 1..N {
                let mut s = m[(i, j)];
                for k in 0..j {
                    s -= ld[i][k] * l[j][k];
                }
                ld[i][j] = s;
                l[i][j] = s * inv_d[j];
            }
        }
        Some(SpdFactor { l, inv_d })
    }

    /// x with L D Lᵀ x = b.
    #[inline(always)]
    pub fn solve(&self, b: &SVector<f64, N>) -> SVector<f64, N> {
        let l = &self.l;
        let mut y = [0.0f64; N];
        for i in 0..N {
            let mut s = b[i];
            for k in 0..i {
                s -= l[i][k] * y[k];
            }
            y[i] = s;
        }
        let mut x = SVector::<f64, N>::zeros();
        for i in (0..N).rev() {
            let mut s = y[i] * self.inv_d[i];
            for k in i + 1..N {
                s -= l[k][i] * x[k];
            }
            x[i] = s;
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix4, Vector4};

    #[test]
    fn matches_nalgebra_cholesky() {
        // A well-conditioned SPD matrix A Aᵀ + I from fixed entries, against nalgebra's factorization.
        let a = Matrix4::new(
            0.3, -1.2, 0.5, 2.0, 1.1, 0.4, -0.7, 0.2, -0.6, 0.9, 1.5, -0.3, 0.8, 0.1, 0.2, 1.7,
        );
        let m = a * a.transpose() + Matrix4::identity();
        let b = Vector4::new(1.0, -2.0, 0.5, 3.0);
        let x = SpdFactor::new(&m).unwrap().solve(&b);
        let reference = m.cholesky().unwrap().solve(&b);
        assert!((x - reference).norm() <= 1e-13 * reference.norm());
        assert!((m * x - b).norm() <= 1e-12 * b.norm());
    }

    #[test]
    fn indefinite_or_nan_is_refused() {
        let m = Matrix4::from_diagonal(&Vector4::new(1.0, -1.0, 1.0, 1.0));
        assert!(SpdFactor::new(&m).is_none());
        let mut m = Matrix4::identity();
        m[(2, 1)] = f64::NAN;
        assert!(SpdFactor::new(&m).is_none());
    }
}
