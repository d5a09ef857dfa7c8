//! A batch of envs stepped in parallel on a persistent worker pool, writing into caller-owned arrays.
//!
//! Each env owns its random stream and is stepped by exactly one thread per call, so results are
//! bit-identical at any thread count. Env `i` of a batch reset with seed `s` gets seed `s + i`, as
//! gymnasium's own vector envs do. One batched step costs one hand-off to the pool (see [`pool`]),
//! and each thread steps a contiguous range of envs.

mod pool;

use crate::env::{ConfigValue, Env, EnvError};
use crate::envs::make;
use pool::{Rows, WorkerPool};
use std::ops::Range;
use std::sync::Mutex;

/// What happens to an env whose episode ended (gymnasium's `AutoresetMode`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AutoresetMode {
    /// The step after the end resets the env, ignores its action and returns reward 0.
    NextStep,
    /// The env is reset within the ending step; its final observation and info are reported aside.
    SameStep,
    /// Ended envs must be reset by the caller with a mask.
    Disabled,
}

impl AutoresetMode {
    pub fn parse(s: &str) -> Result<Self, EnvError> {
        match s {
            "next_step" | "NextStep" => Ok(AutoresetMode::NextStep),
            "same_step" | "SameStep" => Ok(AutoresetMode::SameStep),
            "disabled" | "Disabled" => Ok(AutoresetMode::Disabled),
            _ => Err(EnvError::config(
                "autoreset_mode",
                format!("must be \"next_step\", \"same_step\" or \"disabled\", got {s:?}"),
            )),
        }
    }
}

/// The most threads a batch may ask for: more than the machine has only adds contention.
pub fn max_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The machine's own limit for `threads` threads, the anchor of the batch's 2-thread scaling: pure
/// floating-point work (a dependent multiply-add chain per thread in L1, one hand-off per call) on a
/// rayon pool for about `seconds`. Returns work units (10⁴ multiply-adds) per second, so the
/// 2-thread / 1-thread ratio of two calls is what two cores give this process right now.
pub fn compute_anchor(threads: usize, seconds: f64) -> Result<f64, EnvError> {
    let limit = max_threads();
    if threads == 0 || threads > limit {
        return Err(EnvError::config(
            "num_threads",
            format!("must be an integer in 1..={limit}, got {threads}"),
        ));
    }
    if !(seconds > 0.0 && seconds <= 60.0) {
        return Err(EnvError::config(
            "seconds",
            format!("must be in (0, 60], got {seconds}"),
        ));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| EnvError::config("num_threads", format!("cannot start threads: {e}")))?;
    let budget = std::time::Duration::from_secs_f64(seconds);
    let start = std::time::Instant::now();
    let units: u64 = pool
        .broadcast(|_| {
            let (mut x, mut units) = (1.0f64, 0u64);
            while start.elapsed() < budget {
                for _ in 0..10_000 {
                    // Opaque to the optimizer, which would otherwise fold the chain away.
                    x = std::hint::black_box(x) * 0.999_999_9 + 1e-7;
                }
                units += 1;
            }
            units
        })
        .into_iter()
        .sum();
    Ok(units as f64 / start.elapsed().as_secs_f64())
}

/// Output buffers of one batched step, each `num_envs` rows long.
pub struct StepBuffers<'a> {
    pub obs: &'a mut [f32],
    pub rewards: &'a mut [f64],
    pub terminated: &'a mut [bool],
    pub truncated: &'a mut [bool],
    pub info: &'a mut [f64],
    /// SameStep only: the observation and info at the end of an episode, and which rows hold one.
    pub final_obs: &'a mut [f32],
    pub final_info: &'a mut [f64],
    pub has_final: &'a mut [bool],
}

struct Slot {
    env: Box<dyn Env>,
    elapsed: usize,
    /// The episode ended on the previous step (NextStep resets it now; Disabled refuses to step it).
    ended: bool,
}

/// The output rows of one env.
struct Out<'a> {
    o: &'a mut [f32],
    inf: &'a mut [f64],
    fo: &'a mut [f32],
    fi: &'a mut [f64],
    r: &'a mut f64,
    te: &'a mut bool,
    tr: &'a mut bool,
    hf: &'a mut bool,
}

