"""geta's dynamics against Pinocchio's C++, same URDF, same calls, same run.

    python evals/bench_dynamics.py [--repeats 30]

1. Compiles evals/pinocchio_bench/bench.cpp with g++ into a temporary directory against the
   headers and libraries the ``pin`` wheel ships (``cmeel.prefix``; the wheel has no Eigen or urdfdom
   headers, so ``cmeel-eigen`` and ``cmeel-urdfdom-headers`` must be installed too),
   and runs it on the geta humanoid: nanoseconds per call (median of repeats).
2. Runs the criterion bench ``cargo bench -p env-core --bench dynamics`` and reads its medians
   from ``target/criterion``.
3. Prints the ratio geta / Pinocchio per algorithm (the goal is <= 1.5).

If the wheel's headers or Eigen are missing the script stops with a message saying what to install;
it never falls back silently.
"""

import argparse
import json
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


def pinocchio_times(urdf: str, repeats: int) -> dict[str, float]:
    with tempfile.TemporaryDirectory() as tmp:
        exe = build_pinocchio_bench(pathlib.Path(tmp))
        out = subprocess.run(
            [str(exe), urdf, LINK, *map(str, POINT), str(repeats)], check=True, capture_output=True, text=True
        ).stdout
    return {k: v for k, v in json.loads(out).items() if k in ALGOS}


def geta_times() -> dict[str, float]:
    subprocess.run(["cargo", "bench", "-p", "env-core", "--bench", "dynamics"], check=True, cwd=ROOT)
    times = {}
    for algo in ALGOS:
        est = ROOT / "target" / "criterion" / "dynamics" / algo / "new" / "estimates.json"
        times[algo] = json.loads(est.read_text())["median"]["point_estimate"]
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30)
    args = parser.parse_args()
    from geta.model import humanoid

    urdf = humanoid("flat").urdf_path
    pin_ns = pinocchio_times(urdf, args.repeats)
    geta_ns = geta_times()
    print(f"\n{'algorithm':<28} {'geta ns':>10} {'Pinocchio C++ ns':>17} {'ratio':>7}")
    for algo in ALGOS:
        ratio = geta_ns[algo] / pin_ns[algo]
        print(f"{algo:<28} {geta_ns[algo]:>10.0f} {pin_ns[algo]:>17.0f} {ratio:>7.2f}")


if __name__ == "__main__":
    main()
