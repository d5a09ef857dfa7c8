"""The dissertation's controllers as baseline policies with stable-baselines3's ``predict`` signature."""

from __future__ import annotations

from typing import Any

import numpy as np

from geta import _native


def _env_identity(env) -> tuple[str, dict[str, Any], int]:
    """(env id, env kwargs, batch size) of a geta env, vector env, or a wrapper of either."""
    inner = getattr(env, "unwrapped", env)
    if hasattr(inner, "_env_id"):  # GetaVectorEnv
        return inner._env_id, dict(inner._kwargs), inner.num_envs
    if hasattr(inner, "env_id") and hasattr(inner, "geta_kwargs"):
        return inner.env_id, dict(inner.geta_kwargs), 1
    raise TypeError(f"env must be a geta env or vector env, got {type(inner).__name__}")


def _weights(name: str, value) -> np.ndarray | None:
    if value is None:
        return None
    array = np.asarray(value, dtype=np.float64)
    if array.ndim == 1:
        array = np.diag(array)
    if array.ndim != 2:
        raise ValueError(f"{name} must be a matrix or the diagonal of one, got shape {array.shape}")
    return np.ascontiguousarray(array)


class LQRBalance:
    """The observer-based LQR balance loop of Zheng's chapter 2 (spec §2.4-2.5, §4), as a policy.

    The controller's model is built from the same kwargs as the env, so it matches the simulated
    plant unless you pass a different one. Each control step it computes u = −K x̂ from its estimate x̂,
    clips u to the env's actuator limits, and advances a discrete observer (exact ZOH of the dual-LQR
    observer, fed the applied input and the measured configuration). Only the configuration part of
    the observation is used, so it works with ``observe="state"`` and ``observe="measured"``.

    Args:
        env: a ``SagittalCylinder-v0`` or ``FrontalBalance-v0`` env, or a geta vector env of one (then
            ``predict`` acts on the whole batch in one Rust call).
        Q, R: LQR weights (matrix or diagonal). Defaults: Q = I with weight 1e4 on the leg length
            (sagittal) or 100 on the COP (frontal); R = 1e-2·I (flat feet) or 1e-3·I (geta, frontal).
        observer: ``{"Q": Q_o, "R": R_o}`` for the dual-LQR (steady-state Kalman) observer. Default:
            Q_o = blkdiag(0, I) (unknown forces act on the accelerations), R_o = 1e-4·I.
    """

    def __init__(self, env, Q=None, R=None, observer: dict[str, Any] | None = None):  # noqa: N803
        env_id, kwargs, num_envs = _env_identity(env)
        observer = observer or {}
        unknown = set(observer) - {"Q", "R"}
        if unknown:
            raise ValueError(f"observer takes the keys 'Q' and 'R', got {sorted(unknown)}")
        self._native = _native.LqrBalancePolicy(
            env_id,
            kwargs,
            num_envs,
            q=_weights("Q", Q),
            r=_weights("R", R),
            q_o=_weights("observer['Q']", observer.get("Q")),
            r_o=_weights("observer['R']", observer.get("R")),
        )
        self.num_envs = num_envs
        self._started = np.zeros(num_envs, dtype=bool)

    @property
    def K(self) -> np.ndarray:  # noqa: N802
        """The LQR gain (u = −K x̂)."""
        return self._native.gain

    @property
    def F(self) -> np.ndarray:  # noqa: N802
        """The observer gain."""
        return self._native.observer_gain

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """SB3's signature: returns ``(action, state)``; ``state`` is unused (the observer lives in Rust).

        ``episode_start[i]`` true restarts env i's estimate at the observed configuration; without it,
        the first call of each env starts an episode.
        """
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        batch = np.ascontiguousarray(obs.reshape(1, -1) if single else obs)
        if batch.ndim != 2 or batch.shape[0] != self.num_envs:
            raise ValueError(f"observation must have {self.num_envs} row(s), got shape {obs.shape}")
        if episode_start is None:
            start = ~self._started
        else:
            start = np.asarray(episode_start, dtype=bool).reshape(-1)
            if start.shape != (self.num_envs,):
                raise ValueError(f"episode_start must have {self.num_envs} entries, got {start.shape}")
        actions = self._native.act(batch, np.ascontiguousarray(start))
        self._started[:] = True
        return (actions[0] if single else actions), state


