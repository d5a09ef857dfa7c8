//! The load spread keeps step 1's wrench and the cones, and reaches the least-norm forces when
//! they are feasible.

use env_core::rng::Rng;
use nalgebra::{DMatrix, Matrix3, Vector3, Vector6};

use crate::tracking::problems::{foot_soles, point_columns, reachable_wrench};
use crate::tracking::spread::spread;
use crate::tracking::{Algorithm1, ContactForces, ForceNorm, Total, WrenchSet};

#[test]
fn spread_keeps_the_wrench_and_the_cones() {
    let mut rng = Rng::new(21);
    let mut alg = Algorithm1::new();
    let mut out = ContactForces::zeros(8);
    let mut scratch = vec![0.0; 24];
    for k in 0..200 {
        let g = foot_soles(&mut rng, 1 + k % 2);
        let mu = rng.uniform_in(0.3, 1.0);
        let w = reachable_wrench(&mut rng, &g, mu);
        let set = WrenchSet::new(&g, &[mu], ForceNorm::Normal, Total::Sum).unwrap();
        alg.solve(&set, &w, &mut out).unwrap();
        let before = set.wrench(&out.forces);
        let alpha = spread(&set, &mut out.forces, &mut scratch);
        assert!((0.0..=1.0).contains(&alpha));
        assert!((set.wrench(&out.forces) - before).norm() <= 1e-9 * before.norm());
        for (i, f) in out.forces.chunks_exact(3).enumerate() {
            assert!(f[0] >= 0.0 && f[1].hypot(f[2]) <= set.mu(i) * f[0] * (1.0 + 1e-12));
        }
    }
}

#[test]
fn a_weight_on_level_soles_is_shared_by_every_corner() {
    // Eight corners of two level soles, a vertical weight through their centre: Algorithm 1 loads
    // a few corners; the least-norm forces put 1/8 of the weight on each.
    let mut g = DMatrix::zeros(6, 24);
    let frame = Matrix3::from_columns(&[Vector3::z(), Vector3::x(), Vector3::y()]);
    let mut i = 0;
    for y in [0.1, -0.1] {
        for (x, dy) in [(-0.06, -0.05), (-0.06, 0.05), (0.19, 0.05), (0.19, -0.05)] {
            point_columns(&mut g, i, &Vector3::new(x, y + dy, -0.9), &frame);
            i += 1;
        }
    }
    let weight = 637.65;
    // Equal vertical forces are Gᵀy for y = (0, 0, weight/8, 0, 0, 0): the least-norm forces.
    let mut f = vec![0.0; 24];
    for c in 0..8 {
        f[3 * c] = weight / 8.0;
    }
    let set = WrenchSet::new(&g, &[0.8], ForceNorm::Normal, Total::Sum).unwrap();
    let w: Vector6<f64> = set.wrench(&f);
    let mut out = ContactForces::zeros(8);
    Algorithm1::new().solve(&set, &w, &mut out).unwrap();
    let loaded = |f: &[f64]| f.chunks_exact(3).filter(|c| c[0] > 1e-6 * weight).count();
    eprintln!("Algorithm 1 loads {} of 8 corners", loaded(&out.forces));
    let alpha = spread(&set, &mut out.forces, &mut [0.0; 24]);
    assert_eq!(alpha, 1.0);
    for c in out.forces.chunks_exact(3) {
        assert!(
            (c[0] - weight / 8.0).abs() < 1e-9 * weight && c[1].abs() + c[2].abs() < 1e-9 * weight
        );
    }
}
