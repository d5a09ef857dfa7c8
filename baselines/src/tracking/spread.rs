//! The load distribution among step 1's optimal forces. Problem (4.14) fixes the wrench ŵ but
//! not the forces: any f in the cones with G f = ŵ is optimal. Algorithm 1's forces combine at
//! most six support points, each a single vertex's force, so they load few vertices and put a
//! foot's centre of pressure on its sole's edge, where the real foot tips at the least error.
//! The tracker moves them toward the least-norm forces G⁺ŵ = Gᵀ(GGᵀ)⁻¹ŵ, as far along the segment
//! as the cones allow. G f stays ŵ along it, and the cones are convex, so the result is still
//! optimal and feasible.

use nalgebra::{Matrix6, Vector6};

use super::WrenchSet;

/// Bisection steps for the largest feasible step (the interval shrinks by 2⁻⁴⁰).
const BISECTIONS: usize = 40;

fn in_cones(set: &WrenchSet, f: &[f64], d: &[f64], alpha: f64) -> bool {
    f.chunks_exact(3)
        .zip(d.chunks_exact(3))
        .enumerate()
        .all(|(i, (a, b))| {
            let (f1, f2, f3) = (
                a[0] + alpha * b[0],
                a[1] + alpha * b[1],
                a[2] + alpha * b[2],
            );
            f1 >= 0.0 && f2.hypot(f3) <= set.mu(i) * f1
        })
}

/// Moves `forces` (in the cones, G f = ŵ) toward G⁺ŵ; `scratch` holds 3N values. Returns the
/// step taken, in [0, 1] (1: the least-norm forces themselves).
pub fn spread(set: &WrenchSet, forces: &mut [f64], scratch: &mut [f64]) -> f64 {
    let n = forces.len();
    let w = set.wrench(forces);
    let mut ggt = Matrix6::zeros();
    for j in 0..n {
        let c = set.column(j);
        ggt += c * c.transpose();
    }
    // A rank-deficient G (e.g. one point contact) has no G⁺ of this form: keep the forces.
    let Some(chol) = ggt.cholesky() else {
        return 0.0;
    };
    let y: Vector6<f64> = chol.solve(&w);
    let d = &mut scratch[..n];
    for j in 0..n {
        d[j] = set.column(j).dot(&y) - forces[j];
    }
    let alpha = if in_cones(set, forces, d, 1.0) {
        1.0
    } else {
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..BISECTIONS {
            let mid = 0.5 * (lo + hi);
            if in_cones(set, forces, d, mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    };
    for (f, dj) in forces.iter_mut().zip(d.iter()) {
        *f += alpha * dj;
    }
    // With G near rank-deficient (an edge: no moment about its line) the solve is inaccurate:
    // keep the forces unless the wrench is still ŵ.
    if (set.wrench(forces) - w).norm() > 1e-9 * w.norm().max(1.0) {
        for (f, dj) in forces.iter_mut().zip(d.iter()) {
            *f -= alpha * dj;
        }
        return 0.0;
    }
    alpha
}
