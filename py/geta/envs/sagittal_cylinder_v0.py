"""``geta/SagittalCylinder-v0``."""

from __future__ import annotations

from typing import Any

from geta.envs.base import GetaEnv


class SagittalCylinderEnv(GetaEnv):
    r"""The sagittal simplified model of Zheng's chapter 2 balancing on a rolling cylinder.

    A cylinder (radius ``radius``, mass ``m0``, inertia ``I0``) rolls without slip on the floor. A foot
    (``m1``, ``I1``) stands on it: with ``feet="flat"`` its flat sole rolls on the cylinder (spec §1); with
    ``feet="geta"`` two teeth hold it rigidly to the cylinder (spec §2). An ankle joint carries a telescopic
    link of nominal length ``l0`` ending in a lump mass (``m2``, ``I2``): the robot's body. The mass is pushed
    horizontally; the policy must keep the body upright, the contact on the sole, and bring the cylinder to
    rest. Angles are positive clockwise (x forward, z up), as in the spec. The dynamics are the full nonlinear
    Kane equations, integrated by RK4 (``substeps`` per control step ``dt``; one 2 ms substep resolves the
    79.9 rad/s foot-rocking mode with ω·h = 0.16).

    ## Action space
    ``Box(-1, 1, (2,), float32)``. Actions are clipped to [-1, 1] and scaled:

    | index | meaning | physical value |
    |---|---|---|
    | 0 | ankle torque τ on the link | ``action[0] * max_torque`` N·m (default 400) |
    | 1 | leg force deviation f | ``action[1] * max_force`` N (default 600), added to the gravity compensation m2·g |

    NaN or infinite actions raise ``ValueError``.

    ## Observation space
    ``Box(-inf, inf, (n,), float32)``, with Gaussian noise of std ``obs_noise`` on every entry.

    | observe | feet | entries |
    |---|---|---|
    | ``"state"`` (default) | flat | θ0, θ1, θ2, l, θ̇0, θ̇1, θ̇2, l̇ (8) |
    | ``"state"`` | geta | θ0, θ2, l, θ̇0, θ̇2, l̇ (6) |
    | ``"measured"`` | flat | θ0, θ1, θ2, l (4): the configuration the sensors measure (spec §2.5.3) |
    | ``"measured"`` | geta | θ0, θ2, l (3) |

    θ0: cylinder roll (rad); θ1: sole roll on the cylinder (flat feet only); θ2: ankle angle; l: link
    extension from ``l0`` (m).

    ## Rewards
    reward = alive + upright + rest + effort, each in ``info``:

    | term | value |
    |---|---|
    | ``reward_alive`` | ``healthy_reward`` (1.0) |
    | ``reward_upright`` | −``upright_weight`` (1.0) · ψ², ψ = link angle from vertical |
    | ``reward_rest`` | −``rest_weight`` (0.1) · θ̇0² |
    | ``reward_effort`` | −``effort_weight`` (1e-3) · ‖action‖² |

    ## Episode end
    Terminated when the model leaves its region of validity:

    - flat feet: the contact point (r0·θ1 ahead of the ankle) leaves the sole, i.e. θ1 ∉
      [−``heel_length``/r0, ``toe_length``/r0] (spec §7.3); geta feet: the COP leaves the span between the teeth
      (|s| > ``tooth_half_spacing``);
    - the contact unloads (normal force ≤ 0);
    - the body falls: |ψ| > ``fall_angle``, or the leg travels |l| > ``max_leg_travel``.

    Truncated after ``max_episode_steps`` (5000 = 10 s), or when the simulation diverges (then
    ``info["diverged"]`` is True and the last finite state is kept; call ``reset()``).

    ## Info
    The reward terms, ``cop`` (m, contact point / COP along the sole from the ankle), ``normal_force`` (N),
    ``push_force`` (N, acting now), ``cylinder_speed`` (θ̇0, rad/s), ``time`` (s) and ``diverged``.

    ## Arguments
    | kwarg | default | meaning |
    |---|---|---|
    | ``feet`` | ``"flat"`` | ``"flat"`` or ``"geta"`` |
    | ``m0``, ``I0`` | 157, 20 | cylinder mass (kg), inertia (kg m²) (chapter-3 values) |
    | ``m1``, ``I1`` | 4, 0.05 | foot |
    | ``m2``, ``I2`` | 61, 12 | lump mass (the body) |
    | ``radius`` | 0.5 | cylinder radius r0 (m) |
    | ``l0`` | 0.8 | nominal link length (m) |
    | ``g`` | 9.81 | gravity (m/s²) |
    | ``heel_length``, ``toe_length`` | 0.055, 0.197 | flat sole: ankle to heel and to toe (m) |
    | ``tooth_half_spacing``, ``ankle_height`` | 0.1, 0.1 | geta: teeth at ±a_t; ankle h_t above the tooth plane (m) |
    | ``dt``, ``substeps`` | 0.002, 1 | control step (s); RK4 substeps per step |
    | ``max_torque``, ``max_force`` | 400, 600 | action scaling (N·m, N) |
    | ``push_force``, ``push_duration`` | 20, 0.1 | horizontal push on the mass (N, s) |
    | ``push_time`` | ``"random"`` | start (s), or ``"random"``: uniform in [``push_time_low``, ``push_time_high``) = [0.5, 2) |
    | ``obs_noise`` | 0 | observation noise std |
    | ``observe`` | ``"state"`` | ``"state"`` or ``"measured"`` |
    | ``reset_noise_scale`` | 0.005 | uniform noise on the initial q and q̇ |
    | ``fall_angle``, ``max_leg_travel`` | 0.5, 0.2 | termination bounds (rad, m) |
    | ``healthy_reward``, ``upright_weight``, ``rest_weight``, ``effort_weight`` | 1, 1, 0.1, 1e-3 | reward weights |
    | ``max_episode_steps`` | 5000 | gymnasium time limit |

    ## Version history
    - v0: initial release.
    """

    env_id = "geta/SagittalCylinder-v0"

    def __init__(self, render_mode: str | None = None, **kwargs: Any):
        super().__init__(render_mode=render_mode, **kwargs)
