//! Support functions against dense sampling of U_i (spec §8.2).

use env_core::rng::Rng;
use nalgebra::{DMatrix, Vector6};

use crate::tracking::problems::{foot_soles, random_points};
use crate::tracking::{ForceNorm, Total, WrenchSet};

/// A grid over U for one cone: (a) f1 = 1 with the tangential disk; (b) unit vectors in the cone.
fn unit_forces(norm: ForceNorm, mu: f64, n_r: usize, n_phi: usize) -> Vec<[f64; 3]> {
    let mut out = Vec::with_capacity(n_r * n_phi + 1);
    for a in 0..=n_r {
        let rho = a as f64 / n_r as f64;
        for b in 0..n_phi {
            let phi = std::f64::consts::TAU * b as f64 / n_phi as f64;
            let f = match norm {
                ForceNorm::Normal => [1.0, mu * rho * phi.cos(), mu * rho * phi.sin()],
                ForceNorm::Magnitude => {
                    let theta = rho * mu.atan();
                    [
                        theta.cos(),
                        theta.sin() * phi.cos(),
                        theta.sin() * phi.sin(),
                    ]
                }
            };
            out.push(f);
        }
    }
    out
}

fn check_set(g: &DMatrix<f64>, mu: f64, rng: &mut Rng) {
    let n = g.ncols() / 3;
    for norm in [ForceNorm::Normal, ForceNorm::Magnitude] {
        let grid = unit_forces(norm, mu, 60, 240);
        for total in [Total::Sum, Total::Max] {
            let set = WrenchSet::new(g, &[mu], norm, total).unwrap();
            let mut gen = vec![0.0; 3 * n];
            for _ in 0..20 {
                let u = Vector6::from_fn(|_, _| rng.normal()).normalize();
                // Sampled support of each W_i; W's from the union or the Minkowski sum with {0}.
                let per: Vec<f64> = (0..n)
                    .map(|i| {
                        grid.iter()
                            .map(|f| {
                                (0..3)
                                    .map(|k| {
                                        f[k] * g.column(3 * i + k).dot(
                                            &nalgebra::DVector::from_column_slice(u.as_slice()),
                                        )
                                    })
                                    .sum::<f64>()
                            })
                            .fold(f64::NEG_INFINITY, f64::max)
                    })
                    .collect();
                let sampled = match total {
                    Total::Sum => per.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                    Total::Max => per.iter().map(|h| h.max(0.0)).sum(),
                };
                let (h, s) = set.support(&u, &mut gen);
                let scale = set.scale();
                // h_W bounds every sample and the grid gets within its resolution of it.
                assert!(
                    h >= sampled - 1e-12 * scale,
                    "{norm:?} {total:?}: h {h} < sample {sampled}"
                );
                assert!(
                    h - sampled < 2e-3 * scale,
                    "{norm:?} {total:?}: h {h} vs sample {sampled}"
                );
                assert!((set.support_value(&u) - h).abs() <= 1e-12 * scale);
                // s_W attains h_W, and its generator is a point of W with that wrench.
                assert!((u.dot(&s) - h).abs() < 1e-12 * scale);
                assert!((set.wrench(&gen) - s).norm() < 1e-12 * scale);
                let norms: Vec<f64> = gen.chunks_exact(3).map(|f| set.force_norm(f)).collect();
                for f in gen.chunks_exact(3) {
                    assert!(
                        (f[1] * f[1] + f[2] * f[2]).sqrt() <= mu * f[0] * (1.0 + 1e-12) + 1e-15
                    );
                }
                match total {
                    Total::Sum => {
                        assert!((norms.iter().sum::<f64>() - 1.0).abs() < 1e-12);
                        assert_eq!(norms.iter().filter(|v| **v > 0.0).count(), 1);
                    }
                    Total::Max => {
                        assert!(norms.iter().all(|v| *v == 0.0 || (v - 1.0).abs() < 1e-12));
                    }
                }
            }
        }
    }
}

#[test]
fn support_matches_dense_sampling_on_foot_soles() {
    let mut rng = Rng::new(21);
    for feet in [1, 2] {
        let g = foot_soles(&mut rng, feet);
        check_set(&g, 0.6, &mut rng);
    }
}

#[test]
fn support_matches_dense_sampling_on_random_points() {
    let mut rng = Rng::new(22);
    for n in [2, 5] {
        let g = random_points(&mut rng, n);
        let mu = rng.uniform_in(0.3, 1.0);
        check_set(&g, mu, &mut rng);
    }
}

#[test]
fn bad_inputs_name_the_parameter() {
    let g = DMatrix::zeros(6, 7);
    let e = WrenchSet::new(&g, &[0.5], ForceNorm::Normal, Total::Sum).unwrap_err();
    assert!(e.to_string().starts_with("G must have shape"), "{e}");
    let g = DMatrix::from_element(5, 6, 1.0);
    assert!(WrenchSet::new(&g, &[0.5], ForceNorm::Normal, Total::Sum).is_err());
    let g = DMatrix::from_element(6, 6, 1.0);
    let e = WrenchSet::new(&g, &[0.0], ForceNorm::Normal, Total::Sum).unwrap_err();
    assert!(e.to_string().contains("mu"), "{e}");
    let e = WrenchSet::new(&g, &[0.5, 0.5, 0.5], ForceNorm::Normal, Total::Sum).unwrap_err();
    assert!(e.to_string().contains("mu"), "{e}");
    let mut g = g;
    g[(2, 3)] = f64::NAN;
    let e = WrenchSet::new(&g, &[0.5], ForceNorm::Normal, Total::Sum).unwrap_err();
    assert!(e.to_string().contains("G"), "{e}");
}
