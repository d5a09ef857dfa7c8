//! A batch of envs stepped in parallel on a rayon pool, writing into caller-owned arrays.
//!
//! Each env owns its random stream and is stepped by exactly one thread per call, so results are
//! bit-identical at any thread count. Env `i` of a batch reset with seed `s` gets seed `s + i`, as
//! gymnasium's own vector envs do.

use crate::env::{ConfigValue, Env, EnvError};
use crate::envs::make;
use rayon::prelude::*;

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

/// One env's slot, action row and output rows, as the batch iterators zip them.
type StepRow<'a> = (
    (
        (
            (
                (
                    (
                        (((&'a mut Slot, &'a [f64]), &'a mut [f32]), &'a mut [f64]),
                        &'a mut [f32],
                    ),
                    &'a mut [f64],
                ),
                &'a mut f64,
            ),
            &'a mut bool,
        ),
        &'a mut bool,
    ),
    &'a mut bool,
);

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

pub struct VectorEnv {
    slots: Vec<Slot>,
    pool: rayon::ThreadPool,
    mode: AutoresetMode,
    max_episode_steps: Option<usize>,
    obs_dim: usize,
    action_dim: usize,
    info_dim: usize,
    reset_once: bool,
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
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(num_threads)
            .build()
            .map_err(|e| {
                EnvError::config("num_threads", format!("cannot start the thread pool: {e}"))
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
        self.pool.current_num_threads()
    }

    /// Resets every env (or those where `mask` is true), writing their observations and infos.
    pub fn reset(
        &mut self,
        seed: Option<u64>,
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
        let (od, id) = (self.obs_dim, self.info_dim);
        self.pool.install(|| {
            self.slots
                .par_iter_mut()
                .zip(obs.par_chunks_mut(od))
                .zip(info.par_chunks_mut(id))
                .enumerate()
                .try_for_each(|(i, ((slot, o), inf))| {
                    if mask.is_some_and(|m| !m[i]) {
                        return Ok(());
                    }
                    slot.env.reset(seed.map(|s| s.wrapping_add(i as u64)))?;
                    slot.elapsed = 0;
                    slot.ended = false;
                    slot.env.observe(o);
                    slot.env.info(inf);
                    Ok(())
                })
        })?;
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
        let (mode, limit) = (self.mode, self.max_episode_steps);
        let step = |(((((((((slot, a), o), inf), fo), fi), r), te), tr), hf): StepRow<'_>| {
            step_slot(
                slot,
                mode,
                limit,
                a,
                Out {
                    o,
                    inf,
                    fo,
                    fi,
                    r,
                    te,
                    tr,
                    hf,
                },
            )
        };
        if self.pool.current_num_threads() == 1 {
            // One thread: stay on the caller's thread; a pool hand-off costs ~0.1 ms per call here.
            self.slots
                .iter_mut()
                .zip(actions.chunks(ad))
                .zip(out.obs.chunks_mut(od))
                .zip(out.info.chunks_mut(id))
                .zip(out.final_obs.chunks_mut(od))
                .zip(out.final_info.chunks_mut(id))
                .zip(out.rewards.iter_mut())
                .zip(out.terminated.iter_mut())
                .zip(out.truncated.iter_mut())
                .zip(out.has_final.iter_mut())
                .try_for_each(step)
        } else {
            self.pool.install(|| {
                self.slots
                    .par_iter_mut()
                    .zip(actions.par_chunks(ad))
                    .zip(out.obs.par_chunks_mut(od))
                    .zip(out.info.par_chunks_mut(id))
                    .zip(out.final_obs.par_chunks_mut(od))
                    .zip(out.final_info.par_chunks_mut(id))
                    .zip(out.rewards.par_iter_mut())
                    .zip(out.terminated.par_iter_mut())
                    .zip(out.truncated.par_iter_mut())
                    .zip(out.has_final.par_iter_mut())
                    .try_for_each(step)
            })
        }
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
        v.reset(Some(5), None, &mut obs, &mut info).unwrap();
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
