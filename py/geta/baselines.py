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


def _act_with_starts(policy, observation, episode_start) -> np.ndarray:
    """One batched Rust ``act`` of a policy whose native half restarts env i where ``episode_start[i]`` is
    true (or, without ``episode_start``, on each env's first call); a single observation gives one action."""
    obs = np.asarray(observation, dtype=np.float32)
    single = obs.ndim == 1
    batch = np.ascontiguousarray(obs.reshape(1, -1) if single else obs)
    if batch.ndim != 2 or batch.shape[0] != policy.num_envs:
        raise ValueError(f"observation must have {policy.num_envs} row(s), got shape {obs.shape}")
    if episode_start is None:
        start = ~policy._started
    else:
        start = np.asarray(episode_start, dtype=bool).reshape(-1)
        if start.shape != (policy.num_envs,):
            raise ValueError(f"episode_start must have {policy.num_envs} entries, got {start.shape}")
    actions = policy._native.act(batch, np.ascontiguousarray(start))
    policy._started[:] = True
    return actions[0] if single else actions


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
        return _act_with_starts(self, observation, episode_start), state


class CyclicGait:
    """The cyclic-gait optimizer of Zheng's chapter 3 (§3.4.3, spec §7.3), in Rust.

    ``CyclicGait.optimize`` searches initial states x_s0 = [θ0, θ1, θ2, l, θ̇0, θ̇1, θ̇2, l̇] whose
    single-support step (the LQR flow (3.7) over ``period``), swing-foot landing and impact (the
    collision model (3.29) with the friction cones (3.20)) reproduce x_s0, while the cylinder rolls
    ``speed · period`` per step (3.34) and the contact stays on the sole (3.33). Each random start runs
    a Gauss-Newton SQP whose steps are QPs solved by clarabel (``method="sqp"``), or
    Levenberg-Marquardt with penalties (``method="penalty"``).

    Why SQP: ``cargo bench -p baselines --bench gait`` measured 39 of 40 starts reaching E < 1e-8 with the SQP
    (854 ms per start, 52,000x one 8x8 expm of the same run) against 2 of 40 with the penalty method
    (312 ms, 19,000x): 0.9 s per cyclic gait found against 6.2 s. ``evals/eval_cyclic_gait.py``: 98/100
    against 0/25.
    """

    @staticmethod
    def optimize(
        period: float = 0.5,
        speed: float = 0.2,
        n_starts: int = 20,
        seed: int = 0,
        params: dict[str, float] | None = None,
        method: str = "sqp",
        hip_mass: str = "split",
    ):
        """Optimal initial states from ``n_starts`` uniform random starts inside the bounds.

        Args:
            params: overrides of the nominal chapter-3 model (m0, I0, m1, I1, m2, I2, radius, l0, g)
                and of ``mu`` (friction, default 1), ``heel_length`` and ``toe_length`` (the sole,
                0.055 and 0.197 m); ``None`` means the chapter-3 values.

        Returns:
            A ``CyclicGaitResult`` with one row per converged start: ``states`` (n × 8), ``cost``
            (E of (3.32)), ``energy`` (∫τ² dt of the ankle torque over a step), ``success`` (E < 1e-8
            and the constraints hold), ``swing`` (the swing leg's pre-impact velocity), ``starts``,
            ``seconds``, ``iterations`` and ``gain``.

        Raises:
            ValueError: a request no gait can meet (the speed, sole and bounds have no common point), or bad
                arguments.
        """
        if isinstance(n_starts, bool) or not isinstance(n_starts, int) or n_starts < 1:
            raise ValueError(f"n_starts must be an integer >= 1, got {n_starts!r}")
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
        if params is not None and not isinstance(params, dict):
            raise TypeError(f"params must be a dict or None, got {type(params).__name__}")
        return _native.optimize_cyclic_gait(
            float(period), float(speed), n_starts, seed, params, method=method, hip_mass=hip_mass
        )


