"""rgb_array rendering on the CPU: frames show the bodies where an independent projection puts them."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import geta.envs

SAGITTAL = "geta/SagittalCylinder-v0"


def n(a):
    return np.array([np.sin(a), np.cos(a)])


def t(a):
    return np.array([np.cos(a), -np.sin(a)])


def flat_mass_position(q, r0=0.5, l0=0.8):
    """Spec §1 positions, written again: c = (r0 θ0, r0), a = c + r0 n(φ) − r0 θ1 t(φ), p = a + L n(ψ)."""
    th0, th1, th2, ell = q
    phi, psi = th0 + th1, th0 + th1 + th2
    ankle = np.array([r0 * th0, r0]) + r0 * n(phi) - r0 * th1 * t(phi)
    return ankle + (l0 + ell) * n(psi)


def project(point, target, azimuth, elevation, distance, size, fovy=np.pi / 4):
    """Pinhole projection for a camera orbiting `target` in a z-up world, x forward (lateral = −y)."""
    lateral, forward, up = np.array([0.0, -1.0, 0.0]), np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])
    horizontal = lateral * np.cos(azimuth) + forward * np.sin(azimuth)
    eye = target + distance * (horizontal * np.cos(elevation) + up * np.sin(elevation))
    f = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(f, up)
    right /= np.linalg.norm(right)
    cam_up = np.cross(right, f)
    d = point - eye
    focal = 0.5 * size / np.tan(0.5 * fovy)
    return size / 2 + focal * d @ right / (d @ f), size / 2 - focal * d @ cam_up / (d @ f)


def test_the_lump_mass_is_drawn_where_its_projection_falls():
    env = gym.make(SAGITTAL, render_mode="rgb_array", push_force=0.0, reset_noise_scale=0.02)
    obs, _ = env.reset(seed=3)
    for _ in range(50):
        obs, *_ = env.step(np.zeros(2))
    frame = env.render()
    assert frame.shape == (480, 480, 3) and frame.dtype == np.uint8
    q = obs[:4].astype(np.float64)
    mass = flat_mass_position(q)
    target = np.array([0.5 * q[0], 0.0, 0.5 * (0.5 + mass[1])])
    u, v = project(np.array([mass[0], 0.0, mass[1]]), target, 0.0, np.radians(8.0), 4.5, 480)
    r, g, b = frame[int(v), int(u)].astype(int)
    assert b > r + 40 and b > g + 20, (u, v, (r, g, b))  # the body's blue
    # Off the body, a few sphere radii to the side, the background shows instead.
    r, g, b = frame[int(v), int(u) + 60].astype(int)
    assert not (b > r + 40 and b > g + 20)


@pytest.mark.parametrize("env_id,kwargs", [(SAGITTAL, {"feet": "geta"}), ("geta/FrontalBalance-v0", {})])
@pytest.mark.parametrize("camera", ["side", "front", "three_quarter"])
def test_frames_are_not_blank_and_repeat_for_the_same_state(env_id, kwargs, camera):
    frames = []
    for _ in range(2):
        env = gym.make(env_id, render_mode="rgb_array", camera=camera, width=160, height=120, **kwargs)
        env.reset(seed=1)
        for _ in range(30):
            env.step(env.action_space.sample() * 0.0)
        frames.append(env.render())
    assert frames[0].shape == (120, 160, 3)
    assert frames[0].std() > 10
    np.testing.assert_array_equal(frames[0], frames[1])


def test_rolling_shows_in_the_frame():
    env = gym.make(SAGITTAL, render_mode="rgb_array", width=200, height=200)
    env.reset(seed=0)
    before = env.render()
    env.unwrapped._env.step(np.array([0.0, 0.0]))
    assert not np.array_equal(before, env.render())


def test_bad_render_arguments_are_clear_errors():
    with pytest.raises(ValueError, match="camera"):
        gym.make(SAGITTAL, render_mode="rgb_array", camera="top")
    with pytest.raises(ValueError, match="width"):
        gym.make(SAGITTAL, render_mode="rgb_array", width=0)
    with pytest.raises(ValueError, match="render_mode"):
        geta.envs.SagittalCylinderEnv(render_mode="depth")


def test_check_env_with_rendering():
    env = gym.make(SAGITTAL, render_mode="rgb_array", width=64, height=64)
    assert env.metadata["render_fps"] == 500
    check_env(env.unwrapped)


def test_record_video_writes_an_mp4_on_the_cpu(tmp_path):
    from gymnasium.wrappers import RecordVideo

    env = gym.make(SAGITTAL, render_mode="rgb_array", width=96, height=96, max_episode_steps=60)
    env = RecordVideo(env, str(tmp_path), episode_trigger=lambda e: True, disable_logger=True)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(np.zeros(2))
        done = terminated or truncated
    env.close()
    videos = list(tmp_path.glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000
    import imageio.v3 as iio

    # Real time: one frame per 2 ms control step, the reset frame and 60 steps.
    assert iio.immeta(videos[0])["fps"] == env.metadata["render_fps"] == 500
    frames = iio.imread(videos[0])
    assert frames.shape[0] == 61 and frames.shape[1:] == (96, 96, 3)
