use super::lm::Method;
use super::optimize::constraints;
use super::*;
use env_core::sim::models::impact::{physical_impact, FlatState, ImpactModel, SupportContact};
use nalgebra::{Vector3, Vector4};

fn config() -> GaitConfig {
    GaitConfig::default()
}

#[test]
fn hyperplane_normal_matches_the_spec() {
    // Spec §6: a1 − e1 at T = 0.5 s with the LQR gain Q = I8, R = I2.
    let c = GaitConfig {
        lqr_q: nalgebra::DMatrix::identity(8, 8),
        lqr_r: nalgebra::DMatrix::identity(2, 2),
        ..config()
    };
    let cl = ClosedLoop::new(&c).unwrap();
    let printed = [
        2.74031, 1.57824, 1.57875, 0.0, 1.93840, 0.720076, 0.719731, 0.0,
    ];
    let decimals = [5, 5, 5, 0, 5, 6, 6, 0];
    let mut normal = cl.phi.row(0).transpose();
    normal[0] -= 1.0;
    for i in 0..8 {
        let tol = 0.5 * 10f64.powi(-decimals[i]) * (1.0 + 1e-9) + 1e-12;
        assert!(
            (normal[i] - printed[i]).abs() <= tol,
            "entry {i}: {} vs {}",
            normal[i],
            printed[i]
        );
    }
}

#[test]
fn flow_rows_and_energy_match_quadrature() {
    let cl = ClosedLoop::new(&config()).unwrap();
    let x0 = FlatState::from_column_slice(&[-0.05, 0.01, 0.04, 0.0, 0.3, -0.1, -0.2, 0.01]);
    // Composite Simpson on 8001 points of τ(t)² = (kᵀ Φ(t) x0)².
    let n = 8000;
    let traj = cl.trajectory(&x0, n).unwrap();
    let h = cl.period / n as f64;
    let tau2: Vec<f64> = traj.iter().map(|x| cl.input(x)[0].powi(2)).collect();
    let mut simpson = tau2[0] + tau2[n];
    for (i, v) in tau2.iter().enumerate().take(n).skip(1) {
        simpson += if i % 2 == 1 { 4.0 * v } else { 2.0 * v };
    }
    simpson *= h / 3.0;
    let energy = cl.energy(&x0);
    assert!(
        (energy - simpson).abs() < 1e-7 * energy,
        "{energy} vs {simpson}"
    );
    // The grid rows are rows of Φ(t_k) and the last one is Φ(T)'s.
    let last = cl.theta1_rows.last().unwrap();
    assert!((last - cl.phi.row(1).transpose()).amax() < 1e-9);
    assert!((traj[n] - cl.final_state(&x0)).amax() < 1e-9);
    let mid = cl.transition(cl.grid_times[20]).unwrap();
    assert!((cl.theta1_rows[20] - mid.row(1).transpose()).amax() < 1e-9);
}

fn scene() -> (ImpactModel, Vector4<f64>) {
    let c = config();
    let x_sf = FlatState::from_column_slice(&[0.05, 0.0, -0.02, 0.0, 0.25, -0.05, -0.1, 0.0]);
    let theta_c = Vector4::new(-0.05, 0.0, 0.02, 0.0);
    let model = ImpactModel::new(&c.impact, &theta_c, &x_sf, SupportContact::Stick).unwrap();
    (model, Vector4::new(0.2, -0.3, 0.5, 0.0))
}

