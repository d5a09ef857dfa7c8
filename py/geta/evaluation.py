"""``geta.evaluate``: roll a policy out for a number of seeded episodes."""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np


@dataclass(frozen=True)
class Evaluation:
    """Per-episode results of :func:`evaluate`.

    ``success[i]`` is True when episode ``i`` ran to its time limit without terminating or diverging.
    """

    returns: np.ndarray
    lengths: np.ndarray
    success: np.ndarray

    @property
    def success_rate(self) -> float:
        return float(self.success.mean())


def evaluate(
    policy, env: gym.Env, n_episodes: int = 10, seed: int = 0, deterministic: bool = True
) -> Evaluation:
    """Runs ``n_episodes`` episodes of ``env``, episode ``i`` reset with ``seed + i``.

    ``policy`` has the stable-baselines3 signature ``predict(obs, state, episode_start, deterministic)
    -> (action, state)``: a geta baseline or any SB3 model.
    """
    if isinstance(n_episodes, bool) or not isinstance(n_episodes, (int, np.integer)) or n_episodes < 1:
        raise ValueError(f"n_episodes must be an integer >= 1, got {n_episodes!r}")
    returns, lengths, success = [], [], []
    for episode in range(int(n_episodes)):
        obs, _ = env.reset(seed=seed + episode)
        state, start = None, np.ones(1, dtype=bool)
        total, steps = 0.0, 0
        while True:
            action, state = policy.predict(obs, state=state, episode_start=start, deterministic=deterministic)
            start = np.zeros(1, dtype=bool)
            obs, reward, terminated, truncated, info = env.step(action)
            total += float(reward)
            steps += 1
            if terminated or truncated:
                success.append(not terminated and not info.get("diverged", False))
                break
        returns.append(total)
        lengths.append(steps)
    return Evaluation(np.array(returns), np.array(lengths), np.array(success, dtype=bool))
