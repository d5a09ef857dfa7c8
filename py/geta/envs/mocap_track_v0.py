"""``geta/MocapTrack-v0``."""

from __future__ import annotations

from typing import Any

from geta.envs.base import GetaEnv


class MocapTrackEnv(GetaEnv):
    r"""The full-body humanoid of ``CylinderBalance-v0`` on flat ground, tracking a motion-capture clip.

    The robot, its actuation (joint torques applied as torque pairs, clipped to the URDF effort limits, or
    PD servos), its sensors and the physics (rapier, 2 ms steps, the substeps and contact softness of each
    control mode) are those of
    ``geta/CylinderBalance-v0``; the cylinder is gone and the robot stands on a half-space floor. The clip
    (``clip``: a shipped name, or a BVH, ASF/AMC or DeepMimic file) is retargeted once, at construction, onto
    the robot (``geta.mocap``; Rust ``env_core::mocap::retarget``): robot links are oriented by landmark
    triangles of the mocap skeleton, their joint angles are the Euler angles in the robot's own axis order,
    the root is scaled by leg length, the clip's floor is estimated and its planted feet held level on
    z = 0. The result is a reference ``q_ref(t)``, ``v_ref(t)`` (finite differences) with per-foot contact
    states. A reset puts the robot exactly in the reference state at the start time (``start="random"``:
    reference state initialization, uniform over the clip minus its last 0.1 s); the reference time then
    advances with the simulation.

    ## Action space
    ``Box(-1, 1, (25,), float32)`` in the robot's joint order, as in ``CylinderBalance-v0``:

    | ``control`` | action j means |
    |---|---|
    | ``"torque"`` (default) | τ_j = a_j · effort_j (URDF effort limit) |
    | ``"position"`` | target q_j = mid_j + a_j · half_j of the joint's range, PD servos kp_j = 5 · effort_j, kd_j = kp_j / 20 |

    ## Observation space
    ``Box(-inf, inf, (d,), float32)``, ``d = R + 1 + future_frames · 32`` (126 by default):

    | index | meaning |
    |---|---|
    | 0-60 (``observe="state"``, R = 61) | the true state ``q[2:]`` (base height, base quaternion x y z w, 25 joint angles) and ``v`` (base linear and angular velocity in the base frame, 25 joint rates), the model layout of ``geta.model`` |
    | 0-71 (``observe="sensors"``, R = 72) | instead, the 72 sensor readings of ``CylinderBalance-v0`` (IMU, encoders, ankle F/T) |
    | R | phase: reference time / clip duration, in [0, 1] |
    | R+1 ... | ``future_frames`` reference configurations at ``future_dt``, 2 ``future_dt``, ... ahead (32 values each: base x, y relative to the robot's, then z, quaternion and joint angles of ``q_ref``) |

    ## Rewards
    reward = pose + velocity + end_effector + root + com, each in ``info`` (weighted; 1 for perfect tracking):

    | term | value |
    |---|---|
    | ``reward_pose`` | ``pose_weight`` (0.5) · exp(−2 Σ_j (q_j − q̂_j)²) over the joint angles |
    | ``reward_velocity`` | ``velocity_weight`` (0.1) · exp(−0.1 Σ_j (q̇_j − q̂̇_j)²) |
    | ``reward_end_effector`` | ``end_effector_weight`` (0.15) · exp(−40 Σ_e ‖p_e − p̂_e‖²), hands and feet (link origins, world) |
    | ``reward_root`` | ``root_weight`` (0.15) · exp(−20 (‖p_root − p̂_root‖² + 0.1 θ²)), θ = angle between the base orientations |
    | ``reward_com`` | ``com_weight`` (0.1) · exp(−10 ‖c − ĉ‖²), whole-body centre of mass |

    ## Episode end
    Terminated on a fall (``end_on_fall``: a robot body other than the feet presses on the floor) or when the
    mean position error of the root and the four end effectors exceeds ``max_pose_error``. Truncated at the
    end of the clip (``info["reference_time"]`` reaches the clip duration) or when the simulation diverges
    (``info["diverged"]``).

    ## Info
    The reward terms, ``phase``, ``time`` (s since reset), ``reference_time`` (s in the clip), ``joint_error``
    (RMS joint-angle error, rad), ``root_error`` (m), ``pose_error`` (the termination's mean position error,
    m), ``fallen``, ``left_contact`` / ``right_contact`` (foot presses on the floor),
    ``reference_left_contact`` / ``reference_right_contact`` (the reference foot is planted),
    ``limit_violation`` (rad by which the joint angles are outside their URDF ranges, summed: every joint
    stops at its range, softly, so a joint driven into a stop overshoots by a few mrad) and ``diverged``.

    ## Arguments
    | kwarg | default | meaning |
    |---|---|---|
    | ``clip`` | ``"cmu_02_05"`` | a shipped clip (``geta.mocap.clips()``) or a path to a ``.bvh``, ``.amc`` (its ``.asf`` beside it) or DeepMimic ``.txt``/``.json`` file |
    | ``robot`` | ``"geta"`` | ``"geta"`` (flat feet), ``"geta_feet"`` or a URDF path with the humanoid's link names |
    | ``start`` | ``"random"`` | ``"random"`` (reference state initialization) or ``"beginning"`` |
    | ``end_on_fall`` | True | terminate when a body other than the feet touches the floor |
    | ``control`` | ``"torque"`` | ``"torque"`` or ``"position"`` |
    | ``observe`` | ``"state"`` | ``"state"`` or ``"sensors"`` |
    | ``frame_skip`` | 1 | 2 ms physics steps per env step |
    | ``substeps`` | 6 (torque), 1 (position) | rapier solver substeps per physics step, an integer >= 1 |
    | ``contact_frequency`` | 150 (torque), 60 (position) | natural frequency (Hz, > 0) of the robot's contacts with the floor |
    | ``contact_damping_ratio`` | 10 | damping ratio (> 0) of those contacts |
    | ``friction`` | 1.0 | Coulomb friction of the robot's colliders (the floor's is 1) |
    | ``sensor_noise`` | 0 | scale of the sensor noise of ``CylinderBalance-v0`` |
    | ``future_frames``, ``future_dt`` | 2, 1/30 | reference frames in the observation and their spacing (s) |
    | ``max_pose_error`` | 0.5 | termination threshold (m) |
    | ``pose_weight``, ``velocity_weight``, ``end_effector_weight``, ``root_weight``, ``com_weight`` | 0.5, 0.1, 0.15, 0.15, 0.1 | reward weights |
    | ``render_ghost`` | True | draw the reference pose as a translucent ghost over the robot |
    | ``balance_reference`` | True | move the reference's pelvis so the centre of pressure its motion demands stays 2 cm inside its soles' support (the balance filter); False tracks the kinematic retarget |

    A malformed clip file raises ``ValueError`` naming the file, line and problem; a clip lacking joints the
    robot's joint map needs raises ``ValueError`` listing them.

    ## Version history
    - v0: initial release. Within v0, before any release: the balance filter of the reference
      (``balance_reference``), and under torque control the cylinder env's stiff contacts (6 substeps,
      150 Hz; a foot carrying the robot had sunk 24 mm into rapier's default floor), and
      ``info["limit_violation"]``, and stops on the spherical joints' Euler angles (only the knees and
      elbows had stops; the tracker had turned cmu_05_12's left ankle yaw to 2.1 rad against its ±0.4).
    """

    env_id = "geta/MocapTrack-v0"

    def __init__(self, render_mode: str | None = None, **kwargs: Any):
        super().__init__(render_mode=render_mode, **kwargs)
