"""``geta/CyclicGait-v0``."""

from __future__ import annotations

from typing import Any

from geta.envs.base import GetaEnv

_SIM_FIELDS = ("m0", "I0", "m1", "I1", "m2", "I2", "radius", "l0", "g")


class CyclicGaitEnv(GetaEnv):
    r"""The flat-foot simplified model walking on a rolling cylinder without double support (Zheng, §3.4).

    Each gait step of ``period`` s is single support: the flat-foot model (spec §1) under the LQR loop of the
    *nominal* chapter-3 model (analog feedback u = −Kx, as in the flow (3.7)). At the end of the step the swing
    foot lands under the hip (the pseudoinverse IK (3.37), nearest the step's initial configuration) and the
    collision model (3.19)-(3.29) maps the state to the new support leg: the support foot sticks if its impulse
    stays in its friction cone, otherwise it releases (separates) or slides with its impulse on the cone's edge. Each episode starts in the optimal cyclic gait (3.35) for
    ``period`` and ``speed``, planned in Rust when the env is built (a request no gait reaches raises
    ``ValueError``; 0.4 rad/s needs a shorter ``period``, e.g. 0.2, see evals/reports/cyclic_gait.md). The plant may differ from the controller's model (``sim_params``), and the ankle torque gets
    Gaussian noise of std ``torque_noise`` every control step.

    ## Action space
    ``Box(-1, 1, (5,), float32)``, clipped to [-1, 1]:

    | index | meaning | physical value |
    |---|---|---|
    | 0 | residual ankle torque added to the LQR feedback | ``action[0] * max_residual_torque`` N·m (default 50) |
    | 1 | residual leg force added to the LQR feedback | ``action[1] * max_residual_force`` N (default 100) |
    | 2-4 | swing-leg pre-impact velocity [α̇, θ̇2, l̇], offset from the plan's | ``action[2:5] * max_swing_rate`` (default 1000 rad/s, m/s) |

    Entries 2-4 are read only on the step that begins with a landing (observation phase = 1). The swing scale is
    large because the planned gait lands with the swing foot spinning at about 1.3e3 rad/s (its inertia is small)
    and the baseline's maintenance corrects it by up to about 370 rad/s under the chapter's model errors.

    ## Observation space
    ``Box(-inf, inf, (17,), float32)``: the support leg's state x = [θ0, θ1, θ2, l, θ̇0, θ̇1, θ̇2, l̇] in the current
    step's frame, the same state at the start of the step (x_s0, 8 entries), and the phase (fraction of the step
    elapsed; 1 means the swing foot lands at the next step).

    ## Rewards
    reward = alive + speed + effort, each in ``info``:

    | term | value |
    |---|---|
    | ``reward_alive`` | ``healthy_reward`` (1.0) |
    | ``reward_speed`` | −``speed_weight`` (1.0) · ((v̄ − ``speed``)/max(\|``speed``\|, 0.1))², v̄ = mean rolling speed over the last period |
    | ``reward_effort`` | −``effort_weight`` (1e-3) · ‖action‖² |

    ## Episode end
    Terminated when the contact point leaves the sole (θ1 ∉ [−``heel_length``/r0, ``toe_length``/r0]), the
    contact unloads, the body tilts beyond ``fall_angle``, or (with ``terminate_on_slip``) a landing's impulses
    leave the friction cones. Truncated after ``max_episode_steps`` (25000 = 100 gait steps at the defaults) or
    when the simulation diverges (``info["diverged"]``).

    ## Info
    The reward terms, ``cycles`` (completed steps), ``mean_speed`` (mean rolling speed over the completed steps,
    rad/s), ``cylinder_speed``, ``cylinder_angle`` (absolute roll since reset), ``phase``, ``cop`` (m along the
    sole from the ankle), ``normal_force`` (N), ``impact_margin`` (smallest friction/separation margin of the
    last landing; negative means the foot slipped), ``plan_cost`` (E of the planned gait), ``time``, ``diverged``.

    ## Arguments
    | kwarg | default | meaning |
    |---|---|---|
    | ``period``, ``speed`` | 0.5, 0.2 | step period T (s) and desired mean rolling speed θ̇0^d (rad/s) |
    | ``sim_params`` | ``None`` | dict overriding the *simulated* model: m0, I0, m1, I1, m2, I2, radius, l0, g (the controller keeps the chapter-3 values) |
    | ``torque_noise`` | 0 | ankle-torque noise σ (N·m) |
    | ``dynamics`` | ``"nonlinear"`` | plant: ``"nonlinear"`` flat-foot model, or ``"linear"`` (its linearization, the model the gait is planned on) |
    | ``mu``, ``hip_mass`` | 1.0, ``"split"`` | friction coefficient; lump mass per leg in the collision model (``"split"``: m2/2 each, ``"printed"``: m2 each) |
    | ``dt``, ``substeps`` | 0.002, 2 | control step (s, ``period`` must be a multiple) and RK4 substeps |
    | ``max_residual_torque``, ``max_residual_force``, ``max_swing_rate`` | 50, 100, 1000 | action scaling |
    | ``approximate_gait`` | False | if no exact cyclic gait exists, start from the least-cost state (its cost in ``info["plan_cost"]``) instead of raising |
    | ``terminate_on_slip`` | True | end the episode when a landing slips |
    | ``heel_length``, ``toe_length`` | 0.055, 0.197 | sole: ankle to heel and to toe (m) |
    | ``reset_noise_scale`` | 0 | uniform noise on the initial state |
    | ``fall_angle`` | 0.6 | termination tilt (rad) |
    | ``healthy_reward``, ``speed_weight``, ``effort_weight`` | 1, 1, 1e-3 | reward weights |

    ## Version history
    - v0: initial release.
    """

    env_id = "geta/CyclicGait-v0"

    def __init__(
        self, render_mode: str | None = None, sim_params: dict[str, float] | None = None, **kwargs: Any
    ):
        super().__init__(render_mode=render_mode, **self.native_kwargs({"sim_params": sim_params, **kwargs}))

    @staticmethod
    def native_kwargs(kwargs: dict[str, Any]) -> dict[str, Any]:
        """The Rust env's kwargs: ``sim_params={"m2": 70}`` becomes ``sim_m2=70``."""
        flat = dict(kwargs)
        sim_params = flat.pop("sim_params", None)
        if sim_params is not None:
            if not isinstance(sim_params, dict):
                raise TypeError(f"sim_params must be a dict, got {type(sim_params).__name__}")
            unknown = sorted(set(sim_params) - set(_SIM_FIELDS))
            if unknown:
                raise ValueError(f"sim_params has unknown keys {unknown}; known: {', '.join(_SIM_FIELDS)}")
            flat.update({f"sim_{k}": v for k, v in sim_params.items()})
        return flat
