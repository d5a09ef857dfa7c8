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


class SOCPTracker:
    """The motion-tracking controller of Zheng's chapter 4 (spec §8) as a policy for ``geta/MocapTrack-v0``.

    Each control step, on its own rigid-body model of the env's robot: PD accelerations toward the env's
    retargeted reference (4.8)-(4.11), the contact forces in exact friction cones that come closest to the
    base wrench they need (4.14, by Zheng & Chew's Algorithm 1 or by clarabel), and the joint torques of the
    closed-form step 2 (4.15)-(4.20). The robot state and the reference time are read from the
    observation, so the env needs ``control="torque"``, ``observe="state"`` and ``future_frames >= 1``
    (the defaults).

    Args:
        env: a ``MocapTrack-v0`` env or a geta vector env of one (then ``predict`` acts on the whole batch in
            one Rust call, GIL released).
        solver: ``"algorithm1"`` (default) or ``"clarabel"`` for step 1.
        minimize: ``None`` (default), ``"sum"`` or ``"max"``: also minimize the total contact force (§4.5.3).
    """

    def __init__(self, env, solver: str = "algorithm1", minimize: str | None = None):
        env_id, kwargs, num_envs = _env_identity(env)
        if env_id != "geta/MocapTrack-v0":
            raise ValueError(f"SOCPTracker drives geta/MocapTrack-v0, got {env_id!r}")
        self._native = _native.SocpTrackerPolicy(kwargs, num_envs, solver=solver, minimize=minimize)
        self.num_envs = num_envs

    def contact_wrenches(self, i: int = 0) -> np.ndarray:
        """The optimized contact wrenches of env ``i``'s last step, shape (2, 6): left and right foot,
        [force; moment about the ankle] in world axes."""
        return self._native.contact_wrenches(i)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """SB3's signature: returns ``(action, state)``; ``state`` and ``episode_start`` are unused (the
        tracker only keeps its last step's results)."""
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        batch = np.ascontiguousarray(obs.reshape(1, -1) if single else obs)
        if batch.ndim != 2 or batch.shape[0] != self.num_envs:
            raise ValueError(f"observation must have {self.num_envs} row(s), got shape {obs.shape}")
        actions = self._native.act(batch)
        return (actions[0] if single else actions), state


def track_clip(solver: str = "algorithm1", minimize: str | None = None, **env_kwargs) -> dict[str, Any]:
    """Tracks one clip of ``geta/MocapTrack-v0(**env_kwargs)`` from its first frame to its end (or a fall)
    with the chapter-4 tracker, all in Rust.

    Returns per-step arrays ``time`` (reference time), ``joint_error`` (RMS, rad), ``root_error`` (m),
    ``root_angle`` (rad), ``optimized`` and ``simulated`` foot wrenches (steps × 2 × 6: left/right,
    [force; moment about the ankle] in world axes; the simulated ones from the floor contact impulses),
    ``planted`` (steps × 2, the reference contact), and ``fell``, ``clip_duration`` and ``weight`` (m g, N).
    """
    return _native.track_clip(env_kwargs, solver=solver, minimize=minimize)