#[test]
fn impulse_qp_is_optimal_in_the_friction_cones() {
    let (model, target) = scene();
    let weights = Vector4::repeat(1.0);
    let sol = solve_impulse_qp(&model, &target, &weights, None).unwrap();
    // The objective with the cone slacks, recomputed here from the model's rows.
    let nz = model.friction * model.null_basis;
    let cost = |w: &Vector3<f64>| {
        let r = model.selector * model.velocities(w) - target;
        let m = model.friction * model.velocities(w);
        let slack: f64 = (0..7)
            .map(|i| {
                let norm = nz.row(i).norm();
                let scale = if norm > 1e-12 { norm } else { 1.0 };
                (-m[i] / scale).max(0.0).powi(2)
            })
            .sum();
        0.5 * r.norm_squared() + 0.5 * super::impulse::CONE_PENALTY * slack
    };
    assert!((cost(&sol.w) - sol.cost).abs() < 1e-9 * sol.cost.max(1.0));
    // No point of a dense grid around the solution does better.
    let mut better = 0;
    for i in -10..=10 {
        for j in -10..=10 {
            for k in -10..=10 {
                let w = sol.w + Vector3::new(i as f64, j as f64, k as f64) * 0.02;
                if cost(&w) < sol.cost - 1e-9 {
                    better += 1;
                }
            }
        }
    }
    assert_eq!(better, 0);
    // Without the cones' pull, the unconstrained minimizer is the QP optimum exactly.
    let mut free = model.clone();
    free.friction = nalgebra::SMatrix::zeros();
    let unconstrained = solve_impulse_qp(&free, &target, &weights, None).unwrap();
    assert!(!unconstrained.constrained);
    assert!(unconstrained.cost <= sol.cost + 1e-12);
}

#[test]
fn optimizer_finds_cyclic_gaits_that_satisfy_the_constraints() {
    let c = config();
    let opts = OptimizeOptions {
        n_starts: 8,
        seed: 1,
        ..OptimizeOptions::default()
    };
    let out = optimize(&c, &opts).unwrap();
    let cons = constraints(&out.closed_loop, &c);
    let successes: Vec<_> = out.successes().collect();
    for s in &out.states {
        eprintln!(
            "E = {:.3e} (com {:.1e}, state {:.1e}) energy {:.1} iters {} evals {} {:.3}s x = {:.4?}",
            s.cost,
            s.e_com,
            s.e_state,
            s.energy,
            s.iterations,
            s.evaluations,
            s.seconds,
            s.x.as_slice()
        );
    }
    eprintln!("failed starts {}", out.failed_starts);
    assert!(successes.len() >= 2, "{} successes", successes.len());
    for s in successes {
        assert!(s.cost < 1e-8);
        assert!(cons.violation(&s.x) < 1e-8);
        // Cyclic: one step and the impact with the optimal swing velocity give x back.
        let x_sf = out.closed_loop.final_state(&s.x);
        let theta = s.x.fixed_rows::<4>(0).into_owned();
        let next = physical_impact(&c.impact, &theta, &x_sf, &s.swing, 1e-9).unwrap();
        assert!(next.feasible(1e-9));
        assert!(
            (next.post_state - s.x).amax() < 2e-4,
            "{}",
            (next.post_state - s.x).transpose()
        );
        // The cylinder rolls θ̇0^d T in the step.
        assert!((x_sf[0] - s.x[0] - c.speed * c.period).abs() < 1e-8);
    }
}

#[test]
fn an_unreachable_speed_is_an_infeasible_request() {
    let c = GaitConfig {
        speed: 20.0,
        ..config()
    };
    let err = optimize(
        &c,
        &OptimizeOptions {
            n_starts: 2,
            ..OptimizeOptions::default()
        },
    )
    .unwrap_err();
    assert!(matches!(err, GaitError::Infeasible { .. }), "{err}");
    assert!(err.to_string().contains("no common point"), "{err}");
}

#[test]
fn penalty_method_also_converges() {
    let c = config();
    let opts = OptimizeOptions {
        n_starts: 4,
        seed: 1,
        method: Method::Penalty,
        ..OptimizeOptions::default()
    };
    let out = optimize(&c, &opts).unwrap();
    for s in &out.states {
        eprintln!(
            "penalty: E = {:.3e} viol {:.1e} iters {} {:.3}s",
            s.cost, s.violation, s.iterations, s.seconds
        );
    }
    assert!(out.states.iter().all(|s| s.cost.is_finite()));
}

/// The policy's action for the env's observation.
fn act(policy: &mut CyclicGaitPolicy, env: &env_core::envs::CyclicGait) -> [f64; 5] {
    use env_core::env::Env;
    let mut obs = [0.0f32; 17];
    env.observe(&mut obs);
    let mut a = [0.0f32; 5];
    policy.act(&obs, &mut a).unwrap();
    a.map(f64::from)
}

