"""Survival of the LQR balance baseline against hip-push impulse on SagittalCylinder-v0 (``make demo``).

For each foot type, pushes of F newtons for 100 ms at a random time are applied, F rising in steps until
no episode survives; each row is ``--episodes`` seeded 10 s episodes. Prints a Markdown table and writes
it to ``evals/reports/lqr_push_sweep.md``.

    python evals/eval_lqr_push.py [--episodes 20] [--step 5]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym

import geta
from geta.baselines import LQRBalance

DURATION = 0.1


def sweep(feet: str, episodes: int, step: float, max_force: float) -> list[tuple[float, float, float, float]]:
    rows = []
    force = 0.0
    while force <= max_force:
        env = gym.make("geta/SagittalCylinder-v0", feet=feet, push_force=force, push_duration=DURATION)
        policy = LQRBalance(env)
        result = geta.evaluate(policy, env, n_episodes=episodes, seed=0)
        # The cylinder speed at the end of the last episode shows whether it was brought to rest.
        speed = abs(env.unwrapped._env.info()["cylinder_speed"])
        rows.append((force, force * DURATION, result.success_rate, speed))
        if result.success_rate == 0.0:
            break
        force += step
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--step", type=float, default=5.0)
    parser.add_argument("--max-force", type=float, default=200.0)
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "reports" / "lqr_push_sweep.md")
    args = parser.parse_args()

    lines = [
        f"LQR baseline on geta/SagittalCylinder-v0: survival over {args.episodes} seeded 10 s episodes, "
        f"push of F for {DURATION * 1000:.0f} ms at a random time in [0.5, 2) s.",
        "",
        "| feet | push F (N) | impulse (N s) | survival | final cylinder speed (rad/s) |",
        "|---|---|---|---|---|",
    ]
    for feet in ("flat", "geta"):
        for force, impulse, rate, speed in sweep(feet, args.episodes, args.step, args.max_force):
            lines.append(f"| {feet} | {force:.0f} | {impulse:.1f} | {rate:.0%} | {speed:.2e} |")
    table = "\n".join(lines)
    print(table)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(table + "\n")


if __name__ == "__main__":
    main()
