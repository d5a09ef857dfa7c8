"""Type stubs of geta._native, the pyo3 extension module (Rust)."""

from typing import Any

import numpy as np
import numpy.typing as npt

__version__: str
ENV_IDS: list[str]
MAX_THREADS: int

class Env:
    """One Rust env; ``geta.envs`` wraps it in gymnasium classes."""

    def __init__(self, env_id: str, **kwargs: Any) -> None: ...
    @property
    def env_id(self) -> str: ...
    @property
    def obs_low(self) -> npt.NDArray[np.float32]: ...
    @property
    def obs_high(self) -> npt.NDArray[np.float32]: ...
    @property
    def action_dim(self) -> int: ...
    @property
    def dt(self) -> float: ...
    @property
    def info_keys(self) -> list[str]: ...
    def reset(self, seed: int | None = None) -> npt.NDArray[np.float32]: ...
    def step(self, action: npt.NDArray[np.float64]) -> tuple[npt.NDArray[np.float32], float, bool, bool]: ...
    def info(self) -> dict[str, float | bool]: ...

class VectorEnv:
    """A batch of Rust envs stepped on a thread pool, writing into preallocated arrays."""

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
    def reset(self, seed: int | None = None, mask: npt.NDArray[np.bool_] | None = None) -> None: ...
    def step(self, actions: npt.NDArray[np.float64]) -> None: ...

class LqrBalancePolicy:
    """The observer-based LQR balance loop of each env in a batch."""

    def __init__(
        self,
        env_id: str,
        env_kwargs: dict[str, Any],
        num_envs: int = 1,
        q: npt.NDArray[np.float64] | None = None,
        r: npt.NDArray[np.float64] | None = None,
        q_o: npt.NDArray[np.float64] | None = None,
        r_o: npt.NDArray[np.float64] | None = None,
    ) -> None: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def gain(self) -> npt.NDArray[np.float64]: ...
    @property
    def observer_gain(self) -> npt.NDArray[np.float64]: ...
    def act(
        self, obs: npt.NDArray[np.float32], episode_start: npt.NDArray[np.bool_]
    ) -> npt.NDArray[np.float32]: ...
