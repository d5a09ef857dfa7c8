//! Step 1: Algorithm 1 (both norms, both W) against clarabel's SOCP on random problems, and the
//! minimum-force strategies against clarabel's minimum-force programs.

use std::time::Instant;

use env_core::rng::Rng;
use nalgebra::Vector6;

use crate::tracking::problems::{
    foot_soles, mixed, random_points, reachable_wrench, weight_wrench,
};
use crate::tracking::{
    socp, Algorithm1, ContactForces, ForceNorm, MinForceStrategy, Total, WrenchSet,
};

fn assert_in_cones(set: &WrenchSet, out: &ContactForces, context: &str) {
    for (i, f) in out.forces.chunks_exact(3).enumerate() {
        let t = (f[1] * f[1] + f[2] * f[2]).sqrt();
        assert!(
            f[0] >= 0.0 && t <= set.mu(i) * f[0] * (1.0 + 1e-12),
            "{context}: force {i} = {f:?} outside its cone (mu {})",
            set.mu(i)
        );
    }
}

/// Compares the optimal residual ‖w − G f‖ of Algorithm 1 with clarabel's on `count` problems.
fn residuals_agree(count: usize, seed: u64) {
    let mut rng = Rng::new(seed);
    let mut alg = Algorithm1::new();
    let mut out = ContactForces::zeros(1);
    let (mut worst, mut worst_at) = (0.0f64, 0);
    let (mut t_alg, mut t_ref, mut iters, mut max_iters, mut infeasible) =
        (0.0, 0.0, 0usize, 0usize, 0usize);
    let mut solves = 0usize;
    for index in 0..count {
        let p = mixed(&mut rng, index);
        let w_norm = p.w.norm();
        let set = WrenchSet::new(&p.g, &[p.mu], ForceNorm::Normal, Total::Sum).unwrap();
        let start = Instant::now();
        let reference = socp::project(&set, &p.w).unwrap();
        t_ref += start.elapsed().as_secs_f64();
        if reference.residual > 1e-6 * w_norm {
            infeasible += 1;
        }
        for norm in [ForceNorm::Normal, ForceNorm::Magnitude] {
            for total in [Total::Sum, Total::Max] {
                let set = WrenchSet::new(&p.g, &[p.mu], norm, total).unwrap();
                alg.solve(&set, &p.w, &mut out).unwrap();
                t_alg += out.solve_time;
                iters += out.iterations;
                max_iters = max_iters.max(out.iterations);
                solves += 1;
                assert_in_cones(&set, &out, &format!("problem {index}"));
                let err = (out.residual - reference.residual).abs() / w_norm;
                if err > worst {
                    worst = err;
                    worst_at = index;
                }
                assert!(
                    err <= 1e-6,
                    "problem {index} ({norm:?}, {total:?}): Algorithm 1 residual {} vs clarabel {} (|w| {w_norm})",
                    out.residual,
                    reference.residual
                );
            }
        }
    }
    eprintln!(
        "{count} problems ({infeasible} unreachable): worst |Δresidual|/|w| = {worst:.2e} (problem {worst_at}); \
         Algorithm 1 {:.1} us/solve, mean {:.1} / max {max_iters} iterations; clarabel {:.1} us/solve",
        1e6 * t_alg / solves as f64,
        iters as f64 / solves as f64,
        1e6 * t_ref / count as f64
    );
}

#[test]
fn algorithm1_matches_clarabel_on_1000_problems() {
    residuals_agree(1000, 1);
}

#[test]
#[ignore = "10,000 problems: run with --ignored (about 30 s in the dev profile)"]
fn algorithm1_matches_clarabel_on_10000_problems() {
    residuals_agree(10_000, 2);
}

#[test]
fn reachable_targets_are_reproduced_exactly() {
    let mut rng = Rng::new(3);
    let mut alg = Algorithm1::new();
    let mut out = ContactForces::zeros(1);
    for _ in 0..300 {
        let g = foot_soles(&mut rng, 2);
        let w = reachable_wrench(&mut rng, &g, 0.7);
        let set = WrenchSet::new(&g, &[0.7], ForceNorm::Normal, Total::Sum).unwrap();
        alg.solve(&set, &w, &mut out).unwrap();
        assert!(out.residual <= 1e-9 * w.norm(), "residual {}", out.residual);
    }
}

