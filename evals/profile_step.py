"""Where a ``geta/CylinderBalance-v0`` step's time goes: ``perf`` call-graph samples grouped by stage.

Runs the env (``--policy zero``: zero torques with termination off, the loop of ``bench_step.py``, so
the robot falls and lies on the floor; ``--policy baseline``: balanced by ``FullBodyBalance``, no push)
under ``perf record --call-graph dwarf``, then files every sample taken inside the env's ``step`` under
the first stage (leaf to root) whose pattern matches one of its frames. The controller's own time and
the Python loop fall outside the step and are left out of the shares. Prints a markdown table of each
stage's share of the step and its time per step (the share times the mean ``env.step`` wall time,
measured in the same run around ``step`` alone). Needs Linux ``perf``; the extension's symbols suffice
(no debug info), inlined functions count towards their caller.

    python evals/profile_step.py [--control torque|position] [--feet geta|flat] [--policy zero|baseline]
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import gymnasium as gym
import numpy as np

import geta  # noqa: F401
from geta.baselines import FullBodyBalance

NO_TERMINATION = {"fall_angle": 4.0, "fall_height": 10.0, "max_cylinder_travel": 1e3, "foot_off_time": 1e3}

# (stage, frame pattern); the first stage matched from the leaf frame up wins, so inner stages come
# first; the catch-all stages are tried only when no specific one matched.
STAGES = [
    (
        "multibody mass matrix (`update_mass_matrix`: J^T M J, Coriolis, 2 LU factorizations)",
        r"update_mass_matrix",
    ),
    ("multibody free accelerations (`update_acceleration`)", r"Multibody::update_acceleration"),
    (
        "multibody forward kinematics, velocities, integration",
        r"Multibody::forward_kinematics|Multibody::update_velocities|update_rigid_bodies|Multibody::integrate",
    ),
    (
        "constraint build (contact and joint-limit Jacobians, their LU solves)",
        r"fill_jacobians|compute_constraints|compute_generic_constraints|velocity_constraints|joint_limit",
    ),
    ("constraint solve (PGS)", r"solve_pass|GenericContactConstraint::solve|warmstart"),
    (
        "narrow phase (contact manifolds: GJK/EPA, clipping)",
        r"narrow_phase|compute_contacts|contact_manifold|process_pair",
    ),
    ("broad phase", r"broad_phase|BroadPhase"),
    ("our torque pairs (`Humanoid::apply_torques`)", r"apply_torques|apply_torque_pair"),
    (
        "our state, IMU, encoders, F/T readout (`sense`)",
        r"CylinderBalance::sense|sensors|contact_wrench|Humanoid::state",
    ),
]
CATCH_ALL = [
    ("other rapier (islands, pipeline bookkeeping)", r"rapier3d_f64|parry3d_f64"),
    ("env step bookkeeping (reward, termination, info)", r"CylinderBalance as env_core::env::Env>::step"),
    ("binding (pyo3, numpy observation and info)", r"_native::|pyo3"),
]
IN_STEP = re.compile(r"PyEnv::__pymethod_step__")


def run_child(args: argparse.Namespace) -> None:
    kwargs = {"feet": args.feet, "control": args.control}
    if args.policy == "zero":
        env = gym.make("geta/CylinderBalance-v0", **kwargs, **NO_TERMINATION)
        policy = None
    else:
        env = gym.make("geta/CylinderBalance-v0", **kwargs, push_force=0.0)
        policy = FullBodyBalance(env)
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    obs, _ = env.reset(seed=0)
    start, spent = True, 0.0
    for _ in range(args.steps):
        if policy is not None:
            action, _ = policy.predict(obs, episode_start=np.array([start]))
            start = False
        t0 = time.perf_counter()
        obs, _, terminated, truncated, _ = env.step(action)
        spent += time.perf_counter() - t0
        if terminated or truncated:
            obs, _ = env.reset()
            start = True
    print(f"STEP_US {1e6 * spent / args.steps:.3f}")


def stage_of(frames: list[str]) -> str:
    for table in (STAGES, CATCH_ALL):
        for frame in frames:
            for name, pattern in table:
                if re.search(pattern, frame):
                    return name
    return "other"


def samples(script: str):
    """Stacks (leaf first) of `perf script -F ip,sym` output."""
    frames: list[str] = []
    for line in script.splitlines():
        if line.strip():
            parts = line.strip().split(" ", 1)
            frames.append(parts[1] if len(parts) == 2 else "")
        elif frames:
            yield frames
            frames = []
    if frames:
        yield frames


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--control", choices=("torque", "position"), default="torque")
    parser.add_argument("--feet", choices=("geta", "flat"), default="geta")
    parser.add_argument("--policy", choices=("zero", "baseline"), default="zero")
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--frequency", type=int, default=1999, help="perf samples per second")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        run_child(args)
        return
    perf = shutil.which("perf")
    if perf is None:
        sys.exit("profile_step: needs Linux `perf` (apt-get install linux-perf)")
    with tempfile.TemporaryDirectory() as tmp:
        data = str(Path(tmp) / "perf.data")
        child = [sys.executable, __file__, "--child", *sys.argv[1:]]
        record = [perf, "record", "-q", "-F", str(args.frequency), "--call-graph", "dwarf,32768", "-o", data]
        out = subprocess.run(record + child, check=True, capture_output=True, text=True).stdout
        step_us = float(re.search(r"STEP_US (\S+)", out).group(1))
        script = subprocess.run(
            [perf, "script", "-i", data, "-F", "ip,sym"], check=True, capture_output=True, text=True
        ).stdout
    counts = Counter(stage_of(f) for f in samples(script) if any(IN_STEP.search(x) for x in f))
    total = sum(counts.values())
    print(
        f"{args.feet} feet, {args.control} control, policy {args.policy}: {step_us:.0f} us per env step "
        f"(under perf), {total} samples in the step"
    )
    print("\n| stage | share of the step | us per step |\n|---|---|---|")
    for name, n in counts.most_common():
        print(f"| {name} | {100 * n / total:.1f}% | {step_us * n / total:.0f} |")


if __name__ == "__main__":
    main()
