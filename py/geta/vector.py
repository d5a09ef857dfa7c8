"""Batched geta envs: ``gymnasium.make_vec(id, num_envs, vectorization_mode="vector_entry_point")``.

The whole batch steps in Rust on a pool of ``num_threads`` threads with the GIL released, writing into
numpy arrays that are allocated once. Env ``i`` of a batch reset with ``seed=s`` is seeded with ``s + i``,
as gymnasium's ``SyncVectorEnv`` seeds its envs, so a batch equals the single envs stepped one by one.
Results are bit-identical at any thread count.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from geta import _native
from geta._registration import env_class

_MODES = {
    AutoresetMode.NEXT_STEP: "next_step",
    AutoresetMode.SAME_STEP: "same_step",
    AutoresetMode.DISABLED: "disabled",
}


class GetaVectorEnv(VectorEnv):
    """A ``gymnasium.vector.VectorEnv`` of ``num_envs`` copies of a geta env, stepped in Rust.

    Args:
        env_id: a geta env id, e.g. ``"geta/SagittalCylinder-v0"``.
        num_envs: batch size (>= 1).
        num_threads: Rust worker threads (1 .. the machine's cores); default 1.
        autoreset_mode: ``AutoresetMode.NEXT_STEP`` (gymnasium's default), ``SAME_STEP`` (the final
            observation and info go to ``info["final_obs"]`` / ``info["final_info"]``) or ``DISABLED``
            (reset ended envs with ``reset(options={"reset_mask": mask})``).
        max_episode_steps: time limit per episode (truncation), from the registry by default.
        copy: return copies of the output arrays (default, as gymnasium). With ``copy=False`` each call
            returns the same arrays, overwritten by the next step: zero-copy, but keep copies yourself.
        **kwargs: the env's kwargs (see its documentation).
    """

    def __init__(
        self,
        env_id: str,
        num_envs: int,
        num_threads: int = 1,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        copy: bool = True,
        **kwargs: Any,
    ):
        for name, value in (("num_envs", num_envs), ("num_threads", num_threads)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise TypeError(f"{name} must be an integer, got {type(value).__name__}")
        mode = AutoresetMode(autoreset_mode)
        if render_mode is not None:
            raise ValueError("render_mode is not supported by batched envs; render a single env instead")
        self._native = _native.VectorEnv(
            env_id, int(num_envs), int(num_threads), _MODES[mode], max_episode_steps, **kwargs
        )
        self._env_id, self._kwargs, self._copy = env_id, dict(kwargs), copy
        self._max_episode_steps = max_episode_steps
        single = _native.Env(env_id, **kwargs)
        self.num_envs = int(num_envs)
        self.single_observation_space = spaces.Box(single.obs_low, single.obs_high, dtype=np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(single.action_dim,), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.dt = single.dt
        self.metadata = {
            "autoreset_mode": mode,
            "render_fps": round(1.0 / single.dt),
            "render_modes": [],
        }
        self.render_mode = None
        self.env_class = env_class(env_id)
        (
            self._obs,
            self._rewards,
            self._terminated,
            self._truncated,
            self._info,
            self._final_obs,
            self._final_info,
            self._has_final,
        ) = self._native.buffers()
        self._info_keys = self._native.info_keys
        self._ones = np.ones(self.num_envs, dtype=bool)
        self._seeded = False

    @property
    def num_threads(self) -> int:
        return self._native.num_threads

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        mask = None
        if options and "reset_mask" in options:
            mask = np.ascontiguousarray(options["reset_mask"], dtype=bool)
            if mask.shape != (self.num_envs,):
                raise ValueError(f"reset_mask must have shape ({self.num_envs},), got {mask.shape}")
        if isinstance(seed, (list, tuple)):
            raise TypeError("seed must be an int or None; env i is seeded with seed + i")
        if seed is None and not self._seeded:
            seed = int(self.np_random.integers(2**62))
        self._seeded = True
        self._native.reset(seed, mask)
        return self._out(self._obs), self._infos(self._info, self._ones)

    def step(self, actions):
        actions = np.asarray(actions, dtype=np.float64)
        if actions.shape != self.action_space.shape:
            raise ValueError(f"actions must have shape {self.action_space.shape}, got {actions.shape}")
        self._native.step(np.ascontiguousarray(actions))
        infos = self._infos(self._info, self._ones)
        if self.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP and self._has_final.any():
            ended = self._has_final.copy()
            final_obs = np.full(self.num_envs, None, dtype=object)
            for i in np.flatnonzero(ended):
                final_obs[i] = self._final_obs[i].copy()
            infos["final_obs"], infos["_final_obs"] = final_obs, ended
            infos["final_info"], infos["_final_info"] = self._infos(self._final_info, ended), ended
        return (
            self._out(self._obs),
            self._out(self._rewards),
            self._out(self._terminated),
            self._out(self._truncated),
            infos,
        )

    def _out(self, array: np.ndarray) -> np.ndarray:
        return array.copy() if self._copy else array

    def _infos(self, table: np.ndarray, mask: np.ndarray) -> dict[str, Any]:
        infos: dict[str, Any] = {}
        for j, key in enumerate(self._info_keys):
            column = table[:, j] != 0.0 if key == "diverged" else table[:, j].copy()
            infos[key], infos[f"_{key}"] = column, mask.copy()
        return infos

    def __getstate__(self):
        return {
            "env_id": self._env_id,
            "num_envs": self.num_envs,
            "num_threads": self.num_threads,
            "autoreset_mode": self.metadata["autoreset_mode"],
            "max_episode_steps": self._max_episode_steps,
            "copy": self._copy,
            "kwargs": self._kwargs,
        }

    def __setstate__(self, state):
        kwargs = state.pop("kwargs")
        self.__init__(**state, **kwargs)
