"""Cyclic gait on the rolling cylinder (Zheng Ch. 3, §3.4): optimizer statistics, the distribution of optimal
initial states (Figs. 3.7-3.8), and walking cycles of geta/CyclicGait-v0 under the baseline policy (Figs.
3.10-3.12). Writes evals/reports/cyclic_gait.md and its PNG plots.

    .venv/bin/python evals/eval_cyclic_gait.py [--starts 100]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import geta  # noqa: F401
from geta.baselines import CyclicGait, CyclicGaitPolicy

REPORT = Path(__file__).parent / "reports"

FINDINGS = """
## Findings and choices

- **Friction cones and the sticking support foot.** With the spec's fixed cones (F·n ≥ 0 at both feet and the
  floor) and the print's (3.23b) (the support foot stays stuck through the impact), the optimizer finds only
  zero-impulse landings: with the spec's gain (Q = I8, R = I2) every start stalls at E ≈ 2e-5 with all
  impulses zero. Dropping the cones, the same optimizer reaches E ≈ 1e-20 from every start, but every such
  gait needs the floor to pull the cylinder down (F0_y < 0) and the landing foot to be pulled: not physical.
  We therefore model the support foot *releasing* (F2 = 0 and a separating foot instead of (3.23b)), chosen as
  a complementarity (stick if its impulse is in its cone, else release if it separates).
- **The gain matters.** With the repo's flat-foot balance weights (Q = I8 with 1e4 on l, R = 1e-2·I2, a stiff
  leg) physical cyclic gaits exist and most random starts reach E < 1e-8; with Q = I8, R = I2 (a 1 N/m leg)
  none do. Ch. 3 uses the unpublished Ch. 2 gain (spec §9).
- **Why maintenance failed before: the swing action saturated.** The plan (the least-energy exact gait) lands
  with the swing leg's pre-impact velocity w* = (α̇_c⁻, θ̇_c2⁻, l̇_c⁻) ≈ (1.19e3, -1.19e3, 199): the swing
  foot spins while its ankle counter-rotates and the leg itself barely moves. The foot's inertia is small (I1
  = 0.05 kg m², m1 = 4 kg), so the impulse QP (3.31) leaves that direction of w nearly free. The corrections
  of (3.43) to that swing reach about 370 rad/s over 100 cycles under the model error. At the old action scale
  of ±2 rad/s (`max_swing_rate`) every landing saturated, and the earlier test with `max_swing_rate=50` was
  still saturated. With `max_swing_rate` = 1000 rad/s (the new default), (3.43) as printed, with k_p = k_s =
  0.2, keeps 100 cycles on both plants (table above, compared with the old scale). The "wrong way" steering
  reported before was this saturation.
- **The ideas the issue lists, measured.** (i) A margin on the swing. The gentlest exact gait of the plan's
  problem lands at w = (-0.37, 0.24, -0.09) (θ0 = -0.33, θ1 = -0.099 on the heel margin, E = 1.4e-21). Under
  m2 = 70, σ = 0.2 it keeps 100 cycles on the linear plant (0.182 rad/s with (3.38) as printed). On the
  nonlinear plant its first step runs off the toe (COP 0.204 m at 44 ms), so we kept the least-energy plan.
  (ii) The step-to-step map linearized by finite differences, and (iii) re-planning from the measured
  state, were not needed once the swing was unsaturated. Their cheapest part, correcting the next step by
  the measured roll of the step just walked, is the roll feedback below.
- **Deviation: roll feedback on the speed row (3.38)** (`CyclicGaitPolicy(roll_feedback=True)`, the default).
  (3.38) asks the nominal model to roll θ̇0^d T over the next step. Under the model error, each step's plant
  roll misses its planned roll by nearly the same amount, so the mean speed is biased: -3.2 % at 0.2 rad/s
  (m2 = 70) and -3.4 % at 0.4 rad/s (m2 = 80), both on the nonlinear plant (rows "as printed" above). With
  the feedback the policy plans the next step to roll θ̇0^d T - e. Here e is the last step's measured roll
  minus the roll it was planned to make, or minus the nominal flow's prediction for an episode's first
  step. e is capped at half a step's roll against wind-up. The errors become a few 0.01 %.
  `roll_feedback=False` is (3.38) as printed; it also keeps both speeds within 5 %.
- **Sliding support contact.** The collision model also lets the support foot stay on the cylinder and slide,
  with its impulse on the edge of the friction cone: the third mode of the contact's complementarity. We
  added it while the swing was still saturated (the landings had then ended as slips). It stays in the
  model as the physical mode whenever neither sticking nor release is consistent.
