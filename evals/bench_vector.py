"""Batched throughput: geta's Rust vector env against gymnasium's vector envs, MuJoCo and EnvPool.

For every env id geta registers (``geta._native.ENV_IDS``: new envs join the table by themselves) it
prints env steps/s and simulated seconds per wall second for num_envs in {1, 16, 256} and num_threads in
{1, 2}, next to gymnasium's SyncVectorEnv and AsyncVectorEnv of the same env. In the same run it measures
MuJoCo's Humanoid-v5 under SyncVectorEnv and EnvPool's Humanoid-v4 (C++ threads; both with
``terminate_when_unhealthy=False``, so the fallen humanoids keep simulating) from a separate venv,
``.venv-envpool`` (EnvPool pins older numpy; ``make envpool-venv`` or this script creates it, and the
rows are skipped with the reason when it will not install). Every batch steps zero actions with
autoreset on. Ratios are against SyncVectorEnv of the same env and num_envs, and 2-thread over 1-thread
rates, all measured in this run. "CPU / wall" is the CPU time the measuring process's threads got per wall
second: about the thread count on an idle machine, less on a loaded one, where the 2-thread rows cannot
scale. The machine's own 2-thread limit is measured in the same run, before the table, two ways: the
same pure compute (sha256 of 1 MiB, which releases the GIL) in 1 and 2 Python threads of this process,
and a pure floating-point chain on a rayon pool of 1 and 2 threads in Rust (``_native.compute_anchor``,
one hand-off per call, no memory traffic): what two cores give a native compute loop right now.

    python evals/bench_vector.py [--seconds 1.0] [--envs 1,16,256] [--no-envpool] [--only ID,...]
                                 [--no-references] [--no-gymnasium]

``--envs 1024,4096 --no-gymnasium --no-references`` measures the larger batches that amortize the
per-call cost (one Python call, one hand-off to the pool) without the gymnasium vectorizers' rows.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
import threading
import time
from functools import partial
from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium.vector import AsyncVectorEnv, SyncVectorEnv

import geta  # noqa: F401
from geta import _native

ROOT = Path(__file__).resolve().parent.parent
ENVPOOL_VENV = ROOT / ".venv-envpool"
# Variants worth a row of their own; any other env id is measured with its defaults.
VARIANTS = {"geta/SagittalCylinder-v0": [{"feet": "flat"}, {"feet": "geta"}]}
# AsyncVectorEnv starts one process per env: beyond this the 2-core machine only measures contention.
MAX_ASYNC = 16

ENVPOOL_SCRIPT = """
import json, sys, time
import numpy as np
import envpool
n, threads, seconds = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
env = envpool.make_gymnasium(
    "Humanoid-v4", num_envs=n, batch_size=n, num_threads=threads, seed=0, terminate_when_unhealthy=False
)
actions = np.zeros((n, *env.action_space.shape[-1:]))
env.reset()
for _ in range(3):
    env.step(actions)
steps, t0, c0 = 0, time.perf_counter(), time.process_time()
while (elapsed := time.perf_counter() - t0) < seconds:
    for _ in range(10):
        env.step(actions)
    steps += 10
