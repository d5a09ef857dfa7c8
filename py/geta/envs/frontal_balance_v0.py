"""``geta/FrontalBalance-v0``."""

from __future__ import annotations

from typing import Any

from geta.envs.base import GetaEnv


class FrontalBalanceEnv(GetaEnv):
    r"""The frontal-plane cart-pendulum of Zheng's chapter 2 (spec §3).

    A base of mass ``m_b`` at the COP position y moves sideways under a force f_y; a pendulum of mass
    ``m_p``, inertia ``I_p`` and length ``l0`` (the body above the feet) stands on it at angle θ from
    vertical. The COP cannot leave the support between the feet (|y| ≤ ``max_cop``). The mass is pushed
    sideways. Nonlinear equations of spec §3, integrated by RK4.

    ## Action space
    ``Box(-1, 1, (1,), float32)``: the base force f_y = ``action[0] * max_force`` N (default 300).
    Clipped to [-1, 1]; NaN or infinite actions raise ``ValueError``.

    ## Observation space
    ``Box(-inf, inf, (n,), float32)``, Gaussian noise of std ``obs_noise`` on every entry.

    | observe | entries |
    |---|---|
    | ``"state"`` (default) | y, θ, ẏ, θ̇ (4) |
    | ``"measured"`` | y_COP, y_COM (2): what the foot sensors and kinematics give (spec §3's U maps them to y, θ) |

    ## Rewards
    reward = alive + upright + rest + effort, each in ``info``: ``reward_alive`` = ``healthy_reward`` (1),
    ``reward_upright`` = −``upright_weight`` (1) · θ², ``reward_rest`` = −``rest_weight`` (0.1) · ẏ²,
    ``reward_effort`` = −``effort_weight`` (1e-3) · action².

    ## Episode end
    Terminated when |θ| > ``fall_angle`` (0.5 rad) or |y| > ``max_cop`` (0.15 m). Truncated after
    ``max_episode_steps`` (5000 = 10 s) or on divergence (``info["diverged"]``).

    ## Info
    The reward terms, ``cop`` (y, m), ``com`` (m), ``push_force`` (N), ``time`` (s), ``diverged``.

    ## Arguments
    | kwarg | default | meaning |
    |---|---|---|
    | ``m_b``, ``m_p``, ``I_p``, ``l0``, ``g`` | 4, 61, 12, 0.8, 9.81 | model parameters (SI) |
    | ``dt``, ``substeps`` | 0.002, 1 | control step (s), RK4 substeps |
    | ``max_force`` | 300 | action scaling (N) |
    | ``push_force``, ``push_duration``, ``push_time``, ``push_time_low``, ``push_time_high`` | 20, 0.1, ``"random"``, 0.5, 2 | lateral push on the mass |
    | ``obs_noise``, ``observe``, ``reset_noise_scale`` | 0, ``"state"``, 0.005 | observation and reset |
    | ``fall_angle``, ``max_cop`` | 0.5, 0.15 | termination bounds |
    | ``healthy_reward``, ``upright_weight``, ``rest_weight``, ``effort_weight`` | 1, 1, 0.1, 1e-3 | reward weights |

    ## Version history
    - v0: initial release.
    """

    env_id = "geta/FrontalBalance-v0"

    def __init__(self, render_mode: str | None = None, **kwargs: Any):
        super().__init__(render_mode=render_mode, **kwargs)
