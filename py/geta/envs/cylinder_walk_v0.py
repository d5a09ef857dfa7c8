"""``geta/CylinderWalk-v0``."""

from __future__ import annotations

from typing import Any

from geta.envs.base import GetaEnv


class CylinderWalkEnv(GetaEnv):
    r"""The full-body humanoid of ``CylinderBalance-v0`` walking on top of the free-rolling cylinder.

    Zheng's chapter 3 static gait: the robot stays on top of the cylinder and rolls it forward by
    stepping, one foot at a time, with a double-support phase between steps. The world, robot,
    sensors, control modes and fall rules are those of ``geta.envs.CylinderBalanceEnv`` (the Rust env
    holds one and steps it); the defaults differ where a walk needs it: geta feet, position control
    (the combination that balances best), no push, and the cylinder free to travel 20 m. The baseline is
    ``geta.baselines.StaticWalk``.

    ## Action space
    ``Box(-1, 1, (25,), float32)``, as in ``CylinderBalance-v0``: joint position targets
    (``control="position"``, default: target q_j = mid_j + a_j · half_j of the URDF range, PD servos) or
    joint torques (``control="torque"``: τ_j = a_j · effort_j).

    ## Observation space
    As in ``CylinderBalance-v0``: the 72 sensor readings (pelvis IMU, encoders, ankle F/T), and with
    ``observe="privileged"`` 19 more (pelvis and cylinder state), 91 in all.

    ## Steps
    A step is a completed foot placement: a foot that has been off the cylinder for at least
    ``min_swing_time`` lands and stays on it for ``min_stance_time`` while carrying at least
    ``min_stance_force`` (a swing foot tapping the cylinder is no step). ``info["steps"]`` counts them;
    ``info["roll_per_step"]`` is the cylinder roll (rad) between the last two counted landings (the
    first step's: since reset).

    ## Rewards
    reward = alive + tracking + upright + feet + effort, each in ``info``:

    | term | value |
    |---|---|
    | ``reward_alive`` | ``healthy_reward`` (1.0) |
    | ``reward_tracking`` | ``roll_per_step`` = α: at each completed step ``tracking_weight`` (100) · (1 − ((roll − α)/α)²), else 0; ``speed`` = v: −``tracking_weight`` · (ω_cyl − v)² every step |
    | ``reward_upright`` | −``upright_weight`` (1.0) · tilt², tilt = angle of the pelvis z axis from vertical |
    | ``reward_feet`` | −``feet_weight`` (0.5) when neither foot touches the cylinder |
    | ``reward_effort`` | −``effort_weight`` (1e-3) · ‖action‖² |

    ## Episode end
    Terminated when the robot falls (pelvis tilt > ``fall_angle`` or the pelvis more than ``fall_height``
    below its initial height), both feet have been off the cylinder for more than ``foot_off_time`` (one
    foot in the air is the gait), or the cylinder has travelled more than ``max_cylinder_travel``.
    Truncated after ``max_episode_steps`` (20000 = 40 s at the default ``frame_skip``) or when the
    simulation diverges (``info["diverged"]``, as in ``CylinderBalance-v0``).

    ## Info
    The reward terms, ``steps``, ``roll_per_step`` (rad), ``cylinder_roll`` (rad since reset, forward
    positive, unwrapped), ``cylinder_speed`` (rad/s), ``cylinder_x`` (m), ``pelvis_height`` (m), ``tilt``
    (rad), ``left_contact``, ``right_contact``, ``left_force``, ``right_force`` (N, each foot on the
    cylinder), ``push_force`` (N), ``limit_violation`` (rad), ``time`` (s) and ``diverged``.

    ## Arguments
    | kwarg | default | meaning |
    |---|---|---|
    | ``roll_per_step`` | 0.1 | commanded cylinder roll per step (rad, in (0, 0.5]); exclusive with ``speed`` |
    | ``speed`` | none | commanded mean rolling speed (rad/s, in (0, 2]); exclusive with ``roll_per_step`` |
    | ``feet`` | ``"geta"`` | ``"flat"`` or ``"geta"`` |
    | ``control`` | ``"position"`` | ``"position"`` or ``"torque"`` (with its substeps and contacts, see ``CylinderBalance-v0``) |
    | ``cylinder_radius``, ``cylinder_mass``, ``friction`` | 0.254, 157, 1.0 | as in ``CylinderBalance-v0`` |
    | ``push_force``, ``push_duration``, ``push_time``, ``push_time_low``, ``push_time_high``, ``push_direction`` | 0 N, ... | hip push, as in ``CylinderBalance-v0`` (none by default) |
    | ``sensor_noise``, ``mass_scale``, ``observe``, ``frame_skip``, ``substeps``, ``contact_frequency``, ``contact_damping_ratio``, ``reset_noise_scale`` | as in ``CylinderBalance-v0`` | |
    | ``fall_angle``, ``fall_height`` | 0.8, 0.3 | termination: pelvis tilt (rad), pelvis drop (m) |
    | ``max_cylinder_travel`` | 20 | termination: cylinder travel (m) |
    | ``foot_off_time`` | 0.05 | termination: both feet off the cylinder (s) |
    | ``min_swing_time`` | 0.05 | time a foot must be off the cylinder for its landing to complete a step (s) |
    | ``min_stance_time``, ``min_stance_force`` | 0.1, 100 | a landing completes the step once the foot has stayed on the cylinder this long (s) and carries this normal force (N) |
    | ``healthy_reward``, ``tracking_weight``, ``upright_weight``, ``feet_weight``, ``effort_weight`` | 1, 100, 1, 0.5, 1e-3 | reward weights |
    | ``max_episode_steps`` | 20000 | gymnasium time limit (40 s) |

    ## Version history
    - v0: initial release. Within v0, before any release: stops on the spherical joints' Euler angles at
      their URDF ranges (as the knees and elbows had).
    """

    env_id = "geta/CylinderWalk-v0"

    def __init__(self, render_mode: str | None = None, **kwargs: Any):
        super().__init__(render_mode=render_mode, **kwargs)
