"""Batched throughput: geta's Rust vector env against gymnasium's vector envs, in the same run.

For each geta env it prints env steps/s and simulated seconds per wall second for num_envs in
{1, 16, 256} and num_threads in {1, 2}, next to gymnasium's SyncVectorEnv and AsyncVectorEnv of the same
env and MuJoCo's Humanoid-v5 under SyncVectorEnv. Each row's ratio is against SyncVectorEnv of the same
geta env at the same num_envs, measured in this run.

    python evals/bench_vector.py [--seconds 1.0] [--envs 1,16,256]
"""

from __future__ import annotations

import argparse
import time
from functools import partial

import gymnasium as gym
import numpy as np
from gymnasium.vector import AsyncVectorEnv, SyncVectorEnv

import geta  # noqa: F401
from geta import _native

GETA_ENVS = [
    ("geta/SagittalCylinder-v0", {"feet": "flat"}),
    ("geta/SagittalCylinder-v0", {"feet": "geta"}),
    ("geta/FrontalBalance-v0", {}),
]


def rate(env, seconds: float) -> float:
    """Env steps per second of a vector env under zero actions (autoreset on)."""
    actions = np.zeros(env.action_space.shape, dtype=np.float32)
    env.reset(seed=0)
    for _ in range(3):
        env.step(actions)
    steps, t0 = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - t0) < seconds:
        for _ in range(10):
            env.step(actions)
        steps += 10
    return steps * env.num_envs / elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1.0)
    parser.add_argument("--envs", default="1,16,256")
    args = parser.parse_args()
    sizes = [int(s) for s in args.envs.split(",")]
    threads = [t for t in (1, 2) if t <= _native.MAX_THREADS]

    print("| env | num_envs | vectorizer | threads | steps/s | sim s / wall s | ratio vs Sync |")
    print("|---|---|---|---|---|---|---|")
    for env_id, kwargs in GETA_ENVS:
        name = f"{env_id} {kwargs}" if kwargs else env_id
        for n in sizes:
            dt = gym.make(env_id, **kwargs).unwrapped.dt
            sync = rate(SyncVectorEnv([partial(gym.make, env_id, **kwargs)] * n), args.seconds)
            rows = [("SyncVectorEnv", 1, sync)]
            if n <= 16:
                async_env = AsyncVectorEnv([partial(gym.make, env_id, **kwargs)] * n)
                rows.append(("AsyncVectorEnv", n, rate(async_env, args.seconds)))
                async_env.close()
            for t in threads:
                env = gym.make_vec(
                    env_id, n, vectorization_mode="vector_entry_point", num_threads=t, copy=False, **kwargs
                )
                rows.append(("geta (Rust)", t, rate(env, args.seconds)))
            for vectorizer, t, r in rows:
                print(f"| {name} | {n} | {vectorizer} | {t} | {r:,.0f} | {r * dt:,.1f} | {r / sync:.2f} |")
    for n in sizes[:2]:
        humanoid = SyncVectorEnv([partial(gym.make, "Humanoid-v5", terminate_when_unhealthy=False)] * n)
        r = rate(humanoid, args.seconds)
        dt = humanoid.envs[0].unwrapped.dt
        print(f"| MuJoCo Humanoid-v5 | {n} | SyncVectorEnv | 1 | {r:,.0f} | {r * dt:,.1f} | |")


if __name__ == "__main__":
    main()
