"""The README's pictures: the LQR baseline recovering from a push on SagittalCylinder-v0 (a PNG strip
and a GIF, drawn by geta's CPU renderer from a recorded episode) and, with ``--viewer``, a screenshot
of the browser viewer taken by headless Chromium.

    python evals/render_readme.py [--out docs] [--viewer]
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

from geta.baselines import LQRBalance
from geta.replay import RecordEpisode, frames, load

PUSH = {"push_force": 40.0, "push_duration": 0.1, "push_time": 0.3}


def record_push(path: Path, seconds: float = 2.0) -> Path:
    env = RecordEpisode(gym.make("geta/SagittalCylinder-v0", feet="geta", reset_noise_scale=0.0, **PUSH))
    policy = LQRBalance(env)
    obs, _ = env.reset(seed=0)
    for _ in range(int(seconds / env.unwrapped.dt)):
        action, _ = policy.predict(obs)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            raise RuntimeError("the LQR baseline fell: the README would show a failure")
    out = env.save(path)
    env.close()
    return Path(out)


def strip_and_gif(episode: Path, out: Path) -> None:
    from PIL import Image

    ep = load(episode)
    t = ep["time"]
    # Before the push, during it, the recovery and the end.
    picks = [int(np.searchsorted(t, s)) for s in (0.2, 0.35, 0.6, 0.9, 1.4, 1.95)]
    sub = dict(ep, primitives=ep["primitives"][picks], target=ep["target"][picks])
    tiles = frames(sub, 200, 200, "side")
    Image.fromarray(np.concatenate(list(tiles), axis=1)).save(out / "lqr_push_strip.png", optimize=True)
    every = 20  # 25 fps of a 500 Hz episode
    video = frames(ep, 160, 160, "side", every=every)
    images = [Image.fromarray(f).quantize(colors=64, dither=Image.Dither.NONE) for f in video]
    images[0].save(
        out / "lqr_push.gif",
        save_all=True,
        append_images=images[1:],
        duration=int(1000 * every * float(ep["dt"])),
        loop=0,
        optimize=True,
    )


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
    from PIL import Image

    img = Image.open(shot).convert("RGB")
    if np.asarray(img).std() < 5:
        raise RuntimeError(f"the screenshot {shot} is blank")
    img.quantize(colors=128).save(shot, optimize=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).parent.parent / "docs")
    parser.add_argument("--viewer", action="store_true", help="also screenshot the browser viewer")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        strip_and_gif(record_push(Path(tmp) / "push.npz"), args.out)
    if args.viewer:
        viewer_screenshot(args.out)
    for f in sorted(args.out.glob("*")):
        print(f"{f}: {f.stat().st_size / 1024:.0f} KB")


if __name__ == "__main__":
    main()