cpu = (time.process_time() - c0) / elapsed
print(json.dumps({"rate": steps * n / elapsed, "cpu": cpu, "version": envpool.__version__}))
"""


def rate(env, seconds: float) -> tuple[float, float]:
    """Env steps per second of a vector env under zero actions (autoreset on), and the CPU seconds this
    process's threads got per wall second meanwhile (up to the thread count on an idle machine; a loaded
    one gives less, which is what limits the 2-thread rows there)."""
    actions = np.zeros(env.action_space.shape, dtype=np.float32)
    env.reset(seed=0)
    for _ in range(3):
        env.step(actions)
    steps, t0, c0 = 0, time.perf_counter(), time.process_time()
    while (elapsed := time.perf_counter() - t0) < seconds:
        for _ in range(10):
            env.step(actions)
        steps += 10
    return steps * env.num_envs / elapsed, (time.process_time() - c0) / elapsed


def compute_limit(threads: int, seconds: float) -> tuple[float, float]:
    """MiB/s of sha256 over `threads` threads of this process (pure compute, GIL released), and the CPU
    seconds per wall second the process got meanwhile: the scaling anchor of the 2-thread rows."""
    data = bytes(1 << 20)
    stop = threading.Event()
    counts = [0] * threads

    def work(k: int) -> None:
        while not stop.is_set():
            hashlib.sha256(data).digest()
            counts[k] += 1

    workers = [threading.Thread(target=work, args=(k,)) for k in range(threads)]
    t0, c0 = time.perf_counter(), time.process_time()
    for w in workers:
        w.start()
    time.sleep(seconds)
    stop.set()
    for w in workers:
        w.join()
    elapsed = time.perf_counter() - t0
    return sum(counts) / elapsed, (time.process_time() - c0) / elapsed


def geta_cases(notes: list[str]) -> list[tuple[str, dict]]:
    """Every env id of the Rust registry that gymnasium knows (the Python registration), variants too."""
    missing = [env_id for env_id in _native.ENV_IDS if env_id not in gym.registry]
    if missing:
        notes.append(f"not registered with gymnasium, so not measured: {', '.join(missing)}")
    ids = [env_id for env_id in _native.ENV_IDS if env_id in gym.registry]
    return [(env_id, kw) for env_id in ids for kw in VARIANTS.get(env_id, [{}])]


def envpool_python() -> tuple[Path | None, str]:
    """The envpool venv's interpreter (creating the venv if needed), or None and the reason."""
    python = ENVPOOL_VENV / "bin" / "python"
    if not python.exists():
        print(f"creating {ENVPOOL_VENV} for EnvPool ...", file=sys.stderr)
        made = subprocess.run(
            [sys.executable, "-m", "venv", str(ENVPOOL_VENV)], capture_output=True, text=True
        )
        if made.returncode != 0:
            return None, f"cannot create {ENVPOOL_VENV}: {made.stderr.strip()[-200:]}"
    check = subprocess.run([str(python), "-c", "import envpool"], capture_output=True, text=True)
    if check.returncode != 0:
        pip = subprocess.run(
            [str(python), "-m", "pip", "install", "-q", "envpool"], capture_output=True, text=True
        )
        if pip.returncode != 0:
            return None, f"envpool will not install: {pip.stderr.strip().splitlines()[-1:]}"
        check = subprocess.run([str(python), "-c", "import envpool"], capture_output=True, text=True)
        if check.returncode != 0:
            return None, f"envpool does not import: {check.stderr.strip().splitlines()[-1:]}"
    return python, ""


