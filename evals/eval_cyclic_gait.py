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

- **Friction cones and the sticking support foot.** With the spec's fixed cones (F·n ≥ 0 at both feet and
  the floor) and the print's (3.23b) (the support foot stays stuck through the impact), the optimizer finds
  only zero-impulse landings: with the spec's gain (Q = I8, R = I2) every start stalls at E ≈ 2e-5 with all
  impulses zero. Dropping the cones, the same optimizer reaches E ≈ 1e-20 from every start, but every such
  gait needs the floor to pull the cylinder down (F0_y < 0) and the landing foot to be pulled: not physical.
  We therefore model the support foot *releasing* (F2 = 0 and a separating foot instead of (3.23b)), chosen
  as a complementarity (stick if its impulse is in its cone, else release if it separates).
- **The gain matters.** With the repo's flat-foot balance weights (Q = I8 with 1e4 on l, R = 1e-2·I2, a
  stiff leg) physical cyclic gaits exist and most random starts reach E < 1e-8; with Q = I8, R = I2 (a
  1 N/m leg) none do. Ch. 3 uses the unpublished Ch. 2 gain (spec §9).
- **0.4 rad/s.** No start reaches E < 1e-8 at θ̇0^d = 0.4 rad/s within the printed bounds (best E ≈ 2e-5 to
  9e-5, on the θ1 bound ±0.15 or θ̇1 bound ±π/2); the env raises ValueError for this request (or plans the
  least-cost state with `approximate_gait=True`, flagged by `info["plan_cost"]`).
- **Maintenance under model error is not reproduced** (nor on the nominal nonlinear plant): the runs end
  within 5-6 landings (table above). Every optimal impact releases the support foot at zero separation
  speed (margin 0.000-0.001 m/s at the optimum: the constraint is active), so under model error the real
  impact has neither a consistent sticking nor a releasing mode; the collision model therefore also has a
  *sliding* support contact (zero normal relative velocity, impulse on the cone's edge), the third mode
  of the contact's complementarity. Without it the runs ended at the 3rd-4th landing as slips (sticking
  would need a pulling support impulse, F2 = (-0.35, -0.02) N s beside a 920 N s floor impulse). With it
  the landings stay consistent, but the step-to-step state drifts: the foot-rocking rates grow (post-impact
  θ̇1 = -0.19, -2.4, +5.0, -5.4 rad/s on the nominal nonlinear plant, where the maintenance keeps the
  separation by rocking the foot harder) and the contact reaches the heel. Requiring a separation speed
  of 0.02 m/s in the plan (tried) removes the low-energy family of gaits (θ0 ≈ -0.10) and leaves only
  gaits whose contact runs off the toe on the nonlinear plant in the first step. k_p = k_s ∈ {0, 0.2, 1}
  give the same runs: the maintenance swing saturates the action (±`max_swing_rate` = 2 rad/s off the
  plan); unsaturated (`max_swing_rate=50`) the runs end sooner, after 1-2 landings, so the nominal-model
  plan of (3.43) steers the nonlinear plant the wrong way. Open: maintenance on the nonlinear step map,
  or a plan with explicit robustness margins.
- Cone constraints in the impulse QP carry slacks penalized by ρ = 1e4, so E is defined from any start;
  E < 1e-8 bounds the cone violation by 1.4e-6 N s.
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


def run_env(kwargs: dict, cycles: int, seed: int = 0):
    """Walks ``cycles`` gait steps under the baseline policy; returns each completed step's states, the last
    info, how the episode ended ("time limit", "terminated" or None) and the policy's fallbacks."""
    per_step = int(round(kwargs.get("period", 0.5) / 0.002))
    # One control step past `cycles` periods: the last landing happens at the start of that step.
    env = gym.make("geta/CyclicGait-v0", max_episode_steps=cycles * per_step + 1, **kwargs)
    policy = CyclicGaitPolicy(env)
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
    for k, s in enumerate(steps):
        color = "tab:red" if k == 0 else ("tab:blue" if k == n - 1 else "0.75")
        for i, ax in enumerate(axes):
            ax.plot(s[:, i], s[:, 4 + i], color=color, lw=0.8 if k in (0, n - 1) else 0.4)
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

    runs = {
        "nominal, linearized plant (planning model)": ({"dynamics": "linear"}, "cycles_nominal_linear.png"),
        "nominal, nonlinear plant": ({}, "cycles_nominal_nonlinear.png"),
        "m2=70, I2=15, σ=0.2, linearized plant": (
            {"dynamics": "linear", "sim_params": {"m2": 70.0, "I2": 15.0}, "torque_noise": 0.2},
            "cycles_disturbed_linear.png",
        ),
        "m2=70, I2=15, σ=0.2, nonlinear plant": (
            {"sim_params": {"m2": 70.0, "I2": 15.0}, "torque_noise": 0.2},
            "cycles_disturbed_nonlinear.png",
        ),
        # No exact gait reaches 0.4 rad/s (below): the least-cost plan, flagged by info["plan_cost"].
        "θ̇0^d=0.4, m2=80, I2=20, σ=0.5, nonlinear plant, approximate plan": (
            {
                "speed": 0.4,
                "approximate_gait": True,
                "sim_params": {"m2": 80.0, "I2": 20.0},
                "torque_noise": 0.5,
            },
            None,
        ),
    }
    walk_rows = []
    for name, (kwargs, png) in runs.items():
        steps, info, ended, fallbacks = run_env(kwargs, args.cycles)
        # The step's roll: its last state against its initial state x_s0 (observation entries 8-15).
        rolls = [s[-1, 0] - s[0, 8] for s in steps]
        walk_rows.append((name, int(info["cycles"]), info["mean_speed"], rolls, ended, info))
        if plt is not None and steps and png is not None:
            plot_cycles(plt, steps, name, REPORT / png)
    fast = None
    try:
        gym.make("geta/CyclicGait-v0", speed=0.4)
    except ValueError as e:
        fast = str(e)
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
        "## Walking cycles under CyclicGaitPolicy (k_p = k_s = 0.2)",
        "",
        "| run | cycles done | mean speed (rad/s) | roll per cycle (min, max) | plan cost E | ended by |",
        "|---|---|---|---|---|---|",
    ]
    for name, cycles, mean, rolls, ended, info_end in walk_rows:
        rr = f"{min(rolls):.4f}, {max(rolls):.4f}" if rolls else "-"
        why = (
            f"{ended} (cop {info_end['cop']:.3f} m, last impact margin {info_end['impact_margin']:.2f})"
            if ended == "terminated"
            else (ended or f"{cycles} cycles done")
        )
        lines.append(f"| {name} | {cycles} | {mean:.4f} | {rr} | {info_end['plan_cost']:.1e} | {why} |")
    lines += ["", f"0.4 rad/s request: `{fast}`" if fast else "0.4 rad/s: a gait was found.", ""]
    for _, (_, png) in runs.items():
        if png is not None and (REPORT / png).exists():
            lines.append(f"![{png}]({png})")
    lines.append(FINDINGS)
    (REPORT / "cyclic_gait.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
