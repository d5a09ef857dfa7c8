"""Batched geta envs: ``gymnasium.make_vec(id, num_envs, vectorization_mode="vector_entry_point")``.

The whole batch steps in Rust on a pool of ``num_threads`` threads with the GIL released, writing into
numpy arrays that are allocated once. Env ``i`` of a batch reset with ``seed=s`` is seeded with ``s + i``,
as gymnasium's ``SyncVectorEnv`` seeds its envs, so a batch equals the single envs stepped one by one.
Results are bit-identical at any thread count.
"""

from __future__ import annotations

from typing import Any

import gymnasium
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

#: Attributes ``get_attr`` and ``call`` answer: the same for every env of the batch...
SHARED_ATTRIBUTES = (
    "action_space",
    "dt",
    "env_id",
    "geta_kwargs",
    "max_episode_steps",
    "metadata",
    "observation_space",
    "render_mode",
    "spec",
)
#: ... or one value per env, read from the Rust batch.
PER_ENV_ATTRIBUTES = ("elapsed_steps",)
#: Attributes ``set_attr`` changes (one value for the whole batch).
SETTABLE_ATTRIBUTES = ("max_episode_steps",)


def check_count(name: str, value: Any) -> int:
    """An int >= 1 (num_envs, num_threads), or a TypeError/ValueError naming the parameter."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__}")
    if value < 1:
        raise ValueError(f"{name} must be an integer >= 1, got {value}")
    return int(value)


class GetaVectorEnv(VectorEnv):
    """A ``gymnasium.vector.VectorEnv`` of ``num_envs`` copies of a geta env, stepped in Rust.

    Args:
        env_id: a geta env id, e.g. ``"geta/SagittalCylinder-v0"``.
        num_envs: batch size (>= 1).
        num_threads: Rust worker threads (1 .. the machine's cores, ``geta._native.MAX_THREADS``).
        autoreset_mode: ``AutoresetMode.NEXT_STEP`` (gymnasium's default), ``SAME_STEP`` (the final
            observation and info go to ``info["final_obs"]`` / ``info["final_info"]``) or ``DISABLED``
            (reset ended envs with ``reset(options={"reset_mask": mask})``).
        max_episode_steps: time limit per episode (truncation), from the registry by default.
        copy: return copies of the output arrays (default, as gymnasium). With ``copy=False`` each call
            returns the same arrays (the info arrays are views of one buffer too), overwritten by the next
            step: zero-copy, but keep copies yourself.
        **kwargs: the env's kwargs (see its documentation).

    Seeding: ``reset(seed=s)`` seeds env ``i`` with ``s + i``; ``reset(seed=[s0, s1, ...])`` seeds each env
    (``None`` entries continue their stream); ``reset()`` continues every env's stream (a batch never
    seeded draws ``s`` from ``np_random``).

    ``get_attr(name)`` / ``call(name)`` return one value per env for the names in ``SHARED_ATTRIBUTES`` and
    ``PER_ENV_ATTRIBUTES`` (``elapsed_steps``: steps of each env's current episode); ``set_attr`` changes
    ``max_episode_steps`` (from the next step on). Other names raise ``AttributeError`` listing these:
    the envs live in Rust, so there are no Python sub-env objects to reach into.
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
        num_envs, num_threads = check_count("num_envs", num_envs), check_count("num_threads", num_threads)
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            allowed = ", ".join(repr(m.value) for m in AutoresetMode)
            raise ValueError(f"autoreset_mode must be one of {allowed}, got {autoreset_mode!r}") from None
        if render_mode is not None:
            raise ValueError("render_mode is not supported by batched envs; render a single env instead")
        self._native = _native.VectorEnv(
            env_id, num_envs, num_threads, _MODES[mode], max_episode_steps, **kwargs
        )
        self._env_id, self._kwargs, self._copy = env_id, dict(kwargs), copy
        single = _native.Env(env_id, **kwargs)
        self.num_envs = num_envs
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
        self._mask_keys = [f"_{key}" for key in self._info_keys]
        self._ones = np.ones(self.num_envs, dtype=bool)
        self._all_reported = np.ones(self.num_envs, dtype=bool)
        self._all_reported.flags.writeable = False  # one mask shared by every key of every step
        self._info_views = list(self._info.T)  # each key's column of the info buffer, for copy=False
        # With copy=False every step's infos are the same views and masks: built once, copied per step
        # (building them per step was half of a 1-env step's Python time).
        self._view_infos = dict.fromkeys(self._mask_keys, self._all_reported)
        self._view_infos.update(zip(self._info_keys, self._info_views, strict=True))
        self._diverged = np.zeros(self.num_envs, dtype=bool)  # the bool view of "diverged", copy=False
        self._seeded = False
        self._same_step = mode == AutoresetMode.SAME_STEP

    @property
    def num_threads(self) -> int:
        return self._native.num_threads

    @property
    def env_id(self) -> str:
        return self._env_id

    @property
    def max_episode_steps(self) -> int | None:
        return self._native.max_episode_steps

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None):
        mask = None
        if options and "reset_mask" in options:
            mask = np.ascontiguousarray(options["reset_mask"])
            if mask.dtype != np.bool_:
                raise TypeError(f"reset_mask must be a numpy bool array, got dtype {mask.dtype}")
            if mask.shape != (self.num_envs,):
                raise ValueError(f"reset_mask must have shape ({self.num_envs},), got {mask.shape}")
        seeds = None
        if isinstance(seed, (list, tuple)):
            if len(seed) != self.num_envs:
                raise ValueError(
                    f"a list of seeds must have num_envs = {self.num_envs} entries, got {len(seed)}"
                )
            seeds = [_seed_value(s) for s in seed]
            seed = None
        elif seed is not None:
            seed = _seed_value(seed)
        elif not self._seeded:
            seed = int(self.np_random.integers(2**62))
        self._seeded = True
        self._native.reset(seed, mask, seeds)
        return self._out(self._obs), self._infos(self._info, self._ones if mask is None else mask)

    def step(self, actions):
        try:
            # The native step takes float64 and float32 arrays as they are (one copy into Rust).
            self._native.step(actions)
        except TypeError:
            # Lists, other dtypes: converted once; an unconvertible batch raises numpy's error.
            self._native.step(np.asarray(actions, dtype=np.float64))
        infos = self._infos(self._info, self._ones)
        if self._same_step and self._has_final.any():
            ended = self._has_final.copy()
            final_obs = np.full(self.num_envs, None, dtype=object)
            for i in np.flatnonzero(ended):
                final_obs[i] = self._final_obs[i].copy()
            infos["final_obs"], infos["_final_obs"] = final_obs, ended
            infos["final_info"], infos["_final_info"] = self._infos(self._final_info, ended), ended
        if self._copy:
            return (
                self._obs.copy(),
                self._rewards.copy(),
                self._terminated.copy(),
                self._truncated.copy(),
                infos,
            )
        return self._obs, self._rewards, self._terminated, self._truncated, infos

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """One value per env of a documented attribute (see the class docstring)."""
        if name == "elapsed_steps":
            return tuple(int(k) for k in self._native.elapsed_steps())
        if name not in SHARED_ATTRIBUTES:
            known = ", ".join(SHARED_ATTRIBUTES + PER_ENV_ATTRIBUTES)
            raise AttributeError(f"geta vector envs answer get_attr/call for {known}; got {name!r}")
        value = self._single_attribute(name)
        return tuple(value for _ in range(self.num_envs))

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """As ``SyncVectorEnv.call``: the documented attributes are values, so they take no arguments."""
        if args or kwargs:
            raise TypeError(f"{name!r} is an attribute of geta envs, not a method: call it without arguments")
        return self.get_attr(name)

    def set_attr(self, name: str, values: Any) -> None:
        """Sets ``max_episode_steps`` of every env: one value, or a list of num_envs equal values."""
        if name not in SETTABLE_ATTRIBUTES:
            raise AttributeError(
                f"geta vector envs can set_attr {', '.join(SETTABLE_ATTRIBUTES)}; got {name!r}"
            )
        if isinstance(values, (list, tuple)):
            if len(values) != self.num_envs:
                raise ValueError(f"set_attr needs one value or {self.num_envs} values, got {len(values)}")
            if any(v != values[0] for v in values):
                raise ValueError(f"{name} is one value for the whole batch; got different values {values}")
            values = values[0]
        if values is not None and (isinstance(values, bool) or not isinstance(values, (int, np.integer))):
            raise TypeError(f"{name} must be an integer >= 1 or None, got {type(values).__name__}")
        self._native.max_episode_steps = None if values is None else int(values)

    def _single_attribute(self, name: str) -> Any:
        if name == "observation_space":
            return self.single_observation_space
        if name == "action_space":
            return self.single_action_space
        if name == "metadata":
            return {"render_modes": ["rgb_array"], "render_fps": self.metadata["render_fps"]}
        if name == "geta_kwargs":
            return dict(self._kwargs)
        if name == "spec":
            spec = gymnasium.spec(self._env_id)
            return spec.copy() if hasattr(spec, "copy") else spec
        return getattr(self, name)

    def _out(self, array: np.ndarray) -> np.ndarray:
        return array.copy() if self._copy else array

    def _infos(self, table: np.ndarray, mask: np.ndarray) -> dict[str, Any]:
        """gymnasium's batched infos: one array per key, and its `_key` mask of the envs that report it
        (the others hold zeros, as gymnasium's vector envs fill them). Each key's array is a row of the
        transposed table: one copy for all keys, none with ``copy=False`` (views of the buffer)."""
        every = mask is self._ones
        if every and not self._copy and table is self._info:
            infos = self._view_infos.copy()
            if "diverged" in infos:
                infos["diverged"] = np.not_equal(infos["diverged"], 0.0, out=self._diverged)
            return infos
        columns = table.T.copy()
        if every:
            reported = self._all_reported
        else:
            columns[:, ~mask] = 0.0
            reported = mask.copy()
            reported.flags.writeable = False  # shared by every key
        infos = dict.fromkeys(self._mask_keys, reported)
        infos.update(zip(self._info_keys, columns, strict=True))
        if "diverged" in infos:
            infos["diverged"] = infos["diverged"] != 0.0
        return infos

    def __repr__(self) -> str:
        return f"GetaVectorEnv({self._env_id}, num_envs={self.num_envs}, num_threads={self.num_threads})"

    def __getstate__(self):
        return {
            "env_id": self._env_id,
            "num_envs": self.num_envs,
            "num_threads": self.num_threads,
            "autoreset_mode": self.metadata["autoreset_mode"],
            "max_episode_steps": self.max_episode_steps,
            "copy": self._copy,
            "kwargs": self._kwargs,
            "spec": self.spec,
        }

    def __setstate__(self, state):
        state = dict(state)
        kwargs, spec = state.pop("kwargs"), state.pop("spec", None)
        # A batch unpickled on a smaller machine (a Ray worker) keeps working on the cores it has.
        state["num_threads"] = min(state["num_threads"], _native.MAX_THREADS)
        self.__init__(**state, **kwargs)
        self.spec = spec


def _seed_value(seed: Any) -> int | None:
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise TypeError(f"seed must be a non-negative integer, a list of them or None, got {seed!r}")
    return int(seed)