def envpool_rate(python: Path, n: int, threads: int, seconds: float) -> tuple[float | None, str]:
    run = subprocess.run(
        [str(python), "-c", ENVPOOL_SCRIPT, str(n), str(threads), str(seconds)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    if run.returncode != 0:
        return None, run.stderr.strip().splitlines()[-1] if run.stderr.strip() else "failed"
    out = json.loads(run.stdout.strip().splitlines()[-1])
    return (out["rate"], out["cpu"]), out["version"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1.0)
    parser.add_argument("--envs", default="1,16,256")
    parser.add_argument("--no-envpool", action="store_true", help="skip the EnvPool rows")
    parser.add_argument("--only", default=None, help="measure only these comma-separated geta env ids")
    parser.add_argument("--no-references", action="store_true", help="skip MuJoCo and EnvPool rows")
    parser.add_argument(
        "--no-gymnasium", action="store_true", help="skip the SyncVectorEnv and AsyncVectorEnv rows"
    )
    args = parser.parse_args()
    sizes = [int(s) for s in args.envs.split(",")]
    threads = [t for t in (1, 2) if t <= _native.MAX_THREADS]
    notes = []

    if len(threads) > 1:
        (one, cpu1), (two, cpu2) = (compute_limit(t, args.seconds) for t in (1, 2))
        print(
            f"machine limit (sha256 of 1 MiB in Python threads, same run): 1 thread {one:,.0f} MiB/s "
            f"(CPU / wall {cpu1:.2f}), 2 threads {two:,.0f} MiB/s (CPU / wall {cpu2:.2f}): "
            f"2t / 1t {two / one:.2f}"
        )
        rayon = [_native.compute_anchor(t, args.seconds) for t in (1, 2)]
        print(
            f"machine limit (pure f64 chain on a rayon pool in Rust, same run): 1 thread "
            f"{rayon[0]:,.0f} units/s, 2 threads {rayon[1]:,.0f} units/s: 2t / 1t {rayon[1] / rayon[0]:.2f}\n"
        )
    columns = ["env", "num_envs", "vectorizer", "threads", "steps/s", "sim s / wall s", "vs Sync"]
    print("| " + " | ".join([*columns, "2t / 1t", "CPU / wall"]) + " |")
    print("|---|---|---|---|---|---|---|---|---|")

    def row(name, n, vectorizer, t, measured, dt, sync=None, one=None):
        r, cpu = measured if isinstance(measured, tuple) else (measured, None)
        vs = f"{r / sync:.1f}x" if sync else ""
        scale = f"{r / one:.2f}" if one else ""
        load = f"{cpu:.2f}" if cpu is not None else ""
        print(
            f"| {name} | {n} | {vectorizer} | {t} | {r:,.0f} | {r * dt:,.0f} | {vs} | {scale} | {load} |",
            flush=True,
        )

    only = None if args.only is None else set(args.only.split(","))
    for env_id, kwargs in geta_cases(notes):
        if only is not None and env_id not in only:
            continue
        name = env_id + "".join(f" {k}={v}" for k, v in kwargs.items())
        dt = gym.make(env_id, **kwargs).unwrapped.dt
        for n in sizes:
            sync = None
            if not args.no_gymnasium:
                sync = rate(SyncVectorEnv([partial(gym.make, env_id, **kwargs)] * n), args.seconds)
                row(name, n, "gymnasium SyncVectorEnv", 1, sync, dt)
            if n <= MAX_ASYNC and not args.no_gymnasium:
                async_env = AsyncVectorEnv([partial(gym.make, env_id, **kwargs)] * n)
                # The work runs in child processes: this process's CPU time says nothing.
                row(name, n, "gymnasium AsyncVectorEnv", n, rate(async_env, args.seconds)[0], dt, sync[0])
                async_env.close()
            one = None
            for t in threads:
                env = gym.make_vec(
                    env_id, n, vectorization_mode="vector_entry_point", num_threads=t, copy=False, **kwargs
                )
                measured = rate(env, args.seconds)
                one = one or measured[0]
                row(name, n, "geta (Rust)", t, measured, dt, sync and sync[0], one if t > 1 else None)
                env.close()

    for n in sizes if not args.no_references else []:
        humanoid = SyncVectorEnv([partial(gym.make, "Humanoid-v5", terminate_when_unhealthy=False)] * n)
        dt = humanoid.envs[0].unwrapped.dt
        row("MuJoCo Humanoid-v5", n, "gymnasium SyncVectorEnv", 1, rate(humanoid, args.seconds), dt)
        humanoid.close()

    if args.no_envpool or args.no_references:
        notes.append("EnvPool rows skipped (--no-envpool / --no-references)")
    else:
        python, reason = envpool_python()
        if python is None:
            notes.append(f"EnvPool rows skipped: {reason}")
        else:
            for n in sizes:
                one = None
                for t in threads:
                    r, version = envpool_rate(python, n, t, args.seconds)
                    if r is None:
                        notes.append(f"EnvPool Humanoid-v4 n={n} threads={t} skipped: {version}")
                        continue
                    one = one or r[0]
                    # Humanoid-v4: 5 MuJoCo steps of 3 ms per env step, as Humanoid-v5.
                    row(
                        f"EnvPool {version} Humanoid-v4",
                        n,
                        "EnvPool (C++)",
                        t,
                        r,
                        0.015,
                        None,
                        one if t > 1 else None,
                    )
    for note in notes:
        print(f"\n{note}")


if __name__ == "__main__":
    main()