/// Steps one env (or resets it, for NextStep after an ended episode) and writes its rows.
fn step_slot(
    slot: &mut Slot,
    mode: AutoresetMode,
    limit: Option<usize>,
    action: &[f64],
    out: Out<'_>,
) -> Result<(), EnvError> {
    let Out {
        o,
        inf,
        fo,
        fi,
        r,
        te,
        tr,
        hf,
    } = out;
    *hf = false;
    if slot.ended && mode == AutoresetMode::NextStep {
        slot.env.reset(None)?;
        slot.elapsed = 0;
        slot.ended = false;
        (*r, *te, *tr) = (0.0, false, false);
        slot.env.observe(o);
        slot.env.info(inf);
        return Ok(());
    }
    let outcome = slot.env.step(action)?;
    slot.elapsed += 1;
    let timed_out = limit.is_some_and(|l| slot.elapsed >= l);
    (*r, *te, *tr) = (
        outcome.reward,
        outcome.terminated,
        outcome.truncated || timed_out,
    );
    slot.ended = *te || *tr;
    if slot.ended && mode == AutoresetMode::SameStep {
        slot.env.observe(fo);
        slot.env.info(fi);
        *hf = true;
        slot.env.reset(None)?;
        slot.elapsed = 0;
        slot.ended = false;
    }
    slot.env.observe(o);
    slot.env.info(inf);
    Ok(())
}

/// How a batched reset seeds its envs.
#[derive(Clone, Copy, Debug)]
pub enum Seeds<'a> {
    /// Every env continues its own random stream.
    Continue,
    /// Env `i` is seeded with `s + i` (wrapping), as gymnasium's `SyncVectorEnv` does.
    Offset(u64),
    /// One seed (or `None`: continue) per env.
    Each(&'a [Option<u64>]),
}

impl Seeds<'_> {
    fn of(&self, i: usize) -> Option<u64> {
        match self {
            Seeds::Continue => None,
            Seeds::Offset(s) => Some(s.wrapping_add(i as u64)),
            Seeds::Each(seeds) => seeds[i],
        }
    }
}

pub struct VectorEnv {
    slots: Vec<Slot>,
    pool: WorkerPool,
    mode: AutoresetMode,
    max_episode_steps: Option<usize>,
    obs_dim: usize,
    action_dim: usize,
    info_dim: usize,
    reset_once: bool,
}

/// Keeps the error of the lowest env index, so that the error reported does not depend on which
/// thread got there first.
fn keep_first(slot: &Mutex<Option<(usize, EnvError)>>, i: usize, e: EnvError) {
    let mut first = slot.lock().unwrap_or_else(|p| p.into_inner());
    if first.as_ref().is_none_or(|(j, _)| i < *j) {
        *first = Some((i, e));
    }
}

fn into_result(first: Mutex<Option<(usize, EnvError)>>) -> Result<(), EnvError> {
    match first.into_inner().unwrap_or_else(|p| p.into_inner()) {
        Some((_, e)) => Err(e),
        None => Ok(()),
    }
}

/// `data` as `rows` rows of `width`, or an error naming the buffer.
fn rows<'a, T>(
    name: &str,
    data: &'a mut [T],
    rows: usize,
    width: usize,
) -> Result<Rows<'a, T>, EnvError> {
    let len = data.len();
    Rows::new(data, rows, width).ok_or_else(|| {
        EnvError::config(
            name,
            format!("must hold {rows} x {width} values, got {len}"),
        )
    })
}

