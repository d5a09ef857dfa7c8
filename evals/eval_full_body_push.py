"""Survival of the full-body balance baseline against hip pushes on geta/CylinderBalance-v0.

Two parts, both written to ``evals/reports/`` (``full_body_push.md`` and ``full_body_push.png``):

1. The sweep: survival rate vs push force (0-100 N for 100 ms, sagittal, at a random time in [0.5, 2) s)
   for flat and geta feet, torque and position control; ``--episodes`` seeded episodes of ``--seconds``.
2. The issue's must-shows, ``--seeds`` seeded episodes each: flat 20 N (survive and balance 20 s), geta
   40 N (survive, and the cylinder roll rate below 0.01 rad/s within 10 s of the push), 60 s with the
   default sensor noise and no push, and the model error ``mass_scale=1.1`` (simulated robot 10% heavier
   than the controller's model) at the paper's pushes.

Each row runs a batch of envs in Rust (``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``
on ``--threads`` threads) under one batched ``FullBodyBalance``.

    python evals/eval_full_body_push.py [--episodes 20] [--seeds 100] [--forces 0,10,...] [--threads 2]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np

import geta  # noqa: F401  (registers the envs)
from geta.baselines import FullBodyBalance

ENV = "geta/CylinderBalance-v0"
DT = 0.002
DURATION = 0.1
REST_SPEED = 0.01  # rad/s
REST_WITHIN = 10.0  # s after the push starts


@dataclass
class Batch:
    survived: np.ndarray
    settle_time: np.ndarray  # s from the push start until |roll rate| stays below REST_SPEED
    max_tilt: np.ndarray
    wall: float


def run(episodes: int, seconds: float, threads: int, seed: int = 0, **kwargs) -> Batch:
    """One seeded episode per env of a batch, run until every env has ended once."""
    steps = int(round(seconds / DT))
    venv = gym.make_vec(
        ENV,
        episodes,
        vectorization_mode="vector_entry_point",
        num_threads=threads,
        max_episode_steps=steps,
        **kwargs,
    )
    policy = FullBodyBalance(venv)
    t0 = time.perf_counter()
    obs, _ = venv.reset(seed=seed)
    alive = np.ones(episodes, dtype=bool)
    survived = np.zeros(episodes, dtype=bool)
    push_start = np.full(episodes, np.nan)
    last_fast = np.zeros(episodes)
    max_tilt = np.zeros(episodes)
    start = np.ones(episodes, dtype=bool)
    for _ in range(steps):
        action, _ = policy.predict(obs, episode_start=start)
        start[:] = False
        obs, _, terminated, truncated, info = venv.step(action)
        t = info["time"]
        pushed = alive & np.isnan(push_start) & (info["push_force"] > 0)
        push_start[pushed] = t[pushed]
        fast = alive & (np.abs(info["cylinder_speed"]) >= REST_SPEED)
        last_fast[fast] = t[fast]
        max_tilt = np.where(alive, np.maximum(max_tilt, info["tilt"]), max_tilt)
        ended = alive & (terminated | truncated)
        survived |= ended & ~terminated & ~info["diverged"].astype(bool)
        alive &= ~ended
        if not alive.any():
            break
    wall = time.perf_counter() - t0
    venv.close()
    reference = np.where(np.isnan(push_start), 0.0, push_start)
    return Batch(survived, np.maximum(last_fast - reference, 0.0), max_tilt, wall)


def sweep(
    forces: list[float], episodes: int, seconds: float, threads: int
) -> dict[tuple[str, str], list[float]]:
    rates = {}
    for feet in ("flat", "geta"):
        for control in ("torque", "position"):
            row = []
            for force in forces:
                b = run(episodes, seconds, threads, feet=feet, control=control, push_force=force)
                row.append(float(b.survived.mean()))
                print(
                    f"  {feet} {control} {force:.0f} N: {b.survived.sum()}/{episodes} ({b.wall:.0f} s)",
                    flush=True,
                )
            rates[(feet, control)] = row
    return rates


def must_shows(seeds: int, threads: int) -> list[str]:
    lines = [
        "| case | kwargs | episodes | survived | other criterion | max tilt (rad, median / worst) |",
        "|---|---|---|---|---|---|",
    ]
    base = [
        ("flat feet, 20 N x 100 ms, 20 s", seeds, 20.0, {"feet": "flat", "push_force": 20.0}, False),
        ("geta feet, 40 N x 100 ms, 20 s", seeds, 20.0, {"feet": "geta", "push_force": 40.0}, True),
        (
            "flat feet, sensor noise, no push, 60 s",
            10,
            60.0,
            {"feet": "flat", "push_force": 0.0, "sensor_noise": 1.0},
            False,
        ),
        (
            "geta feet, sensor noise, no push, 60 s",
            10,
            60.0,
            {"feet": "geta", "push_force": 0.0, "sensor_noise": 1.0},
            False,
        ),
        (
            "model error: flat, 20 N, 20 s",
            seeds,
            20.0,
            {"feet": "flat", "push_force": 20.0, "mass_scale": 1.1},
            False,
        ),
        (
            "model error: geta, 40 N, 20 s",
            seeds,
            20.0,
            {"feet": "geta", "push_force": 40.0, "mass_scale": 1.1},
            True,
        ),
    ]
    cases = [
        (f"{name}, {control}", n, seconds, {**kwargs, "control": control}, rest)
        for name, n, seconds, kwargs, rest in base
        for control in ("torque", "position")
    ]
    for name, n, seconds, kwargs, rest in cases:
        b = run(n, seconds, threads, **kwargs)
        other = ""
        if rest:
            settled = b.survived & (b.settle_time <= REST_WITHIN)
            other = (
                f"{settled.sum()}/{n} below {REST_SPEED} rad/s within {REST_WITHIN:.0f} s of the push "
                f"(settling time median {np.median(b.settle_time[b.survived]):.1f} s)"
                if b.survived.any()
                else "-"
            )
        kw = ", ".join(f"{k}={v}" for k, v in kwargs.items())
        tilt = f"{np.median(b.max_tilt):.3f} / {b.max_tilt.max():.3f}"
        lines.append(f"| {name} | {kw} | {n} | {b.survived.sum()}/{n} | {other} | {tilt} |")
        print(lines[-1], f"({b.wall:.0f} s)", flush=True)
    return lines


def plot(forces: list[float], rates: dict[tuple[str, str], list[float]], episodes: int, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 3.4), dpi=90)
    for (feet, control), row in rates.items():
        style = "-" if control == "torque" else "--"
        marker = "o" if feet == "flat" else "s"
        ax.plot(forces, 100 * np.array(row), style, marker=marker, label=f"{feet}, {control}")
    ax.set_xlabel("sagittal hip push for 100 ms (N)")
    ax.set_ylabel(f"survival (% of {episodes})")
    ax.set_ylim(-5, 105)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("FullBodyBalance on geta/CylinderBalance-v0", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20, help="episodes per sweep point")
    parser.add_argument("--seconds", type=float, default=5.0, help="sweep episode length (s)")
    parser.add_argument("--seeds", type=int, default=100, help="episodes per must-show")
    parser.add_argument("--forces", default="0,10,20,30,40,50,60,80,100")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--skip-must-shows", action="store_true")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "reports")
    args = parser.parse_args()
    try:
        import matplotlib  # noqa: F401  (the plot comes last: fail before the runs, not after)
    except ImportError:
        parser.error("the plot needs matplotlib: pip install 'geta[bench]' (or matplotlib)")
    forces = [float(f) for f in args.forces.split(",")]

    print("sweep", flush=True)
    rates = sweep(forces, args.episodes, args.seconds, args.threads)
    lines = [
        "# FullBodyBalance on geta/CylinderBalance-v0",
        "",
        f"Written by `python evals/eval_full_body_push.py --episodes {args.episodes} "
        f"--seconds {args.seconds:g} --seeds {args.seeds} --forces {args.forces}`.",
        "",
        f"## Survival vs push force ({args.episodes} seeded {args.seconds:g} s episodes per point, "
        f"sagittal push for {DURATION * 1000:.0f} ms at a random time in [0.5, 2) s)",
        "",
        "| feet | control | " + " | ".join(f"{f:.0f} N" for f in forces) + " |",
        "|---|---|" + "---|" * len(forces),
    ]
    for (feet, control), row in rates.items():
        lines.append(f"| {feet} | {control} | " + " | ".join(f"{r:.0%}" for r in row) + " |")
    lines += ["", "![survival vs push force](full_body_push.png)", ""]
    if not args.skip_must_shows:
        print("must-shows", flush=True)
        lines += ["## The issue's must-shows", ""] + must_shows(args.seeds, args.threads) + [""]
    args.out.mkdir(parents=True, exist_ok=True)
    plot(forces, rates, args.episodes, args.out / "full_body_push.png")
    report = args.out / "full_body_push.md"
    # The hand-written "## Notes" sections record diagnoses no run reproduces: keep them.
    notes = report.read_text().partition("\n## Notes")[2] if report.exists() else ""
    report.write_text("\n".join(lines) + ("\n## Notes" + notes if notes else ""))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