class CyclicGaitPolicy:
    """The optimized cyclic gait plus gait maintenance (§3.4.4, (3.36)-(3.43)) on ``geta/CyclicGait-v0``.

    The env runs the LQR loop, so the residual torque and force are zero. On the step where the swing
    foot lands (observation phase 1) the policy solves the landing IK (3.37) and the per-step NLP
    (3.43) on the nominal model (``k_p``, ``k_s`` blend the targets toward the planned gait) and sends
    the swing-leg velocity.

    Args:
        env: a ``CyclicGait-v0`` env (or wrapper), or a geta vector env of one.
        k_p, k_s: the blending gains of (3.41)-(3.42), in [0, 1].
        roll_feedback: plan each step to roll θ̇0^d T minus the last step's miss (its measured roll minus the
            roll it was planned to make), so that a model error does not bias the mean speed; ``False`` is the
            speed row (3.38) as printed. A deviation from the dissertation (evals/reports/cyclic_gait.md).
    """

    def __init__(self, env, k_p: float = 0.2, k_s: float = 0.2, roll_feedback: bool = True):
        env_id, kwargs, num_envs = _env_identity(env)
        if env_id != "geta/CyclicGait-v0":
            raise ValueError(f"CyclicGaitPolicy acts on geta/CyclicGait-v0, got {env_id!r}")
        if not isinstance(roll_feedback, bool):
            raise TypeError(f"roll_feedback must be a bool, got {type(roll_feedback).__name__}")
        self._native = _native.CyclicGaitPolicy(kwargs, num_envs, float(k_p), float(k_s), roll_feedback)
        self.num_envs = num_envs

    @property
    def planned_state(self) -> np.ndarray:
        """The planned cyclic initial state x*."""
        return self._native.planned_state

    @property
    def fallbacks(self) -> int:
        """Landings where maintenance found no plan (the nominal swing was kept)."""
        return self._native.fallbacks

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """SB3's signature: returns ``(action, state)``; ``state`` and ``episode_start`` are unused."""
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        batch = np.ascontiguousarray(obs.reshape(1, -1) if single else obs)
        if batch.ndim != 2 or batch.shape != (self.num_envs, 17):
            raise ValueError(f"observation must have shape ({self.num_envs}, 17), got {obs.shape}")
        actions = self._native.act(batch)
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
        fall_guard: blend the reference toward the clip's first frame when the centre of mass heads out of
            the support polygon (§4.6.4), the guard of ``track_clip``.
        moment_weight: step 1's weight of the base moment against its force, as in ``track_clip``.
        min_link_load: the least fraction of the robot's weight each contact link carries, as in
            ``track_clip``.
        contact_gate: the height (m) under which a sole corner may carry the reference's contact, as in
            ``track_clip``.
        kp, kd: the PD gains (4.8) on every coordinate, base included, as in ``track_clip``.
        stop_horizon: the horizon (s) of the joint stops' clip of the desired joint accelerations, as in
            ``track_clip``.
    """

    def __init__(
        self,
        env,
        solver: str = "algorithm1",
        minimize: str | None = None,
        fall_guard: bool = False,
        moment_weight: float = 1.0,
        min_link_load: float = 0.05,
        contact_gate: float = 0.005,
        kp: float = 56.0,
        kd: float = 18.0,
        stop_horizon: float = 0.1,
    ):
        env_id, kwargs, num_envs = _env_identity(env)
        if env_id != "geta/MocapTrack-v0":
            raise ValueError(f"SOCPTracker drives geta/MocapTrack-v0, got {env_id!r}")
        if not isinstance(fall_guard, bool):
            raise TypeError(f"fall_guard must be a bool, got {type(fall_guard).__name__}")
        self._native = _native.SocpTrackerPolicy(
            kwargs,
            num_envs,
            solver=solver,
            minimize=minimize,
            fall_guard=fall_guard,
            moment_weight=float(moment_weight),
            min_link_load=float(min_link_load),
            contact_gate=float(contact_gate),
            kp=float(kp),
            kd=float(kd),
            stop_horizon=float(stop_horizon),
        )
        self.num_envs = num_envs

    def guard_weight(self, i: int = 0) -> float:
        """The fall guard's blend weight of env ``i``'s last step (0: the clip, 1: its first frame)."""
        return self._native.guard_weight(i)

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


def track_clip(
    solver: str = "algorithm1",
    minimize: str | None = None,
    fall_guard: bool = False,
    moment_weight: float = 1.0,
    min_link_load: float = 0.05,
    contact_gate: float = 0.005,
    kp: float = 56.0,
    kd: float = 18.0,
    stop_horizon: float = 0.1,
    **env_kwargs,
) -> dict[str, Any]:
    """Tracks one clip of ``geta/MocapTrack-v0(**env_kwargs)`` from its first frame to its end (or a fall)
    with the chapter-4 tracker, all in Rust. With ``fall_guard`` the reference is blended toward the clip's
    first frame when the centre of mass heads out of the support polygon (§4.6.4); ``guard_weight`` records
    the blend (0: the clip, 1: the safe pose). ``moment_weight`` weighs the base moment against its force in
    step 1's norm (1: the dissertation's; below 1 an infeasible target keeps more of its force).
    ``min_link_load`` is the least fraction of the robot's weight each link in contact carries (a preload
    under step 1's forces, so a planted foot is not unloaded and lifted; 0 for the dissertation's step 1).
    ``contact_gate`` is the height (m) under which a sole corner may carry the reference's contact (a foot
    that lands late carries nothing until it arrives; ``float("inf")`` trusts the reference, as the
    dissertation does). ``kp`` and ``kd`` are the PD gains (4.8) on every coordinate, the base's included
    (the dissertation prints none; softer gains ask step 1 for less wrench than the support can give).
    ``stop_horizon`` (s): each desired joint acceleration is clipped to the constant acceleration that
    reaches the joint's stop at this horizon (the simulated joints stop at their URDF ranges, which (4.8)
    knows nothing of); 0 for the dissertation's unclipped (4.8).

    Returns per-step arrays ``time`` (reference time), ``joint_error`` (RMS, rad), ``root_error`` (m),
    ``root_angle`` (rad), ``optimized`` and ``simulated`` foot wrenches (steps × 2 × 6: left/right,
    [force; moment about the ankle] in world axes; the simulated ones from the floor contact impulses),
    ``planted`` (steps × 2, the reference contact), and ``fell``, ``clip_duration`` and ``weight`` (m g, N).
    """
    return _native.track_clip(
        env_kwargs,
        solver=solver,
        minimize=minimize,
        fall_guard=fall_guard,
        moment_weight=moment_weight,
        min_link_load=min_link_load,
        contact_gate=contact_gate,
        kp=kp,
        kd=kd,
        stop_horizon=stop_horizon,
    )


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
            ``kd_joint``, weights ``w_cop_sagittal``, ``w_contact``, ..., the position mapping's
            PIDs ``pid_sagittal_kp``, ... (geta feet), ``pid_sagittal_flat_kp``, ... (flat feet) and
            ``pid_lateral_kp``, ..., control period ``dt``); an unknown key is a ``ValueError``
            that lists the known ones.
            ``sensor_noise``, the noise the estimator assumes, defaults to the env's own
            ``sensor_noise`` kwarg: its IMU fusion and pitch- and roll-bias estimates run only on
            noisy sensors. ``pitch_bias_time`` (0.1 s, torque control) and
            ``position_pitch_bias_time`` (1 s) are the pitch-bias state's correlation times.
    """

    def __init__(self, env, config: dict[str, float] | None = None):
        env_id, kwargs, num_envs = _env_identity(env)
        if env_id != CYLINDER_BALANCE:
            raise ValueError(f"FullBodyBalance supports {CYLINDER_BALANCE}, got {env_id!r}")
        model = {k: kwargs.get(k, default) for k, default in _FULL_BODY_KWARGS.items()}
        config = {"sensor_noise": float(kwargs.get("sensor_noise", 0.0)), **(config or {})}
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
        return _act_with_starts(self, observation, episode_start), state


