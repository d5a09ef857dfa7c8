"""Scene export, recorded episodes, replay to video, and the browser viewer seen by headless Chromium."""

import shutil
import socket
import subprocess

import gymnasium as gym
import numpy as np
import pytest

import geta
from geta import _native
from geta.replay import RecordEpisode, frames, load

SAGITTAL = "geta/SagittalCylinder-v0"


def flat_mass_position(q, r0=0.5, l0=0.8):
    """Spec §1 positions, written again: c = (r0 θ0, r0), a = c + r0 n(φ) − r0 θ1 t(φ), p = a + L n(ψ)."""
    th0, th1, th2, ell = q
    phi, psi = th0 + th1, th0 + th1 + th2
    n = lambda a: np.array([np.sin(a), np.cos(a)])  # noqa: E731
    t = lambda a: np.array([np.cos(a), -np.sin(a)])  # noqa: E731
    ankle = np.array([r0 * th0, r0]) + r0 * n(phi) - r0 * th1 * t(phi)
    return ankle + (l0 + ell) * n(psi)


def test_scene_rows_put_the_bodies_where_the_kinematics_do():
    env = gym.make(SAGITTAL, push_force=0.0, reset_noise_scale=0.05)
    obs, _ = env.reset(seed=4)
    rows, target = env.unwrapped._env.scene()
    assert rows.shape[1] == _native.EXPORT_ROW == 15 and target.shape == (3,)
    kinds = rows[:, 0].astype(int).tolist()
    # cylinder, sole box, link capsule, mass sphere
    assert kinds == [3, 2, 1, 0], kinds
    q = obs[:4].astype(np.float64)
    mass = flat_mass_position(q)
    np.testing.assert_allclose(rows[3, 1:4], [mass[0], 0.0, mass[1]], atol=1e-5)
    # The cylinder sits on the ground (its centre at height r0), its axis along world y.
    np.testing.assert_allclose(rows[0, 3], 0.5, atol=1e-12)
    w, x, y, z = rows[0, 4:8]
    axis = np.array([2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)])
    np.testing.assert_allclose(np.abs(axis), [0, 1, 0], atol=1e-9)
    # Unit quaternions everywhere, colors in [0, 1].
    np.testing.assert_allclose(np.linalg.norm(rows[:, 4:8], axis=1), 1.0, atol=1e-12)
    assert np.all((rows[:, 11:] >= 0) & (rows[:, 11:] <= 1))


