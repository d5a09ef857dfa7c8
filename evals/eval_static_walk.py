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
        "cylinder ≥ 50 ms that lands and stays on it 0.1 s carrying ≥ 100 N completes a step; its roll "
        "is the cylinder's true angle between landings). The goal: ≥ 10 steps of 0.1 ± 0.01 rad "
        "without falling. A run that neither falls nor steps stood in state b (S never unloaded).",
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
        "## Findings (issue 6 work, by hand; `cargo test --release -p baselines --test walk_closed_loop "
        "-- --ignored --nocapture static_walk_measurement` with `GETA_WALK_SEED`, `GETA_WALK_SECONDS`, "
        "`GETA_WALK_SETTINGS=key=value,...` and `GETA_DEBUG=n` for a trace every n control steps)",
        "",
        "- **Not met:** no episode makes the 10 steps of 0.1 ± 0.01 rad. The half step completes, then "
        "the robot falls in the first roll (state a), 2.7-4.2 s into the episode.",
        "- **Steps are foot placements now** (branch `walk`): a landing counts once the foot has stayed "
        "on the cylinder `min_stance_time` = 0.1 s and carries `min_stance_force` = 100 N, so the swing "
        "foot's taps in the lift are no steps. The table's steps are the env's; its roll per step of the "
        "half step is drift (the half step commands no roll).",
        "- **Touchdown** (branch `walk`): the swing landed on the surface while the loaded support leg "
        "sagged under its PD servos, so S was driven into the cylinder: on seed 0 (`unload_height=0.03`) "
        "the left F/T read 448 N at the end of the touchdown (2.80 s) while the COM was still 5 cm over "
        "the right foot, and the COM then ran out over P to y = -0.16 m. The swing now runs "
        "`unload_height` higher, lands there and descends onto the cylinder over `shift_time` with the "
        "COM's return (test "
        "`a_landing_foot_descends_from_the_unload_height_instead_of_being_driven_into_the_cylinder`): in "
        "the first roll the lateral COM now stays between -0.07 and -0.01 m. It did not change the "
        "outcome: seeds 0-2 at `unload_height` 0.02 and 0.03 fall at 3.8-4.2 s in the first roll, or "
        "(seed 0 at 0.02) stand 40 s in b with 45 N left on S, which never lifts.",
        "- **Why the first roll falls** (seed 0, `unload_height=0.03`, `GETA_DEBUG=10`): S touches at its"
        " landing height already (left F/T 273 N at 2.70 s: the support leg sags more than 3 cm), and in "
        "the roll the newly landed foot (the new P) unloads again (200 N at 2.80 s, 152 N at 2.98 s, 0 N "
        "from 3.08 to 3.48 s) while the COM stays over the old support foot. The cylinder rolls from "
        "-0.063 rad at the roll's start to +0.074 rad at 3.38 s, when the reference's roll reaches α "
        "(0.137 rad instead of 0.1), and keeps going (0.40 rad at 3.78 s) with the COM falling back (x = "
        "-0.20 m) and the desired COP swinging between the tooth edges (-0.10 to +0.11 m); state a never "
        "exits. Open: the roll moves the feet forward under the pelvis by position servos, which pushes "
        "the free cylinder, and the sagittal loop (fed with P's state minus the reference's) does not "
        "stop it.",
        "- **Cylinder drift in the half step:** -0.04 to -0.09 rad by the lift on seeds 0-2. A sagittal "
        "LQR with Q_θ0 = 10, 100 (with and without Q_θ̇0 = 10), 1000 or R = 3e-5 (a temporary knob, not "
        "kept) drifted as much or fell in b: the drift is not the loop's weight on θ0.",
        "- Torque control was not tried as the walk's base for lack of time.",
        "",
    ]
    REPORTS.mkdir(exist_ok=True)
    plot(results[0]["trace"], REPORTS / "static_walk.png")
    (REPORTS / "static_walk.md").write_text("\n".join(lines))


if __name__ == "__main__":
    main()