- **Other changes for the model-error runs.** The env counts a landing as a slip only beyond -1e-6 N s or m/s
  (was -1e-9). The optimal landing releases the support foot at zero separation speed, so a landing on the
  perturbed plant falls 1e-9 to 2e-9 m/s short of that value, and the old tolerance ended such walks as slips.
  The plan's sole margin is now 10 % of the heel and toe lengths (was 25 %). At 25 %, the least-energy gait at
  0.4 rad/s with T = 0.2 s is a different gait (θ0 = -0.05, w ≈ (-27, 28, 16)), and the walk ends at its first
  landing.
- **0.4 rad/s (Fig. 3.12): a different period.** At T = 0.5 s no exact gait exists within the printed bounds.
  The best E from 12 starts is 4e-4 with the plan's margins, and 8.7e-5 with the full sole and μ = 1.
  Widening the rate bounds to ±π does give exact gaits with the full sole (E = 5e-23). But they put the
  contact on the heel edge (θ1 = -l_h/r0) and rock the foot at θ̇1 = -3.14 rad/s, on the widened bound. With a
  10 % sole margin the best E is 7.8e-5.
  Continuing the 0.2 rad/s gait in speed shows why. The family's swing rate grows without bound (1.3e3 rad/s
  at 0.200, 1.7e3 at 0.205, 6.6e3 at 0.215 rad/s), and the family ends near 0.22 rad/s at T = 0.5 s, or near
  0.26 rad/s if the step keeps its 0.1 rad roll (T = 0.1/θ̇0^d). The dissertation states T = 0.5 s only for
  the optimization setup (§3.4.5.1) and gives no period for Fig. 3.12.
  At T = 0.2 s (0.08 rad per step) the same family exists: E = 1.8e-19, θ0 = -0.145, w ≈ (1.1e3, -1.1e3, 183).
  Under m2 = 80, I2 = 20, σ = 0.5, maintenance keeps it for 100 cycles on both plants, within 5 % of 0.4 rad/s
  (rows above). The request the env refuses is therefore 0.4 rad/s at T = 0.5 s:
  `gym.make("geta/CyclicGait-v0", speed=0.4)` raises ValueError. With `approximate_gait=True` it plans the
  least-cost state instead, flagged by `info["plan_cost"]`. `period=0.2` gives the gait.
  At T = 0.25 s the gaits are of the other family (θ0 ≈ -0.31, θ2 ≈ 0.53). Maintenance keeps one for
  100 cycles on the linear plant, but on the nonlinear plant the contact unloads just after the first
  landing (rows above).
- **Which plant.** The dissertation integrates the single-support flow (3.7) of the LQR loop: the linear
  plant. Our default plant is the nonlinear flat-foot model. The results above hold on both, except the
  T = 0.25 s gait.
- Cone constraints in the impulse QP carry slacks penalized by ρ = 1e4, so E is defined from any start; E <
  1e-8 bounds the cone violation by 1.4e-6 N s.
"""
NAMES = ["θ0", "θ1", "θ2", "l"]


def optimizer_stats(starts: int):
    rows = {}
    results = {}
    for method, n in (("sqp", starts), ("penalty", max(10, starts // 4))):
        t0 = time.perf_counter()
        res = CyclicGait.optimize(period=0.5, speed=0.2, n_starts=n, seed=0, method=method)
        wall = time.perf_counter() - t0
        ok = res.success
        rows[method] = (
            n,
            int(ok.sum()),
            wall / n,
            float(np.median(res.seconds)) if len(res) else float("nan"),
        )
        results[method] = res
    return rows, results


def run_env(kwargs: dict, cycles: int, seed: int = 0, policy_kwargs: dict | None = None):
    """Walks ``cycles`` gait steps under the baseline policy; returns each completed step's states, the last
    info, how the episode ended ("time limit", "terminated" or None) and the policy's fallbacks."""
    per_step = int(round(kwargs.get("period", 0.5) / 0.002))
    # One control step past `cycles` periods: the last landing happens at the start of that step.
    env = gym.make("geta/CyclicGait-v0", max_episode_steps=cycles * per_step + 1, **kwargs)
    policy = CyclicGaitPolicy(env, **(policy_kwargs or {}))
    obs, info = env.reset(seed=seed)
    traj = [obs.copy()]
    starts, ends = [0], []
    ended = None
    done = 0
    while info["cycles"] < cycles:
        action, _ = policy.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        if info["cycles"] > done:  # the swing foot landed at the start of this step
            done = int(info["cycles"])
            ends.append(len(traj) - 1)
            starts.append(len(traj))
        traj.append(obs.copy())
        if terminated or truncated:
            ended = "terminated" if terminated else ("diverged" if info["diverged"] else "time limit")
            break
    steps = [np.array(traj[a : b + 1]) for a, b in zip(starts, ends, strict=False)]
    return steps, info, ended, policy.fallbacks