CYLINDER_BALANCE = "geta/CylinderBalance-v0"
# The env kwargs the controller's model depends on, with the env's documented defaults.
_FULL_BODY_KWARGS = {
    "feet": "flat",
    "cylinder_radius": 0.254,
    "cylinder_mass": 157.0,
    "control": "torque",
    "observe": "sensors",
}


class FullBodyBalance:
    """The full-body balance controller of Zheng's chapter 2 for ``geta/CylinderBalance-v0``.

    Each control step (in Rust, one call for the whole batch) it measures the COP from the ankle
    force/torque sensors (2.16)-(2.20), the simplified models' configuration (§2.5.3) and the COM from
    forward kinematics on geta's own model of the humanoid; estimates the pelvis and cylinder states
    from the sensors (or takes them from ``observe="privileged"``); runs the sagittal (flat or geta)
    and frontal LQR loops on models lumped from the humanoid; and maps the desired COP to joint
    torques by the QP (2.21)-(2.29), or with ``control="position"`` to joint targets by the PID (2.30).

    Args:
        env: a ``geta/CylinderBalance-v0`` env, a vector env of one, or a wrapper of either. Its
            ``feet``, ``cylinder_radius``, ``cylinder_mass``, ``control`` and ``observe`` kwargs
            configure the controller's model.
        config: overrides of ``FullBodyConfig::default()`` by field name (gains ``kp_joint``,
            ``kd_joint``, weights ``w_cop_sagittal``, ``w_contact``, ..., PID ``pid_sagittal_kp``, ...,
            control period ``dt``); an unknown key is a ``ValueError`` that lists the known ones.
    """

    def __init__(self, env, config: dict[str, float] | None = None):
        env_id, kwargs, num_envs = _env_identity(env)
        if env_id != CYLINDER_BALANCE:
            raise ValueError(f"FullBodyBalance supports {CYLINDER_BALANCE}, got {env_id!r}")
        model = {k: kwargs.get(k, default) for k, default in _FULL_BODY_KWARGS.items()}
        self._native = _native.FullBodyBalance(num_envs=num_envs, config=config, **model)
        self.num_envs = num_envs
        self._started = np.zeros(num_envs, dtype=bool)

    @property
    def models(self) -> dict[str, float]:
        """The simplified models' parameters lumped from the humanoid and the cylinder."""
        return self._native.models

    def desired_cop(self, i: int = 0) -> np.ndarray:
        """Env ``i``'s desired COP (world x, y, z) of the last step."""
        return self._native.desired_cop(i)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """SB3's signature: returns ``(action, state)``; ``state`` is unused (the controller lives in Rust).

        ``episode_start[i]`` true makes env i's current pose its posture reference and restarts its
        loops at the measured configuration; without it, the first call of each env starts an episode.
        """
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        batch = np.ascontiguousarray(obs.reshape(1, -1) if single else obs)
        if batch.ndim != 2 or batch.shape[0] != self.num_envs:
            raise ValueError(f"observation must have {self.num_envs} row(s), got shape {obs.shape}")
        if episode_start is None:
            start = ~self._started
        else:
            start = np.asarray(episode_start, dtype=bool).reshape(-1)
            if start.shape != (self.num_envs,):
                raise ValueError(f"episode_start must have {self.num_envs} entries, got {start.shape}")
        actions = self._native.act(batch, np.ascontiguousarray(start))
        self._started[:] = True
        return (actions[0] if single else actions), state
