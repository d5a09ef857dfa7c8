"""Single-env step throughput of geta envs next to MuJoCo's, measured in the same run.

Simplified models: the anchor is MuJoCo's ``InvertedPendulum-v5`` through ``gymnasium.make``, the closest
gymnasium env to a simplified balance model; the ratio is geta steps/s over MuJoCo steps/s.

Full body: ``geta/CylinderBalance-v0`` (25-joint humanoid on a rolling cylinder, rapier, 2 ms steps) and
``geta/MocapTrack-v0`` (the same humanoid on flat ground, with the reference and tracking rewards) next
to MuJoCo's ``Humanoid-v5`` (17 joints, 15 ms steps) with ``terminate_when_unhealthy=False``. Their steps
differ in length, so the ratio is of simulated seconds per wall second. Both run zero actions with
termination off (CylinderBalance: fall, foot and travel limits out of reach; MocapTrack: no fall or
pose-error termination), so the robots fall and lie on the floor, as a policy-free benchmark of the
physics. Rows marked "balanced" time the same env's steps (only ``env.step``) while ``FullBodyBalance``
keeps the robot standing on the cylinder, the workload of an evaluation or of a policy that balances:
contacts on the feet alone, no joint at a limit. Each rate is given per wall second and per CPU second
of the stepping thread (``time.thread_time``): on a loaded shared machine the CPU ratio moves least
(evals/reports/step_profile.md).

Each env runs the same loop (constant action, reset on episode end) through ``gymnasium.make`` with its
default wrappers.

Baseline controller: ``geta.baselines.FullBodyBalance`` 's compute time per control step on observations
recorded from the env under its own control (the env's stepping excluded), through ``predict`` (one env:
the Python wrapper included) and per env of a batch of 16 in one Rust call, in CPU time of the calling
thread. The anchor is one ``Humanoid-v5`` env step (CPU time) measured in the same run; goal: <= 50 us
per control step.

    python evals/bench_step.py [--steps N]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import geta  # noqa: F401
from geta.baselines import FullBodyBalance


def step_rates(env: gym.Env, steps: int, repeats: int = 3) -> tuple[float, float]:
    """Best steps per wall second and per CPU second of this thread over ``repeats`` runs (every env
    here steps on the calling thread; CPU time is what other processes on a shared machine take the
    least from)."""
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    wall, cpu = 0.0, 0.0
    for r in range(repeats):
        env.reset(seed=r)
        t0, c0 = time.perf_counter(), time.thread_time()
        for _ in range(steps):
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()
        wall = max(wall, steps / (time.perf_counter() - t0))
        cpu = max(cpu, steps / (time.thread_time() - c0))
    return wall, cpu


def balanced_sim_rates(env: gym.Env, steps: int, repeats: int = 3) -> tuple[float, float]:
    """Simulated s per wall s and per CPU s of ``env.step`` alone, under ``FullBodyBalance``'s actions."""
    dt = env.unwrapped.dt
    wall, cpu = 0.0, 0.0
    for r in range(repeats):
        policy = FullBodyBalance(env)
        obs, _ = env.reset(seed=r)
        start = True
        stepping, stepping_cpu = 0.0, 0.0
        for _ in range(steps):
            action, _ = policy.predict(obs, episode_start=np.array([start]))
            t0, c0 = time.perf_counter(), time.thread_time()
            obs, _, terminated, truncated, _ = env.step(action)
            stepping += time.perf_counter() - t0
            stepping_cpu += time.thread_time() - c0
            start = terminated or truncated
            if start:
                obs, _ = env.reset()
        wall = max(wall, steps * dt / stepping)
        cpu = max(cpu, steps * dt / stepping_cpu)
    return wall, cpu


def steps_per_second(env: gym.Env, steps: int) -> float:
    return step_rates(env, steps)[0]


def sim_rates(env: gym.Env, steps: int) -> tuple[float, float]:
    """Simulated s per wall s and per CPU s."""
    wall, cpu = step_rates(env, steps)
    return wall * env.unwrapped.dt, cpu * env.unwrapped.dt


NO_TERMINATION = {"fall_angle": 4.0, "fall_height": 10.0, "max_cylinder_travel": 1e3, "foot_off_time": 1e3}
# MocapTrack: no fall or pose-error termination; the clip's end (15 s) truncates and resets.
NO_TRACK_TERMINATION = {"end_on_fall": False, "max_pose_error": 1e6}