impl VectorEnv {
    pub fn new(
        id: &str,
        kwargs: &[(String, ConfigValue)],
        num_envs: usize,
        num_threads: usize,
        mode: AutoresetMode,
        max_episode_steps: Option<usize>,
    ) -> Result<Self, EnvError> {
        if num_envs == 0 {
            return Err(EnvError::config(
                "num_envs",
                "must be an integer >= 1, got 0",
            ));
        }
        let limit = max_threads();
        if num_threads == 0 || num_threads > limit {
            return Err(EnvError::config(
                "num_threads",
                format!(
                    "must be an integer in 1..={limit} (this machine's cores), got {num_threads}"
                ),
            ));
        }
        if max_episode_steps == Some(0) {
            return Err(EnvError::config(
                "max_episode_steps",
                "must be >= 1 or None, got 0",
            ));
        }
        let slots = (0..num_envs)
            .map(|_| {
                make(id, kwargs).map(|env| Slot {
                    env,
                    elapsed: 0,
                    ended: false,
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let spec = slots[0].env.spec();
        let (obs_dim, action_dim, info_dim) =
            (spec.obs_dim(), spec.action_dim, spec.info_keys.len());
        let pool = WorkerPool::new(num_threads).map_err(|e| {
            EnvError::config(
                "num_threads",
                format!("cannot start the worker threads: {e}"),
            )
        })?;
        Ok(VectorEnv {
            slots,
            pool,
            mode,
            max_episode_steps,
            obs_dim,
            action_dim,
            info_dim,
            reset_once: false,
        })
    }

    pub fn num_envs(&self) -> usize {
        self.slots.len()
    }

    pub fn spec(&self) -> &crate::env::EnvSpec {
        self.slots[0].env.spec()
    }

    pub fn num_threads(&self) -> usize {
        self.pool.threads()
    }

    pub fn autoreset_mode(&self) -> AutoresetMode {
        self.mode
    }

    pub fn max_episode_steps(&self) -> Option<usize> {
        self.max_episode_steps
    }

    /// Changes the time limit; it applies from the next step on, to the running episodes too.
    pub fn set_max_episode_steps(&mut self, limit: Option<usize>) -> Result<(), EnvError> {
        if limit == Some(0) {
            return Err(EnvError::config(
                "max_episode_steps",
                "must be >= 1 or None, got 0",
            ));
        }
        self.max_episode_steps = limit;
        Ok(())
    }

    /// Steps taken in each env's current episode (gymnasium's `TimeLimit._elapsed_steps`).
    pub fn elapsed_steps(&self) -> impl ExactSizeIterator<Item = usize> + '_ {
        self.slots.iter().map(|s| s.elapsed)
    }

    /// Resets every env (or those where `mask` is true), writing their observations and infos.
    pub fn reset(
        &mut self,
        seeds: Seeds<'_>,
        mask: Option<&[bool]>,
        obs: &mut [f32],
        info: &mut [f64],
    ) -> Result<(), EnvError> {
        let n = self.slots.len();
        if let Some(m) = mask {
            if m.len() != n {
                return Err(EnvError::config(
                    "reset_mask",
                    format!("must have {n} entries, got {}", m.len()),
                ));
            }
        }
        if let Seeds::Each(s) = seeds {
            if s.len() != n {
                return Err(EnvError::config(
                    "seed",
                    format!(
                        "a list of seeds must have num_envs = {n} entries, got {}",
                        s.len()
                    ),
                ));
            }
        }
        let (od, id) = (self.obs_dim, self.info_dim);
        let slots = rows("envs", &mut self.slots, n, 1)?;
        let (obs, info) = (rows("obs", obs, n, od)?, rows("info", info, n, id)?);
        let first = Mutex::new(None);
        self.pool.run(n, &|r: Range<usize>| {
            let start = r.start;
            // SAFETY: the ranges of one `run` are disjoint.
            let (slots, obs, info) =
                unsafe { (slots.get(r.clone()), obs.get(r.clone()), info.get(r)) };
            for (k, slot) in slots.iter_mut().enumerate() {
                let i = start + k;
                if mask.is_some_and(|m| !m[i]) {
                    continue;
                }
                if let Err(e) = slot.env.reset(seeds.of(i)) {
                    keep_first(&first, i, e);
                    continue;
                }
                slot.elapsed = 0;
                slot.ended = false;
                slot.env.observe(&mut obs[k * od..(k + 1) * od]);
                slot.env.info(&mut info[k * id..(k + 1) * id]);
            }
        });
        into_result(first)?;
        self.reset_once = true;
        Ok(())
    }

    /// Steps every env with its row of `actions` (num_envs × action_dim, row-major).
    pub fn step(&mut self, actions: &[f64], out: StepBuffers<'_>) -> Result<(), EnvError> {
        let (n, ad, od, id) = (
            self.slots.len(),
            self.action_dim,
            self.obs_dim,
            self.info_dim,
        );
        if !self.reset_once {
            return Err(EnvError::NeedsReset {
                reason: "step() called before reset()",
            });
        }
        if actions.len() != n * ad {
            return Err(EnvError::config(
                "actions",
                format!("must have shape ({n}, {ad}), got {} values", actions.len()),
            ));
        }
        // Validate the whole batch first so that a bad row leaves every env untouched.
        if let Some((k, v)) = actions.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(EnvError::config(
                "actions",
                format!("actions[{}, {}] = {v} is not finite; actions must be finite numbers in [-1, 1]", k / ad, k % ad),
            ));
        }
        if self.mode == AutoresetMode::Disabled {
            if let Some(i) = self.slots.iter().position(|s| s.ended) {
                return Err(EnvError::config(
                    "reset_mask",
                    format!("env {i} has ended; reset it with reset(options={{\"reset_mask\": ...}}) before stepping"),
                ));
            }
        }
        let slots = rows("envs", &mut self.slots, n, 1)?;
        let o = rows("obs", out.obs, n, od)?;
        let inf = rows("info", out.info, n, id)?;
        let fo = rows("final_obs", out.final_obs, n, od)?;
        let fi = rows("final_info", out.final_info, n, id)?;
        let r = rows("rewards", out.rewards, n, 1)?;
        let te = rows("terminated", out.terminated, n, 1)?;
        let tr = rows("truncated", out.truncated, n, 1)?;
        let hf = rows("has_final", out.has_final, n, 1)?;
        let (mode, limit) = (self.mode, self.max_episode_steps);
        let first = Mutex::new(None);
        self.pool.run(n, &|range: Range<usize>| {
            let start = range.start;
            // SAFETY: the ranges of one `run` are disjoint.
            let (slots, o, inf, fo, fi, r, te, tr, hf) = unsafe {
                (
                    slots.get(range.clone()),
                    o.get(range.clone()),
                    inf.get(range.clone()),
                    fo.get(range.clone()),
                    fi.get(range.clone()),
                    r.get(range.clone()),
                    te.get(range.clone()),
                    tr.get(range.clone()),
                    hf.get(range),
                )
            };
            for (k, slot) in slots.iter_mut().enumerate() {
                let i = start + k;
                let (ob, ib) = (k * od..(k + 1) * od, k * id..(k + 1) * id);
                let rows = Out {
                    o: &mut o[ob.clone()],
                    inf: &mut inf[ib.clone()],
                    fo: &mut fo[ob],
                    fi: &mut fi[ib],
                    r: &mut r[k],
                    te: &mut te[k],
                    tr: &mut tr[k],
                    hf: &mut hf[k],
                };
                if let Err(e) = step_slot(slot, mode, limit, &actions[i * ad..(i + 1) * ad], rows) {
                    keep_first(&first, i, e);
                }
            }
        });
        into_result(first)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rollout(threads: usize, mode: AutoresetMode) -> Vec<f32> {
        let n = 6;
        let mut v =
            VectorEnv::new(crate::envs::ENV_IDS[0], &[], n, threads, mode, Some(150)).unwrap();
        let (od, id) = (v.obs_dim, v.info_dim);
        let mut obs = vec![0.0; n * od];
        let mut info = vec![0.0; n * id];
        let (mut fo, mut fi) = (vec![0.0; n * od], vec![0.0; n * id]);
        let (mut r, mut te, mut tr, mut hf) =
            (vec![0.0; n], vec![false; n], vec![false; n], vec![false; n]);
        v.reset(Seeds::Offset(5), None, &mut obs, &mut info)
            .unwrap();
        let mut trace = obs.clone();
        for k in 0..400 {
            let actions: Vec<f64> = (0..n * 2)
                .map(|j| 0.3 * ((k * 7 + j) as f64).sin())
                .collect();
            let out = StepBuffers {
                obs: &mut obs,
                rewards: &mut r,
                terminated: &mut te,
                truncated: &mut tr,
                info: &mut info,
                final_obs: &mut fo,
                final_info: &mut fi,
                has_final: &mut hf,
            };
            v.step(&actions, out).unwrap();
            trace.extend_from_slice(&obs);
            trace.extend(r.iter().map(|&x| x as f32));
        }
        trace
    }

    #[test]
    fn thread_count_does_not_change_results() {
        if max_threads() < 2 {
            return;
        }
        for mode in [AutoresetMode::NextStep, AutoresetMode::SameStep] {
            assert_eq!(rollout(1, mode), rollout(2, mode));
        }
    }

    #[test]
    fn the_compute_anchor_counts_work_and_refuses_bad_threads() {
        // 10⁴ dependent multiply-adds take at least 10⁴ cycles: under 10⁶ units/s at any clock.
        let rate = compute_anchor(1, 0.05).unwrap();
        assert!(rate > 0.0 && rate < 1e6, "{rate}");
        assert!(compute_anchor(0, 0.05).is_err());
        assert!(compute_anchor(max_threads() + 1, 0.05).is_err());
        assert!(compute_anchor(1, 0.0).is_err());
    }

    #[test]
    fn bad_sizes_are_errors() {
        let id = crate::envs::ENV_IDS[0];
        assert!(VectorEnv::new(id, &[], 0, 1, AutoresetMode::NextStep, None).is_err());
        let e = VectorEnv::new(id, &[], 2, 0, AutoresetMode::NextStep, None)
            .err()
            .unwrap();
        assert!(e.to_string().contains("num_threads"));
        assert!(
            VectorEnv::new(id, &[], 2, max_threads() + 1, AutoresetMode::NextStep, None).is_err()
        );
        assert!(AutoresetMode::parse("sometimes").is_err());
    }
}
