"""The README's pictures, drawn by geta's CPU renderer from recorded episodes (``geta.replay``'s
``RecordEpisode``): a PNG strip and a GIF of each of

- ``lqr``: the LQR baseline recovering from a push on ``SagittalCylinder-v0`` (the 2-D model);
- ``full_body``: ``FullBodyBalance`` recovering from a push on ``CylinderBalance-v0`` (the humanoid);
- ``tracker``: ``SOCPTracker`` with the fall guard on ``MocapTrack-v0``'s clip cmu_02_05, the reference
  drawn as a translucent ghost;

and, with ``--viewer``, a screenshot of the browser viewer taken by headless Chromium.

    python evals/render_readme.py [--out docs] [--pictures lqr full_body tracker] [--viewer]
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
from PIL import Image

from geta.baselines import FullBodyBalance, LQRBalance, SOCPTracker
from geta.replay import RecordEpisode, frames, load

PUSH = {"push_force": 40.0, "push_duration": 0.1, "push_time": 0.3}
# The full-body push: the must-show case of evals/reports/full_body_push.md (geta feet, torque control,
# 40 N x 100 ms), at a fixed time after the start's settling; seed 0 survives it.
FULL_BODY = {"feet": "geta", "control": "torque", "push_force": 40.0, "push_duration": 0.1, "push_time": 0.5}
# The one shipped clip the tracker follows to its end: with the fall guard and step 1's moment weight 0.2
# (evals/reports/tracking.md).
# The tracking report's setting that stands through the clip at all five frictions: the kinematic
# retarget, the dissertation's step 1 (no preload, contacts from the reference), the fall guard and a light
# moment weight.
CLIP = {"clip": "cmu_02_05", "start": "beginning", "balance_reference": False}
GUARD = {"fall_guard": True, "moment_weight": 0.2, "min_link_load": 0.0, "contact_gate": float("inf")}


def record(env: RecordEpisode, policy, seed: int, seconds: float | None, path: Path) -> dict:
    """Runs ``policy`` for ``seconds`` (``None``: to the episode's truncation) and loads the recording;
    a termination (a fall) is an error, so that the README never shows a failure as a success."""
    obs, _ = env.reset(seed=seed)
    steps = 10**9 if seconds is None else int(round(seconds / env.unwrapped.dt))
    for _ in range(steps):
        action, _ = policy.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated:
            raise RuntimeError(f"{env.unwrapped.env_id} fell at {info['time']:.2f} s")
        if truncated:
            break
    out = env.save(path)
    env.close()
    return load(out)


def strip(ep: dict, times, path: Path, width: int, height: int, camera: str, distance: float | None = None):
    """One frame per time in ``times`` (s), side by side."""
    picks = [min(int(np.searchsorted(ep["time"], s)), len(ep["time"]) - 1) for s in times]
    sub = dict(ep, primitives=ep["primitives"][picks], target=ep["target"][picks])
    if distance is not None:
        sub["camera_distance"] = np.array(distance)
    tiles = frames(sub, width, height, camera)
    Image.fromarray(np.concatenate(list(tiles), axis=1)).save(path, optimize=True)


def gif(
    ep: dict,
    path: Path,
    width: int,
    height: int,
    camera: str,
    fps: float,
    speed: float = 1.0,
    distance: float | None = None,
    colors: int = 64,
):
    """The episode at ``fps`` frames per second of GIF, played ``speed`` times faster than real time."""
    every = max(1, int(round(speed / (fps * float(ep["dt"])))))
    if distance is not None:
        ep = dict(ep, camera_distance=np.array(distance))
    video = frames(ep, width, height, camera, every=every)
    images = [Image.fromarray(f).quantize(colors=colors, dither=Image.Dither.NONE) for f in video]
    images[0].save(
        path,
        save_all=True,
        append_images=images[1:],
        duration=int(round(1000 * every * float(ep["dt"]) / speed)),
        loop=0,
        optimize=True,
    )


def lqr_push(out: Path, tmp: Path) -> None:
    env = RecordEpisode(gym.make("geta/SagittalCylinder-v0", feet="geta", reset_noise_scale=0.0, **PUSH))
    ep = record(env, LQRBalance(env), 0, 2.0, tmp / "lqr.npz")
    # Before the push, during it, the recovery and the end.
    strip(ep, (0.2, 0.35, 0.6, 0.9, 1.4, 1.95), out / "lqr_push_strip.png", 200, 200, "side")
    gif(ep, out / "lqr_push.gif", 160, 160, "side", fps=25)


def full_body_push(out: Path, tmp: Path) -> None:
    env = RecordEpisode(gym.make("geta/CylinderBalance-v0", **FULL_BODY))
    ep = record(env, FullBodyBalance(env), 0, 3.0, tmp / "full_body.npz")
    info = ep["info"]
    pushed = ep["time"][info["push_force"] > 0]
    print(
        f"full_body: push {pushed[0]:.3f}-{pushed[-1]:.3f} s, max tilt {info['tilt'].max():.3f} rad at "
        f"{ep['time'][info['tilt'].argmax()]:.2f} s, cylinder x in [{info['cylinder_x'].min() * 1e3:.1f}, "
        f"{info['cylinder_x'].max() * 1e3:.1f}] mm, at the end {info['cylinder_x'][-1] * 1e3:.1f} mm"
    )
    # A closer camera than the env's (4 m): the recovery is a 3 degree lean and a 3 cm roll.
    times = (0.45, 0.52, 0.8, 1.15, 1.8, 3.0)
    strip(ep, times, out / "full_body_push_strip.png", 180, 270, "side", distance=3.6)
    gif(ep, out / "full_body_push.gif", 140, 210, "side", fps=20, distance=3.6)


class GuardLog:
    """An ``SOCPTracker`` that logs its fall guard's weight each step, for the caption's figures."""

    def __init__(self, policy: SOCPTracker):
        self.policy, self.weights = policy, []

    def predict(self, observation):
        action, state = self.policy.predict(observation)
        self.weights.append(self.policy.guard_weight())
        return action, state


def tracker_clip(out: Path, tmp: Path) -> None:
    env = RecordEpisode(gym.make("geta/MocapTrack-v0", **CLIP))
    policy = GuardLog(SOCPTracker(env, **GUARD))
    ep = record(env, policy, 0, None, tmp / "tracker.npz")
    weights = policy.weights
    t, info = ep["time"], ep["info"]
    print(
        f"tracker: reached {info['reference_time'][-1]:.2f} s of the clip, joint error RMS "
        f"{np.sqrt(np.mean(info['joint_error'] ** 2)):.3f} rad, guard weight above 0.5 on "
        f"{np.mean(np.array(weights) > 0.5):.0%} of the steps"
    )
    # The front view shows the clip's arm motions (in the frontal plane) and where the robot lags them.
    times = (0.5, 4.5, 8.5, 10.5, 12.5, t[-1])
    strip(ep, times, out / "tracker_strip.png", 180, 270, "front", distance=3.0)
    gif(ep, out / "tracker.gif", 140, 210, "front", fps=10, speed=2.0, distance=3.0, colors=48)


PICTURES = {"lqr": lqr_push, "full_body": full_body_push, "tracker": tracker_clip}


def viewer_screenshot(out: Path) -> None:
    chromium = shutil.which("chromium")
    if chromium is None:
        raise SystemExit("no chromium: run `make browser`")
    env = gym.make("geta/SagittalCylinder-v0", render_mode="human", viewer_port=8091, feet="geta", **PUSH)
    policy = LQRBalance(env)
    obs, _ = env.reset(seed=0)
    for _ in range(185):  # into the push
        action, _ = policy.predict(obs)
        obs, *_ = env.step(action)
    time.sleep(0.2)
    with tempfile.TemporaryDirectory() as profile:
        shot = out / "viewer.png"
        subprocess.run(
            [
                chromium,
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                f"--user-data-dir={profile}",
                "--window-size=960,600",
                "--virtual-time-budget=8000",
                f"--screenshot={shot}",
                env.unwrapped.viewer.url,
            ],
            check=True,
            capture_output=True,
            timeout=180,
        )
    env.close()
    img = Image.open(shot).convert("RGB")
    if np.asarray(img).std() < 5:
        raise RuntimeError(f"the screenshot {shot} is blank")
    img.quantize(colors=128).save(shot, optimize=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).parent.parent / "docs")
    parser.add_argument("--pictures", nargs="*", choices=list(PICTURES), default=list(PICTURES))
    parser.add_argument("--viewer", action="store_true", help="also screenshot the browser viewer")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.pictures:
            PICTURES[name](args.out, Path(tmp))
    if args.viewer:
        viewer_screenshot(args.out)
    for f in sorted(args.out.glob("*")):
        print(f"{f}: {f.stat().st_size / 1024:.0f} KB")


if __name__ == "__main__":
    main()