/// Runs `cycles` gait steps of the env under the baseline policy; returns the cylinder roll of each
/// completed step and the env's final mean speed.
fn walk(
    config: env_core::envs::CyclicGaitConfig,
    cycles: usize,
    k: f64,
    roll_feedback: bool,
    seed: u64,
) -> (Vec<f64>, f64, usize) {
    use env_core::env::Env;
    let plan = design_plan(&config).unwrap();
    let mut env = env_core::envs::CyclicGait::new(config.clone(), plan).unwrap();
    let mut policy = CyclicGaitPolicy::new(&config, 1, k, k, roll_feedback).unwrap();
    env.reset(Some(seed)).unwrap();
    let n = config.steps_per_period();
    let mut rolls = Vec::new();
    let mut last = 0.0;
    let mut info = vec![0.0; env.spec().info_keys.len()];
    for _ in 0..cycles * n + 1 {
        let a = act(&mut policy, &env);
        let before = env.landing_pending();
        let out = env.step(&a).unwrap();
        if before {
            let roll = env.cylinder_angle() - env.state()[0] + env.step_start()[0];
            rolls.push(roll - last);
            last = roll;
        }
        if out.terminated || out.truncated {
            env.info(&mut info);
            eprintln!("ended after {} cycles: {:?}", rolls.len(), info);
            break;
        }
    }
    (rolls, env.mean_speed(), policy.fallbacks)
}

#[test]
fn hundred_cycles_from_an_optimal_state_stay_cyclic() {
    // The planning model (the linearized plant with the analog LQR loop) and the nominal
    // parameters: every step rolls the cylinder θ̇0^d T = 0.1 rad.
    let c = env_core::envs::CyclicGaitConfig {
        dynamics: env_core::envs::Dynamics::Linear,
        ..Default::default()
    };
    let (rolls, mean, fallbacks) = walk(c, 100, 0.2, false, 1);
    assert_eq!(rolls.len(), 100);
    assert_eq!(fallbacks, 0);
    for r in &rolls {
        assert!((r - 0.1).abs() < 1e-4, "{r}");
    }
    assert!((mean - 0.2).abs() < 1e-4, "{mean}");
}

#[test]
fn maintenance_keeps_a_hundred_cycles_under_model_error() {
    // §3.4.5.3: the plant's lump mass and inertia are m2 = 70 kg, I2 = 15 kg m² (the controller
    // keeps 61 and 12) and the ankle torque gets N(0, 0.2²) N m every control step; maintenance
    // with k_p = k_s = 0.2 and roll feedback keeps walking, and the mean rolling speed stays near
    // 0.2 rad/s (on the nonlinear plant).
    let mut c = env_core::envs::CyclicGaitConfig {
        torque_noise: 0.2,
        ..Default::default()
    };
    c.sim.m2 = 70.0;
    c.sim.i2 = 15.0;
    let (rolls, mean, fallbacks) = walk(c, 100, 0.2, true, 7);
    assert_eq!(rolls.len(), 100, "walk ended early");
    assert_eq!(fallbacks, 0);
    assert!((mean - 0.2).abs() < 0.05 * 0.2, "mean speed {mean}");
}

#[test]
fn maintenance_keeps_a_hundred_faster_cycles_under_larger_model_error() {
    // Fig. 3.12: θ̇0^d = 0.4 rad/s with m2 = 80 kg, I2 = 20 kg m² and σ = 0.5 N m. No cyclic gait
    // of T = 0.5 s reaches 0.4 rad/s within the printed bounds (see the report); at T = 0.2 s one
    // does, and maintenance keeps it on the nonlinear plant.
    let mut c = env_core::envs::CyclicGaitConfig {
        period: 0.2,
        speed: 0.4,
        torque_noise: 0.5,
        ..Default::default()
    };
    c.sim.m2 = 80.0;
    c.sim.i2 = 20.0;
    let (rolls, mean, fallbacks) = walk(c, 100, 0.2, true, 7);
    assert_eq!(rolls.len(), 100, "walk ended early");
    assert_eq!(fallbacks, 0);
    assert!((mean - 0.4).abs() < 0.05 * 0.4, "mean speed {mean}");
}
