"""Stub fragment of geta._native: the batched vector env (replaces the VectorEnv class in _native.pyi)."""

from typing import Any

import numpy as np
import numpy.typing as npt

MAX_THREADS: int

class VectorEnv:
    """A batch of Rust envs stepped on a persistent worker pool, writing into preallocated arrays."""

    def __init__(
        self,
        env_id: str,
        num_envs: int,
        num_threads: int,
        autoreset_mode: str,
        max_episode_steps: int | None = None,
        **kwargs: Any,
    ) -> None: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def num_threads(self) -> int: ...
    @property
    def info_keys(self) -> list[str]: ...
    @property
    def max_episode_steps(self) -> int | None: ...
    @max_episode_steps.setter
    def max_episode_steps(self, limit: int | None) -> None: ...
    def elapsed_steps(self) -> npt.NDArray[np.uint64]: ...
    def buffers(
        self,
    ) -> tuple[
        npt.NDArray[np.float32],
        npt.NDArray[np.float64],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
        npt.NDArray[np.float64],
        npt.NDArray[np.float32],
        npt.NDArray[np.float64],
        npt.NDArray[np.bool_],
    ]: ...
    def reset(
        self,
        seed: int | None = None,
        mask: npt.NDArray[np.bool_] | None = None,
        seeds: list[int | None] | None = None,
    ) -> None: ...
    def step(self, actions: npt.NDArray[np.float64]) -> None: ...