def plot_states(plt, res, path):
    ok = res.success
    x = res.states
    fig, axes = plt.subplots(1, 3, figsize=(10, 3.2), dpi=80)
    phi = x[:, 0] + x[:, 1]
    axes[0].scatter(phi[ok], x[ok, 2], s=10, c="tab:blue", label="E < 1e-8")
    axes[0].scatter(phi[~ok], x[~ok, 2], s=10, c="tab:red", label="E ≥ 1e-8")
    axes[0].set_xlabel("θ0 + θ1 (rad)")
    axes[0].set_ylabel("θ2 (rad)")
    axes[0].legend(fontsize=7)
    axes[0].set_title("optimal initial states (Fig. 3.7)", fontsize=9)
    axes[1].hist(phi[ok], bins=15, color="tab:blue")
    axes[1].set_xlabel("θ0 + θ1 (rad)")
    axes[1].set_title("spread of θ0 + θ1", fontsize=9)
    sc = axes[2].scatter(phi[ok], res.energy[ok], s=10, c=res.energy[ok], cmap="RdYlGn_r")
    axes[2].set_xlabel("θ0 + θ1 (rad)")
    axes[2].set_ylabel("∫τ² dt (N² m² s)")
    axes[2].set_title("energy vs initial state (Fig. 3.8)", fontsize=9)
    fig.colorbar(sc, ax=axes[2])
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plot_cycles(plt, steps, title, path):
    fig, axes = plt.subplots(1, 4, figsize=(12, 3), dpi=70)
    n = len(steps)
    # As Figs. 3.10-3.12: the first step red, the last two green and blue, the others grey.
    for k, s in enumerate(steps):
        color = {0: "tab:red", n - 2: "tab:green", n - 1: "tab:blue"}.get(k, "0.75")
        for i, ax in enumerate(axes):
            ax.plot(s[:, i], s[:, 4 + i], color=color, lw=0.8 if k in (0, n - 2, n - 1) else 0.4)
            ax.plot(s[0, i], s[0, 4 + i], "o", color=color, ms=2)
            ax.plot(s[-1, i], s[-1, 4 + i], "s", color=color, ms=2)
    for i, ax in enumerate(axes):
        ax.set_xlabel(NAMES[i])
        ax.set_ylabel(f"d{NAMES[i]}/dt")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--starts", type=int, default=100)
    ap.add_argument("--cycles", type=int, default=100)
    ap.add_argument("--seeds", type=int, default=5)
    args = ap.parse_args()
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        plt = None

    stats, results = optimizer_stats(args.starts)
    res = results["sqp"]
    ok = res.success
    phi = res.states[ok, 0] + res.states[ok, 1]

    slow = {"sim_params": {"m2": 70.0, "I2": 15.0}, "torque_noise": 0.2}
    fast = {"period": 0.2, "speed": 0.4, "sim_params": {"m2": 80.0, "I2": 20.0}, "torque_noise": 0.5}
    printed = {"roll_feedback": False}
    # name: (env kwargs, policy kwargs, plot file and title); k_p = k_s = 0.2 throughout.
    runs = {
        "0.2 rad/s, nominal, linear plant (planning model)": (
            {"dynamics": "linear"},
            {},
            ("cycles_nominal_linear.png", "100 cycles from an optimal state (Fig. 3.10), linear plant"),
        ),
        "0.2 rad/s, nominal, nonlinear plant": ({}, {}, None),
        "0.2 rad/s, m2=70, I2=15, σ=0.2, linear plant": ({**slow, "dynamics": "linear"}, {}, None),
        "0.2 rad/s, m2=70, I2=15, σ=0.2, nonlinear plant": (
            slow,
            {},
            ("cycles_disturbed_nonlinear.png", "m2=70, I2=15, σ=0.2 (Fig. 3.11), nonlinear plant"),
        ),
        "0.2 rad/s, m2=70, I2=15, σ=0.2, nonlinear, (3.38) as printed (no roll feedback)": (
            slow,
            printed,
            None,
        ),
        "0.2 rad/s, m2=70, I2=15, σ=0.2, nonlinear, swing action scale ±2 rad/s (the old default)": (
            {**slow, "max_swing_rate": 2.0},
            {},
            None,
        ),
        "0.4 rad/s, T=0.2, m2=80, I2=20, σ=0.5, nonlinear plant": (
            fast,
            {},
            (
                "cycles_fast_nonlinear.png",
                "0.4 rad/s, T=0.2, m2=80, I2=20, σ=0.5 (Fig. 3.12), nonlinear plant",
            ),
        ),
        "0.4 rad/s, T=0.2, m2=80, I2=20, σ=0.5, linear plant": ({**fast, "dynamics": "linear"}, {}, None),
        "0.4 rad/s, T=0.2, m2=80, I2=20, σ=0.5, nonlinear, (3.38) as printed (no roll feedback)": (
            fast,
            printed,
            None,
        ),
        "0.4 rad/s, T=0.25, m2=80, I2=20, σ=0.5, linear plant": (
            {**fast, "period": 0.25, "dynamics": "linear"},
            {},
            None,
        ),
        "0.4 rad/s, T=0.25, m2=80, I2=20, σ=0.5, nonlinear plant": ({**fast, "period": 0.25}, {}, None),
    }
    walk_rows = []
    for name, (kwargs, policy_kwargs, plot) in runs.items():
        steps, info, ended, fallbacks = run_env(kwargs, args.cycles, policy_kwargs=policy_kwargs)
        # The step's roll: its last state against its initial state x_s0 (observation entries 8-15).
        rolls = [s[-1, 0] - s[0, 8] for s in steps]
        walk_rows.append((name, int(info["cycles"]), info["mean_speed"], rolls, ended, info))
        if plt is not None and steps and plot is not None:
            plot_cycles(plt, steps, plot[1], REPORT / plot[0])
    seeds = {}
    for name, kwargs, target in (
        ("0.2 rad/s, m2=70, I2=15, σ=0.2, nonlinear", slow, 0.2),
        ("0.4 rad/s, T=0.2, m2=80, I2=20, σ=0.5, nonlinear", fast, 0.4),
    ):
        out = [run_env(kwargs, args.cycles, seed=k)[1] for k in range(args.seeds)]
        done = [int(i["cycles"]) for i in out]
        err = [100 * (i["mean_speed"] - target) / target for i in out]
        seeds[name] = (done, err)
    request = None
    try:
        gym.make("geta/CyclicGait-v0", speed=0.4)
    except ValueError as e:
        request = str(e)
    if plt is not None:
        plot_states(plt, res, REPORT / "cyclic_states.png")

    lines = [
        "# Cyclic gait on the rolling cylinder (Ch. 3, §3.4)",
        "",
        "Generated by `evals/eval_cyclic_gait.py` (T = 0.5 s, θ̇0^d = 0.2 rad/s, chapter-3 parameters, LQR",
        "Q = diag(1, 1, 1, 1e4, 1, 1, 1, 1), R = 1e-2·I, sole l_h = 0.055 m, l_t = 0.197 m, μ = 1,",
        "split hip mass).",
        "",
        "## Optimizer (3.35): success rate and time per start",
        "",
        "| method | starts | E < 1e-8 | wall time per start (s) | median per start (s) |",
        "|---|---|---|---|---|",
    ]
    for m, (n, k, per, med) in stats.items():
        lines.append(f"| {m} | {n} | {k} ({100 * k / n:.0f} %) | {per:.3f} | {med:.3f} |")
    lines += [
        "",
        f"Successful states: {int(ok.sum())}; θ0 + θ1 spans [{phi.min():.3f}, {phi.max():.3f}] rad "
        f"(mean {phi.mean():.3f}); energy ∫τ² dt spans "
        f"[{res.energy[ok].min():.0f}, {res.energy[ok].max():.0f}] "
        f"N² m² s; its correlation with |θ0 + θ1| is {np.corrcoef(np.abs(phi), res.energy[ok])[0, 1]:.2f}.",
        "",
        "![states](cyclic_states.png)",
        "",
        "## Walking cycles under CyclicGaitPolicy (k_p = k_s = 0.2, roll feedback unless noted)",
        "",
        "| run | cycles done | mean speed (rad/s) | roll per cycle (min, max) | plan cost E | ended by |",
        "|---|---|---|---|---|---|",
    ]
    for name, cycles, mean, rolls, ended, info_end in walk_rows:
        rr = f"{min(rolls):.4f}, {max(rolls):.4f}" if rolls else "-"
        why = (
            f"{ended} (t {info_end['time']:.3f} s, cop {info_end['cop']:.3f} m, normal force "
            f"{info_end['normal_force']:.0f} N, last impact margin {info_end['impact_margin']:.1e})"
            if ended == "terminated"
            else (ended or f"{cycles} cycles done")
        )
        lines.append(f"| {name} | {cycles} | {mean:.4f} | {rr} | {info_end['plan_cost']:.1e} | {why} |")
    lines += ["", f"Seeds 0-{args.seeds - 1} of the torque noise (cycles done; mean-speed error in %):", ""]
    for name, (done, err) in seeds.items():
        lines.append(f"- {name}: cycles {done}; error {', '.join(f'{e:+.3f}' for e in err)}")
    lines += [
        "",
        f"0.4 rad/s at T = 0.5 s: `{request}`" if request else "0.4 rad/s at T = 0.5 s: a gait was found.",
        "",
    ]
    for _, (_, _, plot) in runs.items():
        if plot is not None and (REPORT / plot[0]).exists():
            lines.append(f"![{plot[0]}]({plot[0]})")
    lines.append(FINDINGS)
    (REPORT / "cyclic_gait.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
