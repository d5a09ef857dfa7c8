//! Batched steps of the vector env on 1 and 2 threads. Printed after the criterion groups, from
//! interleaved measurements of this run: env steps/s of each batch, the 2-thread/1-thread scaling
//! (goal >= 1.8x), and the same batch stepped through rayon's `par_iter_mut` (one hand-off per call, the
//! implementation this pool replaced) as the anchor.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
use env_core::env::{ConfigValue, Env};
use env_core::envs::make;
use env_core::vector::{max_threads, AutoresetMode, Seeds, StepBuffers, VectorEnv};
use rayon::prelude::*;

/// A batch and the buffers it writes, stepped with zero actions (autoreset keeps it running).
struct Batch {
    env: VectorEnv,
    actions: Vec<f64>,
    obs: Vec<f32>,
    info: Vec<f64>,
    final_obs: Vec<f32>,
    final_info: Vec<f64>,
    rewards: Vec<f64>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
    has_final: Vec<bool>,
}

impl Batch {
    fn new(id: &str, kwargs: &[(String, ConfigValue)], n: usize, threads: usize) -> Self {
        let env =
            VectorEnv::new(id, kwargs, n, threads, AutoresetMode::NextStep, Some(1000)).unwrap();
        let (od, ad, id) = (
            env.spec().obs_dim(),
            env.spec().action_dim,
            env.spec().info_keys.len(),
        );
        let mut b = Batch {
            env,
            actions: vec![0.0; n * ad],
            obs: vec![0.0; n * od],
            info: vec![0.0; n * id],
            final_obs: vec![0.0; n * od],
            final_info: vec![0.0; n * id],
            rewards: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            has_final: vec![false; n],
        };
        b.env
            .reset(Seeds::Offset(0), None, &mut b.obs, &mut b.info)
            .unwrap();
        b
    }

    fn step(&mut self) {
        let out = StepBuffers {
            obs: &mut self.obs,
            rewards: &mut self.rewards,
            terminated: &mut self.terminated,
            truncated: &mut self.truncated,
            info: &mut self.info,
            final_obs: &mut self.final_obs,
            final_info: &mut self.final_info,
            has_final: &mut self.has_final,
        };
        self.env.step(&self.actions, out).unwrap();
        black_box(&self.obs);
    }
}

/// The anchor: the same envs stepped by rayon, one `install` + `par_iter_mut` per batch step.
struct RayonBatch {
    envs: Vec<Box<dyn Env>>,
    pool: rayon::ThreadPool,
    obs: Vec<f32>,
    action: Vec<f64>,
}

impl RayonBatch {
    fn new(id: &str, kwargs: &[(String, ConfigValue)], n: usize, threads: usize) -> Self {
        let mut envs: Vec<_> = (0..n).map(|_| make(id, kwargs).unwrap()).collect();
        for (i, e) in envs.iter_mut().enumerate() {
            e.reset(Some(i as u64)).unwrap();
        }
        let (od, ad) = (envs[0].spec().obs_dim(), envs[0].spec().action_dim);
        RayonBatch {
            envs,
            pool: rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap(),
            obs: vec![0.0; n * od],
            action: vec![0.0; ad],
        }
    }

    fn step(&mut self) {
        let od = self.obs.len() / self.envs.len();
        let action = &self.action;
        let (envs, obs) = (&mut self.envs, &mut self.obs);
        self.pool.install(|| {
            envs.par_iter_mut()
                .zip(obs.par_chunks_mut(od))
                .for_each(|(e, o)| {
                    let s = e.step(action).unwrap();
                    if s.terminated || s.truncated {
                        e.reset(None).unwrap();
                    }
                    e.observe(o);
                });
        });
        black_box(&self.obs);
    }
}

fn time_per_call(budget: Duration, mut f: impl FnMut()) -> Duration {
    f();
    let start = Instant::now();
    let mut n = 0u32;
    while start.elapsed() < budget {
        f();
        n += 1;
    }
    start.elapsed() / n
}

/// A case's display name, env id and kwargs.
type Case = (String, &'static str, Vec<(String, ConfigValue)>);

fn cases() -> Vec<Case> {
    let mut out = vec![];
    for &id in env_core::envs::ENV_IDS.iter() {
        if let Err(e) = make(id, &[]) {
            // CyclicGait-v0 plans its gait with the baselines crate, which env-core cannot call.
            println!("{id}: not built on its own, skipped ({e})");
            continue;
        }
        if id == env_core::envs::SagittalCylinder::ID {
            for feet in ["flat", "geta"] {
                let kw = vec![("feet".to_string(), ConfigValue::Str(feet.into()))];
                out.push((format!("{id} feet={feet}"), id, kw));
            }
        } else {
            out.push((id.to_string(), id, vec![]));
        }
    }
    out
}

fn bench(c: &mut Criterion) {
    let threads: Vec<usize> = [1, 2].into_iter().filter(|&t| t <= max_threads()).collect();
    let mut g = c.benchmark_group("vector_step");
    for (name, id, kw) in cases() {
        for n in [16, 256] {
            for &t in &threads {
                let mut b = Batch::new(id, &kw, n, t);
                g.bench_function(format!("{name} n={n} threads={t}"), |bench| {
                    bench.iter(|| b.step())
                });
            }
        }
    }
    g.finish();

    let budget = Duration::from_millis(1000);
    println!("| env | num_envs | threads | geta pool steps/s | rayon steps/s (anchor) | pool / rayon | 2t / 1t |");
    println!("|---|---|---|---|---|---|---|");
    for (name, id, kw) in cases() {
        for n in [16, 256] {
            let mut one = 0.0;
            for &t in &threads {
                let mut b = Batch::new(id, &kw, n, t);
                let mut r = RayonBatch::new(id, &kw, n, t);
                let tp = time_per_call(budget, || b.step()).as_secs_f64();
                let tr = time_per_call(budget, || r.step()).as_secs_f64();
                let rate = n as f64 / tp;
                if t == 1 {
                    one = rate;
                }
                println!(
                    "| {name} | {n} | {t} | {rate:.3e} | {:.3e} | {:.2} | {:.2} |",
                    n as f64 / tr,
                    tr / tp,
                    rate / one
                );
            }
        }
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(Duration::from_secs(2));
    targets = bench
}
criterion_main!(benches);