#[test]
fn polar_cone_target_gives_zero_force() {
    // Pulling a foot into the ground is not possible: any target in the polar cone maps to f = 0.
    let mut rng = Rng::new(4);
    let g = foot_soles(&mut rng, 1);
    let set = WrenchSet::new(&g, &[0.5], ForceNorm::Magnitude, Total::Sum).unwrap();
    let mut alg = Algorithm1::new();
    let mut out = ContactForces::zeros(1);
    let w = Vector6::new(0.0, 0.0, -600.0, 0.0, 0.0, 0.0);
    alg.solve(&set, &w, &mut out).unwrap();
    assert!(out.forces.iter().all(|f| *f == 0.0));
    assert!((out.residual - 600.0).abs() < 1e-12);
    let reference = socp::project(&set, &w).unwrap();
    assert!((reference.residual - 600.0).abs() < 1e-6);
}

/// Minimum σ of Algorithm 1's strategies against clarabel's program for the same wrench.
fn min_force_agrees(reachable: bool, count: usize, seed: u64) -> f64 {
    let mut rng = Rng::new(seed);
    let mut alg = Algorithm1::new();
    let mut out = ContactForces::zeros(1);
    let mut worst = 0.0f64;
    let mut facet_steps = 0;
    for index in 0..count {
        let mu = rng.uniform_in(0.3, 1.0);
        let g = if index % 2 == 0 {
            foot_soles(&mut rng, 1 + (index / 2) % 2)
        } else {
            random_points(&mut rng, 2 + (index / 2) % 7)
        };
        let w = if reachable {
            reachable_wrench(&mut rng, &g, mu)
        } else {
            weight_wrench(&mut rng)
        };
        for norm in [ForceNorm::Normal, ForceNorm::Magnitude] {
            for total in [Total::Sum, Total::Max] {
                let set = WrenchSet::new(&g, &[mu], norm, total).unwrap();
                alg.solve(&set, &w, &mut out).unwrap();
                let w_hat = out.wrench;
                let sigma_first = set.sigma(&out.forces);
                let reference = socp::min_force(&set, &w_hat).unwrap();
                let sigma_ref = set.sigma(&reference.forces);
                for strategy in [MinForceStrategy::Shift, MinForceStrategy::Hybrid] {
                    alg.solve_min_force(&set, &w, strategy, &mut out).unwrap();
                    facet_steps += alg.last_facet_steps();
                    let context = format!("problem {index} ({norm:?}, {total:?}, {strategy:?})");
                    assert_in_cones(&set, &out, &context);
                    assert!(
                        (out.wrench - w_hat).norm() <= 1e-8 * w.norm(),
                        "{context}: wrench moved by {}",
                        (out.wrench - w_hat).norm()
                    );
                    let sigma = set.sigma(&out.forces);
                    // With |f| the plain forces can beat Σc through the triangle inequality, and on
                    // unreachable targets (a face of V) the minimum is nearly the plain solution.
                    assert!(
                        sigma <= sigma_first * (1.0 + 1e-4),
                        "{context}: σ rose from {sigma_first} to {sigma} (clarabel {sigma_ref})"
                    );
                    let err = (sigma - sigma_ref).abs() / sigma_ref.max(1e-300);
                    worst = worst.max(err);
                    assert!(
                        err <= 1e-4,
                        "{context}: σ {sigma} vs clarabel {sigma_ref} (first solution {sigma_first})"
                    );
                }
            }
        }
    }
    if reachable {
        // Interior targets: the hybrid's facet walk (Strategy 2) does take steps.
        assert!(facet_steps > 0);
    }
    eprintln!("{facet_steps} facet steps over {count} problems");
    worst
}

#[test]
fn minimum_forces_match_clarabel_on_reachable_targets() {
    let worst = min_force_agrees(true, 150, 5);
    eprintln!("reachable targets: worst |Δσ|/σ = {worst:.2e}");
}

#[test]
fn minimum_forces_match_clarabel_on_weight_targets() {
    let worst = min_force_agrees(false, 150, 6);
    eprintln!("weight-like targets (often unreachable): worst |Δσ|/σ = {worst:.2e}");
}

#[test]
fn non_finite_target_is_rejected() {
    let mut rng = Rng::new(7);
    let g = foot_soles(&mut rng, 1);
    let set = WrenchSet::new(&g, &[0.5], ForceNorm::Normal, Total::Sum).unwrap();
    let mut out = ContactForces::zeros(4);
    let mut w = Vector6::zeros();
    w[4] = f64::INFINITY;
    let e = Algorithm1::new().solve(&set, &w, &mut out).unwrap_err();
    assert!(e.to_string().contains("w[4]"), "{e}");
    assert!(socp::project(&set, &w).is_err());
}
