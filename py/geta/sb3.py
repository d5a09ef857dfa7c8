"""stable-baselines3 face of the Rust batch: ``geta.sb3.make_vec_env(id, n_envs, num_threads)``.

Needs the ``[train]`` extra (stable-baselines3 and torch). The returned env is a
``stable_baselines3.common.vec_env.VecEnv`` with SB3's semantics, as ``DummyVecEnv`` of ``gym.make(id)``
would have them, but stepped in Rust on ``num_threads`` threads with the GIL released:

- an env whose episode ends is reset within the same step: its last observation is in
  ``infos[i]["terminal_observation"]``, and ``obs[i]`` is the first of the next episode;
- ``infos[i]["TimeLimit.truncated"]`` is True when the episode was cut (time limit, divergence) rather
  than terminated;
- ``seed(s)`` seeds env ``i`` with ``s + i`` at the next ``reset()``, as SB3 does.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium
import numpy as np
from gymnasium.vector import AutoresetMode

from geta.vector import PER_ENV_ATTRIBUTES, SHARED_ATTRIBUTES, GetaVectorEnv, check_count

try:
    from stable_baselines3.common.vec_env import VecEnv, VecMonitor
except ImportError as e:  # pragma: no cover - exercised only without the extra
    raise ImportError("geta.sb3 needs stable-baselines3 and torch: pip install 'geta[train]'") from e

__all__ = ["GetaSB3VecEnv", "make_vec_env"]


class GetaSB3VecEnv(VecEnv):
    """A ``VecEnv`` of ``n_envs`` copies of a geta env, stepped as one Rust batch.

    Args:
        env_id: a geta env id.
        n_envs: batch size (>= 1).
        num_threads: Rust worker threads (1 .. ``geta._native.MAX_THREADS``).
        max_episode_steps: time limit (truncation); the registry's by default, as ``gym.make``.
        **kwargs: the env's kwargs.

    ``get_attr`` / ``env_method("get_wrapper_attr", name)`` answer the attributes documented on
    :class:`geta.vector.GetaVectorEnv`; ``set_attr`` changes ``max_episode_steps`` of the whole batch.
    """

    def __init__(
        self,
        env_id: str,
        n_envs: int,
        num_threads: int = 1,
        max_episode_steps: int | None = None,
        **kwargs: Any,
    ):
        n_envs, num_threads = check_count("n_envs", n_envs), check_count("num_threads", num_threads)
        if max_episode_steps is None:
            max_episode_steps = gymnasium.spec(env_id).max_episode_steps
        self._batch = GetaVectorEnv(
            env_id,
            n_envs,
            num_threads,
            autoreset_mode=AutoresetMode.SAME_STEP,
            max_episode_steps=max_episode_steps,
            copy=False,
            **kwargs,
        )
        self._args = {"env_id": env_id, "n_envs": n_envs, "num_threads": num_threads, **kwargs}
        super().__init__(n_envs, self._batch.single_observation_space, self._batch.single_action_space)
        self._actions: np.ndarray | None = None
        self._keys = list(self._batch._info_keys)

    @property
    def num_threads(self) -> int:
        return self._batch.num_threads

    def reset(self) -> np.ndarray:
        seeds = self._seeds if any(s is not None for s in self._seeds) else None
        self._batch.reset(seed=seeds)
        self.reset_infos = self._info_dicts(self._batch._info, range(self.num_envs))
        self._reset_seeds()
        self._reset_options()
        return self._batch._obs.copy()

    def step_async(self, actions: np.ndarray) -> None:
        actions = np.asarray(actions, dtype=np.float64)
        expected = (self.num_envs, *self.action_space.shape)
        if actions.shape != expected:
            raise ValueError(f"actions must have shape {expected}, got {actions.shape}")
        self._actions = np.ascontiguousarray(actions)

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait() called without step_async()")
        actions, self._actions = self._actions, None
        b = self._batch
        b._native.step(actions)
        terminated, truncated = b._terminated, b._truncated
        dones = terminated | truncated
        infos = self._info_dicts(b._info, range(self.num_envs))
        cut = (truncated & ~terminated).tolist()
        for i in np.flatnonzero(dones):
            # SB3 reports the info of the ending step; the reset's info goes to reset_infos.
            self.reset_infos[i] = infos[i]
            infos[i] = self._info_dicts(b._final_info, [i])[0]
            infos[i]["terminal_observation"] = b._final_obs[i].copy()
        for info, c in zip(infos, cut, strict=True):
            info["TimeLimit.truncated"] = c
        return b._obs.copy(), b._rewards.astype(np.float32), dones, infos

    def close(self) -> None:
        self._batch.close()

    def _indices(self, indices) -> list[int]:
        idx = list(self._get_indices(indices))
        for i in idx:
            if not 0 <= i < self.num_envs:
                raise IndexError(f"env index {i} out of range for {self.num_envs} envs")
        return idx

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        values = self._batch.get_attr(attr_name)
        return [values[i] for i in self._indices(indices)]

    def has_attr(self, attr_name: str) -> bool:
        return attr_name in SHARED_ATTRIBUTES + PER_ENV_ATTRIBUTES

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        if sorted(self._indices(indices)) != list(range(self.num_envs)):
            raise ValueError(f"{attr_name} is one value for the whole Rust batch: set it with indices=None")
        self._batch.set_attr(attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        """``get_wrapper_attr(name)`` and ``set_wrapper_attr(name, value)``: the envs live in Rust, so
        they have no other Python methods to call."""
        if method_name == "get_wrapper_attr":
            return self.get_attr(*method_args, indices=indices, **method_kwargs)
        if method_name == "set_wrapper_attr":
            idx = self._indices(indices)
            self.set_attr(*method_args, indices=idx, **method_kwargs)
            return [None for _ in idx]
        raise AttributeError(
            f"geta batches support env_method('get_wrapper_attr', name) and "
            f"env_method('set_wrapper_attr', name, value); got {method_name!r}"
        )

    def env_is_wrapped(self, wrapper_class: type[gymnasium.Wrapper], indices=None) -> list[bool]:
        # The Rust batch enforces the time limit itself, as gymnasium's TimeLimit would; no other wrapper.
        limited = self._batch.max_episode_steps is not None and issubclass(
            gymnasium.wrappers.TimeLimit, wrapper_class
        )
        return [limited for _ in self._indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None for _ in range(self.num_envs)]

    def _info_dicts(self, table: np.ndarray, rows) -> list[dict[str, Any]]:
        rows = list(rows)
        values = table[rows].tolist()
        out = []
        for row in values:
            info = dict(zip(self._keys, row, strict=True))
            if "diverged" in info:
                info["diverged"] = info["diverged"] != 0.0
            out.append(info)
        return out

    def __getstate__(self):
        return {"args": self._args, "max_episode_steps": self._batch.max_episode_steps}

    def __setstate__(self, state):
        args = dict(state["args"])
        import geta._native as native

        # Unpickled on a smaller machine (a Ray worker), the batch keeps working on the cores it has.
        args["num_threads"] = min(args["num_threads"], native.MAX_THREADS)
        self.__init__(max_episode_steps=state["max_episode_steps"], **args)


def make_vec_env(
    env_id: str,
    n_envs: int = 1,
    num_threads: int = 1,
    seed: int | None = None,
    monitor: bool = True,
    **kwargs: Any,
) -> VecEnv:
    """A :class:`GetaSB3VecEnv` of ``n_envs`` envs on ``num_threads`` Rust threads.

    ``seed`` seeds env ``i`` with ``seed + i`` at the first reset (as SB3's ``make_vec_env``).
    ``monitor=True`` wraps it in SB3's ``VecMonitor``, so that episode returns and lengths reach the
    logger as SB3's ``Monitor`` would report them. SB3's wrappers do not pickle; the batch itself
    (``venv.venv`` when monitored) does, by recreating itself from its arguments. Other kwargs are the
    env's (and ``max_episode_steps``).
    """
    venv = GetaSB3VecEnv(env_id, n_envs, num_threads, **kwargs)
    if seed is not None:
        venv.seed(seed)
    return VecMonitor(venv) if monitor else venv