CYLINDER_WALK = "geta/CylinderWalk-v0"
# The env kwargs the walk's model depends on, with the env's documented defaults.
_WALK_KWARGS = {
    "feet": "geta",
    "cylinder_radius": 0.254,
    "cylinder_mass": 157.0,
    "control": "position",
    "observe": "sensors",
}


class StaticWalk:
    """The static walk of Zheng's chapter 3 (§3.3, spec §7.1) for ``geta/CylinderWalk-v0``, in Rust.

    Per control step: the foot state machine (states a-e, contact-force triggers) advances on the
    measured feet, the swing foot's F/T force and the cylinder roll; the frontal COM planner (3.1)-(3.5),
    the swing trajectory and the whole-body IK give the reference pose, COM and COP; and the full-body
    balance controller of chapter 2 tracks them: the sagittal LQR on the support foot's configuration
    about the reference's, the frontal LQR on the planned COM, and the position mapping (2.30) onto
    the ankles of the feet in support, on top of the reference pose. Runs only under
    ``control="position"``. Status: it does not walk yet. With geta feet it completes the half step
    from the start pose (shift, lift, swing, touchdown) and falls in the first roll
    (``evals/reports/static_walk.md``).

    Args:
        env: a ``geta/CylinderWalk-v0`` env, a vector env of its kind, or a wrapper of either. Its
            ``feet``, ``cylinder_radius``, ``cylinder_mass``, ``control``, ``observe`` and
            ``roll_per_step`` kwargs configure the walk (``speed`` is not supported: ``ValueError``).
        settings: overrides of ``WalkSettings::default()`` by field name (``com_kp``, ``com_kd``,
            ``max_com_offset``, ``shift_time``, ``shift_ratio``, ``unload_height``, ``roll_time``,
            ``lift_height``, ``lift_reach``, ``settle_time``, ``force_filter_time``); an unknown key is
            a ``ValueError`` that lists the known ones.
    """

    def __init__(self, env, settings: dict[str, float] | None = None):
        env_id, kwargs, num_envs = _env_identity(env)
        if env_id != CYLINDER_WALK:
            raise ValueError(f"StaticWalk supports {CYLINDER_WALK}, got {env_id!r}")
        if "speed" in kwargs:
            raise ValueError("StaticWalk walks a roll per step: make the env with roll_per_step, not speed")
        model = {k: kwargs.get(k, default) for k, default in _WALK_KWARGS.items()}
        roll = float(kwargs.get("roll_per_step", 0.1))
        self._native = _native.StaticWalk(num_envs=num_envs, roll_per_step=roll, settings=settings, **model)
        self.num_envs = num_envs
        self._started = np.zeros(num_envs, dtype=bool)

    def trace(self, i: int = 0) -> dict:
        """Env ``i``'s last step: measured and reference COM and COP, desired COP, phase (0-4: a-e)."""
        return self._native.trace(i)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """SB3's signature: returns ``(action, state)``; ``state`` is unused (the walk lives in Rust).

        ``episode_start[i]`` true starts env i's walk from its measured pose; without it, the first
        call of each env starts one.
        """
        return _act_with_starts(self, observation, episode_start), state
