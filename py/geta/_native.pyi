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

# Control design and the single LqrBalance loop (baselines::control, baselines::balance).
def lqr(
    a: npt.NDArray[np.float64],
    b: npt.NDArray[np.float64],
    q: npt.NDArray[np.float64],
    r: npt.NDArray[np.float64],
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.complex128]]: ...
def solve_care(
    a: npt.NDArray[np.float64],
    b: npt.NDArray[np.float64],
    q: npt.NDArray[np.float64],
    r: npt.NDArray[np.float64],
) -> npt.NDArray[np.float64]: ...
def expm(a: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]: ...
def discretize_zoh(
    a: npt.NDArray[np.float64], b: npt.NDArray[np.float64], dt: float
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
def kalman_gain(
    a: npt.NDArray[np.float64],
    c: npt.NDArray[np.float64],
    q_o: npt.NDArray[np.float64],
    r_o: npt.NDArray[np.float64],
) -> npt.NDArray[np.float64]: ...

class LqrBalance:
    """Observer-based LQR balance loop; plane_name is 'sagittal_flat', 'sagittal_geta' or 'frontal'.

    Defaults: Q = I with 1e4 on the leg length l (sagittal) or 100 on the COP y (frontal);
    R = 1e-2·I (flat) / 1e-3·I (geta, frontal); Q_o = blkdiag(0, I), R_o = 1e-4·I; dt = 0.002;
    u_limit = [400 N·m, 600 N] (sagittal) / [600 N] (frontal). l0 is required for 'frontal'.
    act(y): y is q (sagittal) or [y_COP, y_COM] (frontal); returns the clipped u of the linear model
    (sagittal [τ, f] with f on top of m2·g gravity compensation).
    """

    def __init__(
        self,
        plane_name: str,
        a: npt.NDArray[np.float64],
        b: npt.NDArray[np.float64],
        *,
        q: npt.NDArray[np.float64] | None = None,
        r: npt.NDArray[np.float64] | None = None,
        q_o: npt.NDArray[np.float64] | None = None,
        r_o: npt.NDArray[np.float64] | None = None,
        dt: float | None = None,
        u_limit: npt.NDArray[np.float64] | None = None,
        l0: float | None = None,
    ) -> None: ...
    @staticmethod
    def from_model(
        plane_name: str,
        params: dict[str, float] | None = None,
        *,
        q: npt.NDArray[np.float64] | None = None,
        r: npt.NDArray[np.float64] | None = None,
        q_o: npt.NDArray[np.float64] | None = None,
        r_o: npt.NDArray[np.float64] | None = None,
        dt: float | None = None,
        u_limit: npt.NDArray[np.float64] | None = None,
    ) -> LqrBalance: ...
    def geta_desired_cop(self, p0: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]: ...
    def frontal_desired_cop(self) -> float: ...
    def reset(self, x0: npt.NDArray[np.float64] | None = None) -> None: ...
    def act(self, y: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]: ...
    def set_cop_reference(self, y_ref: float) -> None: ...
    @property
    def estimate(self) -> npt.NDArray[np.float64]: ...
    @property
    def applied_estimate(self) -> npt.NDArray[np.float64]: ...
    @property
    def estimate_rate(self) -> npt.NDArray[np.float64]: ...
    @property
    def K(self) -> npt.NDArray[np.float64]: ...
    @property
    def F(self) -> npt.NDArray[np.float64]: ...
    @property
    def u_limit(self) -> npt.NDArray[np.float64]: ...
    @property
    def dt(self) -> float: ...
