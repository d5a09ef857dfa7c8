"""``geta/CylinderBalance-v0``."""

from __future__ import annotations

from typing import Any

from geta.envs.base import GetaEnv


class CylinderBalanceEnv(GetaEnv):
    r"""The full-body humanoid of Zheng's chapter 2 balancing on a free-rolling cylinder, in 3D.

    A 1.70 m, 65 kg humanoid (25 torque-controlled joints, the shipped URDF with ``feet="flat"`` or
    ``"geta"``) stands on a cylinder (radius ``cylinder_radius``, mass ``cylinder_mass``, axis along y)
    that rolls freely on the floor in x, the sagittal direction. It is pushed at the hip and must keep its
    balance by rolling the cylinder under it. The physics is rapier (reduced-coordinate multibody; waist,
    shoulders, hips and ankles as spherical joints whose three URDF angles are Euler angles; every joint
    stops at its URDF range, a spherical joint on each of its Euler angles; joint torques
    applied exactly as torque pairs and clipped to the URDF effort limits; the cylinder contact fix that
    keeps a rolling cylinder's energy to 1e-3 over 10 s). One 2 ms physics step per env step: 500 Hz control
    (``frame_skip`` steps per env step to change it). Solver substeps and contact softness depend on
    ``control`` (see the kwargs): the torque loop needs stiff contacts (6 substeps, 150 Hz, damping ratio
    10; with rapier's default 30 Hz the loaded front geta tooth sinks 19 mm in 0.15 s and the foot tips),
    the position servos hold only on rapier's default soft ones (1 substep, 30 Hz, ratio 10). The robot starts at rest on top
    of the cylinder, facing +x, feet side by side along the cylinder axis, in a slight crouch whose centre
    of mass is straight above the contact (flat feet: the contact line under the ankles; geta: the two teeth
    straddling the top). It is not statically stable: without control it falls in about 0.3 s. Reset seats flat
    feet: the robot is built at the noisy reset pose and held there for ``settle_time`` (0.1 s) by stiff
    joint servos on the cylinder locked against rolling (free to seat on the floor), then the cylinder is
    released and the episode starts (``info["time"]`` 0, the push time counted from here). So the first
    observation is a loaded standing state: the ankle F/T carry the static contact force (their vertical
    sum is the robot's weight to 2%), the joints are at the reset angles, the robot is still. With
    ``settle_time=0`` (the default for geta feet, whose two teeth let the held robot sway and lean onto
    one tooth) the first observation's F/T read 0 N (no contact solved yet) and the feet seat under the
    controller.

    A controller's model of the robot is ``env.unwrapped`` 's Rust ``CylinderBalance::robot()`` (the
    shipped URDF with the env's feet, unscaled masses: ``geta.model`` loads the same file), with the
    cylinder radius and feet given by the kwargs.

    ## Action space
    ``Box(-1, 1, (25,), float32)`` in ``Robot::joints`` order (``geta.model``'s joint names); clipped to
    [-1, 1].

    | ``control`` | action j means |
    |---|---|
    | ``"torque"`` (default) | τ_j = a_j · effort_j (the URDF effort limit: 150 N·m waist, hips and knees, 100 ankles, 60 shoulders, 40 elbows) |
    | ``"position"`` | target q_j = mid_j + a_j · half_j (mid and half-width of the joint's URDF range), tracked by PD servos: τ_j = kp_j (target − encoder angle) with kp_j = 5 · effort_j N·m/rad, damping kd_j = kp_j / 20 N·m·s/rad as rapier's implicit joint damping; torques clipped to the effort limits |

    NaN or infinite actions raise ``ValueError``.

    ## Observation space
    ``Box(-inf, inf, (72,), float32)`` (``observe="sensors"``), what the robot's sensors measure:

    | index | meaning |
    |---|---|
    | 0-3 | pelvis orientation quaternion (x, y, z, w), pelvis frame to world (IMU) |
    | 4-6 | pelvis angular velocity, pelvis frame (rad/s, gyro) |
    | 7-9 | pelvis specific force a − g, pelvis frame (m/s², accelerometer; ≈ +9.81 z at rest) |
    | 10-34 | joint angles (rad, encoders), action order |
    | 35-59 | joint rates (rad/s) |
    | 60-65 | left ankle F/T: force (3, N) then moment (3, N·m) on the foot from what it touches, ``l_foot`` frame, moment about the ankle (the ``l_foot`` origin); from the contact impulses / dt |
    | 66-71 | the same for ``r_foot`` |

    ``observe="privileged"`` appends 19 (91 in all): pelvis position (3, world), pelvis linear velocity
    (3, world), cylinder centre (3), cylinder orientation quaternion (x, y, z, w) (4), cylinder linear
    velocity (3) and angular velocity (3), all in the world frame.

    With ``sensor_noise = s`` every sensor gets white Gaussian noise and a constant per-episode bias, both
    seeded by ``reset(seed=...)``, at ``s`` times these levels (std per sample / std of the bias):
    orientation 0.002 / 0.005 rad, gyro 0.01 / 0.002 rad/s, accelerometer 0.05 / 0.05 m/s², encoder angle
    1e-4 / 1e-3 rad, encoder rate 0.01 / 0 rad/s, F/T force 1 / 2 N, F/T moment 0.05 / 0.1 N·m.

    ## Rewards
    reward = alive + upright + feet + rest + effort, each in ``info``:

    | term | value |
    |---|---|
    | ``reward_alive`` | ``healthy_reward`` (1.0) |
    | ``reward_upright`` | −``upright_weight`` (1.0) · tilt², tilt = angle of the pelvis z axis from vertical |
    | ``reward_feet`` | −``feet_weight`` (0.5) · (feet not touching the cylinder) / 2 |
    | ``reward_rest`` | −``rest_weight`` (0.1) · ω_cyl², the cylinder's roll rate |
    | ``reward_effort`` | −``effort_weight`` (1e-3) · ‖action‖² |

    ## Episode end
    Terminated when the robot falls (pelvis tilt > ``fall_angle`` or the pelvis more than ``fall_height``
    below its initial height), a foot has lost the cylinder for more than ``foot_off_time``, or the
    cylinder has rolled more than ``max_cylinder_travel`` from its start. Truncated after
    ``max_episode_steps`` (10000 = 20 s at the default ``frame_skip``; pass ``max_episode_steps`` to
    ``gymnasium.make`` with another ``frame_skip``), or when the simulation diverges (non-finite or absurd
    state: then ``info["diverged"]`` is True, the last finite observation is returned; call ``reset()``).
    ``torque_limit_scale=1e9`` with full actions shows it.

    ## Info
    The reward terms, ``push_force`` (N, acting now), ``pelvis_height`` (m), ``tilt`` (rad), ``cylinder_x``
    (m), ``cylinder_speed`` (roll rate, rad/s), ``left_contact``, ``right_contact`` (foot touches the
    cylinder), ``normal_force`` (N, feet on the cylinder), ``limit_violation`` (rad by which the joint
    angles exceed their URDF ranges, summed: the stops are soft, a joint driven into one overshoots by a few
    mrad), ``time`` (s) and ``diverged``.

    ## Arguments
    | kwarg | default | meaning |
    |---|---|---|
    | ``feet`` | ``"flat"`` | ``"flat"`` or ``"geta"`` |
    | ``cylinder_radius`` | 0.254 | m, in [0.1, 1] |
    | ``cylinder_mass`` | 157 | kg (solid, 1 m long) |
    | ``friction`` | 1.0 | Coulomb friction of the cylinder and the robot (the floor's is 1) |
    | ``push_force``, ``push_duration`` | 20, 0.1 | hip push (N, s), at the pelvis centre of mass |
    | ``push_time`` | ``"random"`` | start (s), or ``"random"``: uniform in [``push_time_low``, ``push_time_high``) = [0.5, 2) |
    | ``push_direction`` | ``"sagittal"`` | ``"sagittal"`` (+x), ``"frontal"`` (+y) or an angle in rad from +x about +z |
    | ``sensor_noise`` | 0 | scale of the sensor noise levels above |
    | ``mass_scale`` | 1 | factor on the simulated robot's link masses and inertias (model error; the controller-side model keeps the URDF's) |
    | ``control`` | ``"torque"`` | ``"torque"`` or ``"position"`` |
    | ``frame_skip`` | 1 | 2 ms physics steps per env step |
    | ``substeps`` | 6 (torque), 1 (position) | rapier solver substeps per physics step, an integer >= 1 |
    | ``contact_frequency`` | 150 (torque), 30 (position) | natural frequency (Hz, > 0) of every contact (feet on the cylinder, cylinder on the floor) |
    | ``contact_damping_ratio`` | 10 | damping ratio (> 0) of every contact |
    | ``observe`` | ``"sensors"`` | ``"sensors"`` or ``"privileged"`` |
    | ``torque_limit_scale`` | 1 | factor on the effort limits (action scale and clipping) |
    | ``reset_noise_scale`` | 0.005 | uniform noise (rad) on the initial joint angles |
    | ``settle_time`` | 0.1 (flat), 0 (geta) | s in [0, 1]: reset's hold phase on the locked cylinder (above); 0 for none |
    | ``fall_angle``, ``fall_height`` | 0.8, 0.3 | termination: pelvis tilt (rad), pelvis drop (m) |
    | ``max_cylinder_travel``, ``foot_off_time`` | 1.5, 0.05 | termination: cylinder travel (m), foot off the cylinder (s) |
    | ``healthy_reward``, ``upright_weight``, ``feet_weight``, ``rest_weight``, ``effort_weight`` | 1, 1, 0.5, 0.1, 1e-3 | reward weights |
    | ``max_episode_steps`` | 10000 | gymnasium time limit (20 s) |

    ## Version history
    - v0: initial release. Pre-release change, kept as v0 (nothing was published): reset seats the robot
      with flat feet with a 0.1 s hold phase (``settle_time``), so their episodes start with loaded
      feet; before, the first observation's F/T read 0 N and the soles seated in the first steps.
      The spherical joints (waist, shoulders, hips, ankles) stop at their URDF ranges; before, only the
      knees and elbows did, and a falling robot's ankle could turn a radian past its range.
    """

    env_id = "geta/CylinderBalance-v0"

    def __init__(self, render_mode: str | None = None, **kwargs: Any):
        super().__init__(render_mode=render_mode, **kwargs)