def full_body_rows(steps: int) -> None:
    anchor_id = "Humanoid-v5"
    anchor_env = gym.make(anchor_id, terminate_when_unhealthy=False)
    anchor_dt = anchor_env.unwrapped.dt
    anchor, anchor_cpu = sim_rates(anchor_env, steps)
    rows = [
        ("geta/CylinderBalance-v0", {"feet": "flat"}, NO_TERMINATION),
        ("geta/CylinderBalance-v0", {"feet": "geta"}, NO_TERMINATION),
        ("geta/CylinderBalance-v0", {"feet": "flat", "control": "position"}, NO_TERMINATION),
        ("geta/MocapTrack-v0", {"clip": "cmu_02_05", "start": "beginning"}, NO_TRACK_TERMINATION),
    ]
    print(
        f"| env | kwargs | control step (ms) | simulated s / wall s | ratio vs {anchor_id} "
        "| simulated s / CPU s | CPU ratio |"
    )
    print("|---|---|---|---|---|---|---|")
    print(
        f"| {anchor_id} (anchor, no termination) | | {1e3 * anchor_dt:.0f} | {anchor:,.1f} | 1.00 "
        f"| {anchor_cpu:,.1f} | 1.00 |"
    )
    for env_id, kwargs, no_termination in rows:
        env = gym.make(env_id, **kwargs, **no_termination)
        dt = env.unwrapped.dt
        rate, cpu = sim_rates(env, steps)
        print(
            f"| {env_id} | {kwargs} | {1e3 * dt:.0f} | {rate:,.1f} | {rate / anchor:.2f} "
            f"| {cpu:,.1f} | {cpu / anchor_cpu:.2f} |"
        )
    for kwargs in ({"feet": "flat"}, {"feet": "geta"}, {"feet": "geta", "control": "position"}):
        env = gym.make("geta/CylinderBalance-v0", **kwargs)
        rate, cpu = balanced_sim_rates(env, steps)
        print(
            f"| geta/CylinderBalance-v0, balanced | {kwargs} | {1e3 * env.unwrapped.dt:.0f} | {rate:,.1f} "
            f"| {rate / anchor:.2f} | {cpu:,.1f} | {cpu / anchor_cpu:.2f} |"
        )


def recorded_observations(env: gym.Env, policy: FullBodyBalance, steps: int) -> np.ndarray:
    """Observations of ``env`` run by ``policy``, reset (and the policy restarted) on episode end."""
    rows = []
    obs, _ = env.reset(seed=0)
    start = True
    while len(rows) < steps:
        rows.append(obs)
        action, _ = policy.predict(obs, episode_start=np.array([start]))
        start = False
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            obs, _ = env.reset()
            start = True
    return np.array(rows, dtype=np.float32)


def best_time(f, calls: int, repeats: int = 3) -> float:
    """Best CPU seconds of this thread per call of ``f`` over ``repeats`` runs (the controller acts on
    the calling thread, batches included; CPU time is what a loaded machine moves least)."""
    best = np.inf
    for _ in range(repeats):
        t0 = time.thread_time()
        for _ in range(calls):
            f()
        best = min(best, (time.thread_time() - t0) / calls)
    return best


def controller_cost(kwargs: dict, steps: int, batch: int) -> tuple[float, float]:
    """Seconds per control step: one env through ``predict``, and per env of a batch in one call."""
    env = gym.make("geta/CylinderBalance-v0", **kwargs)
    obs = recorded_observations(env, FullBodyBalance(env), steps)
    policy = FullBodyBalance(env)
    policy.predict(obs[0])
    rows = iter(np.resize(obs, (steps * 3 + 1, obs.shape[1])))
    single = best_time(lambda: policy.predict(next(rows)), steps)
    venv = gym.make_vec("geta/CylinderBalance-v0", batch, vectorization_mode="vector_entry_point", **kwargs)
    batched = FullBodyBalance(venv)
    blocks = obs[: (len(obs) // batch) * batch].reshape(-1, batch, obs.shape[1])
    batched.predict(blocks[0])
    chunks = iter(np.resize(blocks, (len(blocks) * 3 + 1, batch, obs.shape[1])))
    return single, best_time(lambda: batched.predict(next(chunks)), len(blocks)) / batch


def controller_rows(steps: int) -> None:
    anchor_id = "Humanoid-v5"
    anchor = 1.0 / step_rates(gym.make(anchor_id, terminate_when_unhealthy=False), steps)[1]
    batch = 16
    print(
        f"| controller | kwargs | predict, 1 env (CPU us/step) | batch of {batch} (CPU us/env) "
        f"| ratio vs {anchor_id} step (CPU) |"
    )
    print("|---|---|---|---|---|")
    print(f"| {anchor_id} env step (anchor) | | {1e6 * anchor:.1f} | | 1.00 |")
    for kwargs in ({"feet": "flat"}, {"feet": "geta"}, {"feet": "geta", "control": "position"}):
        single, per_env = controller_cost(kwargs, steps, batch)
        print(
            f"| FullBodyBalance | {kwargs} | {1e6 * single:.1f} | {1e6 * per_env:.1f} "
            f"| {single / anchor:.2f} |"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--full-body-steps", type=int, default=5_000)
    parser.add_argument("--controller-steps", type=int, default=2_000)
    args = parser.parse_args()

    anchor_id = "InvertedPendulum-v5"
    anchor = steps_per_second(gym.make(anchor_id), args.steps)
    rows = [
        ("geta/SagittalCylinder-v0", {"feet": "flat"}),
        ("geta/SagittalCylinder-v0", {"feet": "geta"}),
        ("geta/FrontalBalance-v0", {}),
    ]
    print(f"| env | kwargs | steps/s | ratio vs {anchor_id} |")
    print("|---|---|---|---|")
    print(f"| {anchor_id} (anchor) | | {anchor:,.0f} | 1.00 |")
    for env_id, kwargs in rows:
        rate = steps_per_second(gym.make(env_id, **kwargs), args.steps)
        print(f"| {env_id} | {kwargs} | {rate:,.0f} | {rate / anchor:.2f} |")
    print()
    full_body_rows(args.full_body_steps)
    print()
    controller_rows(args.controller_steps)


if __name__ == "__main__":
    main()