def test_render_rows_rejects_bad_input():
    with pytest.raises(ValueError, match=r"shape \(n, 15\)"):
        _native.render_rows(np.zeros((2, 14)), (0.0, 0.0, 0.0))
    bad = np.zeros((1, 15))
    bad[0, 0] = 9.0
    bad[0, 4] = 1.0
    with pytest.raises(ValueError, match=r"rows\[0\].*kind"):
        _native.render_rows(bad, (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="camera"):
        _native.render_rows(np.zeros((0, 15)), (0.0, 0.0, 0.0), camera="top")


def record(tmp_path, steps=40):
    env = RecordEpisode(gym.make(SAGITTAL, render_mode="rgb_array", width=120, height=120, push_force=0.0))
    env.reset(seed=2)
    first = env.render()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(np.array([0.02, -0.05]))
        assert not (terminated or truncated)
    last = env.render()
    path = env.save(tmp_path / "episode.npz")
    env.close()
    return path, first, last


def test_a_recorded_episode_renders_as_the_env_did(tmp_path):
    path, first, last = record(tmp_path)
    ep = load(path)
    assert ep["env_id"] == SAGITTAL and ep["primitives"].shape[0] == 41 == len(ep["time"])
    np.testing.assert_allclose(np.diff(ep["time"]), 0.002, atol=1e-12)
    assert set(ep["info"]) >= {"cop", "cylinder_speed", "reward_alive"}
    video = frames(ep, 120, 120)
    assert video.shape == (41, 120, 120, 3)
    # Poses pass through a quaternion: at most a few silhouette pixels may flip.
    for got, want in ((video[0], first), (video[-1], last)):
        assert np.mean(np.any(got != want, axis=2)) < 0.002
    assert not np.array_equal(video[0], video[-1])


def test_replay_writes_an_mp4(tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    path, *_ = record(tmp_path, steps=60)
    out = geta.replay(path, mode="video", out=tmp_path / "ep.mp4", width=96, height=96)
    assert (tmp_path / "ep.mp4").stat().st_size > 1000 and out.endswith("ep.mp4")
    import imageio.v3 as iio

    video = iio.imread(out)
    # Real time at 50 fps: 61 states 2 ms apart, one frame every 10 states.
    assert video.shape[0] == 7 and video.shape[1:3] == (96, 96)
    with pytest.raises(ValueError, match="mode"):
        geta.replay(path, mode="gif")
    with pytest.raises(ValueError, match="not a geta episode"):
        np.savez(tmp_path / "other.npz", x=np.zeros(3))
        load(tmp_path / "other.npz")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def screenshot(url, path, tmp_path):
    profile = tmp_path / f"profile-{path.stem}"  # a fresh profile each time: no cached page
    cmd = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={profile}",
        "--window-size=960,640",
        # Virtual time lets the page connect, receive the scene and draw before the capture.
        "--virtual-time-budget=8000",
        f"--screenshot={path}",
        url,
    ]
    try:
        subprocess.run(cmd, check=True, capture_output=True, timeout=90)
    except subprocess.TimeoutExpired:
        # Headless Chromium with a virtual-time budget now and then never exits on a loaded
        # machine (seen twice at load 6-15); the caller tries again with a fresh profile.
        return None
    from PIL import Image

    return np.asarray(Image.open(path).convert("RGB")).astype(int)


def screenshot_until(url, stem, tmp_path, done):
    """Up to five screenshots, until ``done(shot)``; the last one taken. Three were not always enough: a
    clean-clone run beside a build and two evals (load ~4 on 2 cores) captured the page before the
    cylinder arrived all three times."""
    shot = None
    for attempt in range(5):
        taken = screenshot(url, tmp_path / f"{stem}{attempt}.png", tmp_path)
        shot = taken if taken is not None else shot
        if taken is not None and done(taken):
            break
    assert shot is not None, "headless Chromium timed out on every attempt"
    return shot


def orange_and_blue(img):
    """Pixels of the cylinder's orange and the body's blue (the env's materials, lit or not)."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    orange = (r > g + 30) & (g > b + 20)
    blue = (b > r + 50) & (b > g + 20)
    return orange.sum(), blue.sum()


@pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium not installed (make browser installs it)")
def test_the_viewer_shows_the_robot_in_headless_chromium(tmp_path):
    pytest.importorskip("viser")
    from geta.viewer import Viewer

    empty = Viewer(port=free_port())
    env = gym.make(SAGITTAL, render_mode="human", viewer_port=free_port(), push_force=0.0)
    try:
        viewer = env.unwrapped.viewer
        env.reset(seed=0)
        for _ in range(25):
            env.step(np.zeros(2))
        assert viewer.url.startswith("http://127.0.0.1:")
        # The panels got the info terms of every step (reset + 25).
        assert len(viewer._history["cylinder_speed"]) == 26
        empty.show(np.zeros((0, 15)), target=np.array([0.0, 0.0, 0.6]))
        middle = (slice(160, 620), slice(320, 620))
        # On a loaded machine the page may be captured before the scene has arrived: try again.
        shot = screenshot_until(viewer.url, "robot", tmp_path, lambda s: min(orange_and_blue(s[middle])) > 0)
        blank = screenshot_until(empty.url, "empty", tmp_path, lambda s: True)
    finally:
        env.close()
        empty.close()
    assert shot.shape == blank.shape == (640, 960, 3) and shot.std() > 10
    # The middle of the canvas, clear of the GUI panels: the robot is there, and only grid without it.
    orange, blue = orange_and_blue(shot[middle])
    assert orange > 2000 and blue > 300, (orange, blue)
    assert orange_and_blue(blank[middle]) == (0, 0)
    assert np.mean(np.any(shot[middle] != blank[middle], axis=2)) > 0.05


def test_replay_in_the_viewer_feeds_every_state(tmp_path):
    pytest.importorskip("viser")
    from geta.viewer import Viewer

    path, *_ = record(tmp_path, steps=30)
    viewer = Viewer(port=free_port(), max_fps=1000.0)
    try:
        assert geta.replay(path, viewer=viewer, realtime=False) is viewer
        ep = load(path)
        np.testing.assert_allclose(viewer._history["cylinder_speed"], ep["info"]["cylinder_speed"])
        np.testing.assert_allclose(viewer._times, ep["time"])
        # The last state's primitives are in the scene: one node per row.
        assert len(viewer._nodes) == int((ep["primitives"][-1][:, 0] >= 0).sum())
        with pytest.raises(ValueError, match=r"shape \(n, 15\)"):
            viewer.show(np.zeros((3, 4)))
    finally:
        viewer.close()
