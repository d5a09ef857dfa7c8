"""Static walk on the rolling cylinder: StaticWalk on geta/CylinderWalk-v0 (issue 6, spec §7.1).

Runs seeded episodes of the baseline, counts the env's completed steps and their cylinder roll
(``info["steps"]``, ``info["roll_per_step"]``: judged from the contacts and the cylinder's true
angle, not by the controller), and plots the reference and measured COM and COP of the first
episode like the dissertation's Fig. 3.5. Writes ``evals/reports/static_walk.md`` and
``evals/reports/static_walk.png``.

    python evals/eval_static_walk.py [--episodes 3] [--seconds 40]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import geta  # noqa: F401  (registers the envs)
from geta.baselines import StaticWalk

ENV = "geta/CylinderWalk-v0"
REPORTS = Path(__file__).parent / "reports"
PHASES = "abcde"


def episode(seed: int, seconds: float, roll_per_step: float) -> dict:
    env = gym.make(ENV, roll_per_step=roll_per_step, max_episode_steps=10**9)
    policy = StaticWalk(env)
    obs, info = env.reset(seed=seed)
    n = int(round(seconds / env.unwrapped.dt))
    rows, rolls = [], []
    steps, fell, t = 0, False, 0.0
    for _ in range(n):
        action, _ = policy.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        tr = policy.trace()
        t = info["time"]
        rows.append(
            (t, *tr["com"][:2], *tr["cop"][:2], *tr["reference_com"][:2], *tr["reference_cop"], tr["phase"])
        )
        if info["steps"] > steps:
            steps = int(info["steps"])
            rolls.append(info["roll_per_step"])
        if terminated or truncated:
            fell = True
            break
    env.close()
    return {"seed": seed, "time": t, "fell": fell, "rolls": rolls, "trace": np.array(rows)}


def plot(trace: np.ndarray, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = trace[:, 0]
    fig, axes = plt.subplots(2, 1, figsize=(6.0, 4.6), dpi=90, sharex=True)
    for ax, (com, cop, rcom, rcop), name in (
        (axes[0], (2, 4, 6, 8), "lateral y (m)"),
        (axes[1], (1, 3, 5, 7), "sagittal x (m)"),
    ):
        # The measured COP jitters with the contacts: drawn first, light, under the rest.
        ax.plot(t, trace[:, cop], "C1", lw=0.4, alpha=0.5, label="COP")
        ax.plot(t, trace[:, rcop], "C3--", lw=1.0, label="reference COP")
        ax.plot(t, trace[:, rcom], "k--", lw=1.0, label="reference COM")
        ax.plot(t, trace[:, com], "C0", lw=1.4, label="COM")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    # Phase changes of the state machine, labelled a-e.
    phase = trace[:, 9]
    for k in np.flatnonzero(np.diff(phase) != 0) + 1:
        for ax in axes:
            ax.axvline(t[k], color="0.7", lw=0.5)
        if phase[k] >= 0:
            axes[0].text(t[k], axes[0].get_ylim()[1], PHASES[int(phase[k])], fontsize=7, va="bottom")
    axes[0].legend(fontsize=7, ncol=2, loc="lower left")
    axes[1].set_xlabel("time (s)")
    fig.suptitle("StaticWalk on geta/CylinderWalk-v0 (geta feet, position control, seed 0)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=40.0, help="episode length (s)")
    parser.add_argument("--roll-per-step", type=float, default=0.1)
    args = parser.parse_args()
    start = time.time()
    results = [episode(seed, args.seconds, args.roll_per_step) for seed in range(args.episodes)]
    lines = [
        "# Static walk on the rolling cylinder (issue 6)",
        "",
        f"`python evals/eval_static_walk.py --episodes {args.episodes} --seconds {args.seconds:g}` "
        f"({time.strftime('%H:%M UTC', time.gmtime())}, {time.time() - start:.0f} s wall). "
        f"`geta.baselines.StaticWalk` on `{ENV}` (defaults: geta feet, position control, "
        f"roll_per_step = {args.roll_per_step}). Steps and rolls are the env's (a foot off the "
        "cylinder ≥ 50 ms that lands again completes a step; its roll is the cylinder's true angle "
        "between landings). The goal: ≥ 10 steps of 0.1 ± 0.01 rad without falling.",
        "",
        "| seed | time (s) | fell | steps | roll per step: mean | min | max |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in results:
        rolls = np.array(r["rolls"])
        stats = (
            " | ".join(f"{v:.3f}" for v in (rolls.mean(), rolls.min(), rolls.max()))
            if rolls.size
            else "- | - | -"
        )
        lines.append(f"| {r['seed']} | {r['time']:.1f} | {r['fell']} | {rolls.size} | {stats} |")
        print(lines[-1], flush=True)
    lines += [
        "",
        "![reference and measured COM and COP, seed 0](static_walk.png)",
        "",
        "Reference vs measured COM and COP of seed 0 (as Fig. 3.5), in the controller's estimated world "
        "frame (lateral y = 0 midway between the feet); grey lines mark the state machine's phase "
        "changes (a roll, b shift, c lift, d swing, e touchdown). The first step is the half step from "
        "the feet side by side (no roll).",
        "",
        "## Findings (issue 6 work, 15:00-16:00 UTC; `cargo test -p baselines --test walk_closed_loop "
        "-- --ignored --nocapture`, `GETA_DEBUG=1` for a trace)",
        "",
        "- **Not met:** no episode makes the 10 steps of 0.1 ± 0.01 rad. The half step from the start pose "
        "(COM shift onto the right foot, lift, swing α behind, touchdown) completes in the closed loop "
        "(seed 0: at 2.05 s here; at 6.07 s in the Rust test build, whose rounding differs: the loop is "
        "marginal, so trajectories part); the robot then falls within ~0.8 s of the first roll (state a), "
        "the COM running past the reference sideways and the body pitching.",
        "- The env's step counter also counts the swing foot's taps on the cylinder while it hangs low in "
        "the lift (off ≥ `min_swing_time` = 50 ms, then touching), so the table's steps are not all "
        "completed steps of the gait; the controller's own count (`trace()['steps']`) is 1 at the fall.",
        "- What it took to get the half step, each measured on seed 0 (values in "
        "`baselines/src/walk/policy.rs`): the geta sole point sits behind the ankle (the teeth straddle "
        "the top ahead of it: `WalkParams::sole_angle` = −0.27 rad), without which the reference's θ2 "
        "was 0.15 rad off the measured one and the cylinder rolled away; the F/T read zero before the "
        "first physics step, so the start pose is held 0.3 s; the PD servos sag ~1 cm per 75 N, so the "
        "IK's COM target gets a lateral PD correction, S's target rises 2 cm over the shift, the lift "
        "target is 6 cm with a 3 cm trigger, and the swing plan waits for the machine's triggers; the "
        "lateral ankle PID runs in single support only (in double support it rolled the feet onto "
        "opposite edges and S kept ~40% of the weight).",
        "- A scan of `StaticWalk(env, settings=...)` (com_kp/com_kd 3/0.3 and 4/0.4, shift_time 1 and "
        "1.5 s, shift_ratio 0.8 and 0.9, unload_height 2 and 3 cm; seeds 0-2, 30 s) did no better: every "
        "run fell within 2.4-8.1 s with at most the half step done, the cylinder rolling back 0.03-0.69 rad "
        "over it.",
        "- Open: the sagittal loop lets the cylinder drift ~0.1 rad during the half step (the geta "
        "LQR's weight on θ0 is small), which a per-step roll of 0.1 ± 0.01 rad cannot afford; and the "
        "lateral balance during the roll (state a), when the COM returns from the old support foot.",
        "",
    ]
    REPORTS.mkdir(exist_ok=True)
    plot(results[0]["trace"], REPORTS / "static_walk.png")
    (REPORTS / "static_walk.md").write_text("\n".join(lines))


if __name__ == "__main__":
    main()
