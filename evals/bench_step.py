"""Single-env step throughput of geta envs next to MuJoCo's, measured in the same run.

The anchor is MuJoCo's ``InvertedPendulum-v5`` through ``gymnasium.make``: the closest gymnasium env to a
simplified balance model. Each env runs the same loop (constant action, reset on episode end) through
``gymnasium.make`` with its default wrappers; the ratio is geta steps/s over MuJoCo steps/s.

    python evals/bench_step.py [--steps N]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import geta  # noqa: F401


def steps_per_second(env: gym.Env, steps: int, repeats: int = 3) -> float:
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    best = 0.0
    for r in range(repeats):
        env.reset(seed=r)
        t0 = time.perf_counter()
        for _ in range(steps):
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()
        best = max(best, steps / (time.perf_counter() - t0))
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000)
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


if __name__ == "__main__":
    main()
