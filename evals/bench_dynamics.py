"""geta's dynamics against Pinocchio's C++, same URDF, same calls, same run.

    python evals/bench_dynamics.py [--repeats 200] [--pinocchio-exe PATH] [--quick]

1. Compiles evals/pinocchio_bench/bench.cpp with g++ (into a temporary directory, or once into
   ``--pinocchio-exe``, which later runs reuse) against the headers and libraries the ``pin`` wheel
   ships (``cmeel.prefix``; the wheel has no Eigen or urdfdom headers, so ``cmeel-eigen`` and
   ``cmeel-urdfdom-headers`` must be installed too), and runs it on the geta humanoid: nanoseconds
   per call, median and minimum over batches of about 1 ms.
2. Runs the criterion bench ``cargo bench -p env-core --bench dynamics`` (flat sampling: 200
   samples of about 1 ms, like Pinocchio's batches) and reads from ``target/criterion`` its median
   and its fastest sample (time / iterations).
3. Times Pinocchio once more, and keeps its faster figure of the two runs that bracket geta's, so
   that a change of machine load during the run errs against geta.
4. Prints both ratios geta / Pinocchio per algorithm (the goal is <= 1.5) and the load average.
   On a shared machine the medians include time lost to other processes; the minima compare the
   least disturbed batches of both and are the steadier figure.

If the wheel's headers or Eigen are missing the script stops with a message saying what to install;
it never falls back silently.
"""

import argparse
import json
import os
import pathlib
import subprocess
import sys
import sysconfig
import tempfile

ROOT = pathlib.Path(__file__).resolve().parents[1]
LINK, POINT = "l_foot", (0.1, 0.0, -0.075)  # as in env-core/benches/dynamics.rs
ALGOS = [
    "rnea",
    "nonlinear_effects",
    "crba",
    "aba",
    "jacobian",
    "jdot_qdot",
    "com",
    "com_jacobian",
    "centroidal_momentum_matrix",
]


def cmeel_prefix() -> pathlib.Path:
    prefix = pathlib.Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix"
    if not (prefix / "include" / "pinocchio").is_dir():
        sys.exit(f"no Pinocchio headers under {prefix}: pip install pin")
    if not (prefix / "include" / "eigen3").is_dir():
        sys.exit(f"no Eigen headers under {prefix}: pip install cmeel-eigen")
    if not (prefix / "include" / "urdfdom_headers").is_dir():
        sys.exit(f"no urdfdom headers under {prefix}: pip install cmeel-urdfdom-headers")
    return prefix


def build_pinocchio_bench(out_dir: pathlib.Path) -> pathlib.Path:
    prefix = cmeel_prefix()
    exe = out_dir / "pinocchio_bench"
    lib = prefix / "lib"
    cmd = [
        "g++", "-O3", "-DNDEBUG", "-std=c++17",
        # The compile definitions of the wheel's pinocchio CMake targets.
        "-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION", "-DPINOCCHIO_WITH_URDFDOM",
        "-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
        "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
        f"-I{prefix / 'include'}", f"-I{prefix / 'include' / 'eigen3'}",
        f"-I{prefix / 'include' / 'urdfdom_headers'}",
        str(ROOT / "evals" / "pinocchio_bench" / "bench.cpp"), "-o", str(exe),
        f"-L{lib}", f"-Wl,-rpath,{lib}",
        "-lpinocchio_default", "-lpinocchio_parsers", "-lurdfdom_model", "-lboost_filesystem",
    ]  # fmt: skip
    print("compiling the Pinocchio bench (about a minute) ...", flush=True)
    subprocess.run(cmd, check=True)
    return exe


def pinocchio_exe(exe: pathlib.Path | None, tmp: pathlib.Path) -> pathlib.Path:
    if exe is None:
        return build_pinocchio_bench(tmp)
    if not exe.is_file():
        exe.parent.mkdir(parents=True, exist_ok=True)
        build_pinocchio_bench(exe.parent).rename(exe)
    return exe


def pinocchio_times(exe: pathlib.Path, urdf: str, repeats: int) -> dict[str, dict[str, float]]:
    out = subprocess.run(
        [str(exe), urdf, LINK, *map(str, POINT), str(repeats)], check=True, capture_output=True, text=True
    ).stdout
    return {k: v for k, v in json.loads(out).items() if k in ALGOS}


def geta_times(quick: bool) -> dict[str, dict[str, float]]:
    extra = ["--", "--warm-up-time", "1"] if quick else []
    subprocess.run(["cargo", "bench", "-p", "env-core", "--bench", "dynamics", *extra], check=True, cwd=ROOT)
    times = {}
    for algo in ALGOS:
        run = ROOT / "target" / "criterion" / "dynamics" / algo / "new"
        median = json.loads((run / "estimates.json").read_text())["median"]["point_estimate"]
        sample = json.loads((run / "sample.json").read_text())
        fastest = min(t / n for t, n in zip(sample["times"], sample["iters"], strict=True))
        times[algo] = {"median": median, "min": fastest}
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=200, help="batches of about 1 ms per algorithm")
    parser.add_argument("--pinocchio-exe", type=pathlib.Path, help="reuse (or build once into) this binary")
    parser.add_argument("--quick", action="store_true", help="criterion: 1 s warm-up instead of 3 s")
    args = parser.parse_args()
    from geta.model import humanoid

    urdf = humanoid("flat").urdf_path
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        exe = pinocchio_exe(args.pinocchio_exe, pathlib.Path(tmp))
        pin_before = pinocchio_times(exe, urdf, args.repeats)
        geta_ns = geta_times(args.quick)
        pin_after = pinocchio_times(exe, urdf, args.repeats)
    load_after = os.getloadavg()[0]
    pin_ns = {a: {k: min(pin_before[a][k], pin_after[a][k]) for k in ("median", "min")} for a in ALGOS}
    print(f"\nload average (1 min): {load_before:.2f} before, {load_after:.2f} after")
    print(f"{'':<28} {'---------- median ----------':>30} {'----------- min ------------':>30}")
    columns = f"{'geta ns':>10} {'Pinocchio':>10} {'ratio':>8}"
    print(f"{'algorithm':<28} {columns} {columns}")
    for algo in ALGOS:
        g, p = geta_ns[algo], pin_ns[algo]
        row = [f"{g[k]:>10.0f} {p[k]:>10.0f} {g[k] / p[k]:>8.2f}" for k in ("median", "min")]
        print(f"{algo:<28} {row[0]} {row[1]}")


if __name__ == "__main__":
    main()
