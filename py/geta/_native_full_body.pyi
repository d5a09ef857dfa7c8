# Stub fragment for geta._native (full-body balance); the lead merges it into _native.pyi.
from typing import Any

import numpy as np
import numpy.typing as npt

class FullBodyBalance:
    """The full-body balance controller of each env in a CylinderBalance-v0 batch."""

    def __init__(
        self,
        feet: str = "flat",
        cylinder_radius: float = 0.254,
        cylinder_mass: float = 157.0,
        control: str = "torque",
        observe: str = "sensors",
        num_envs: int = 1,
        config: dict[str, Any] | None = None,
    ) -> None: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def obs_dim(self) -> int: ...
    @property
    def action_dim(self) -> int: ...
    @property
    def models(self) -> dict[str, float]: ...
    def desired_cop(self, i: int) -> npt.NDArray[np.float64]: ...
    def act(
        self, obs: npt.NDArray[np.float32], episode_start: npt.NDArray[np.bool_]
    ) -> npt.NDArray[np.float32]: ...
