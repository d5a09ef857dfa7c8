"""rgb_array rendering on the CPU: frames show the bodies where an independent projection puts them."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import geta.envs
from geta._registration import ENVS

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


# Each camera preset's (azimuth from the lateral axis towards forward, elevation), as documented.
PRESETS = {
    "side": (0.0, np.radians(8.0)),
    "front": (np.pi / 2, np.radians(8.0)),
    "three_quarter": (np.pi / 4, np.radians(22.0)),
}


def project(point, target, azimuth, elevation, distance, width, height, fovy=np.pi / 4):
    """Pinhole projection for a camera orbiting `target` in a z-up world, x forward (lateral = −y)."""
    lateral, forward, up = np.array([0.0, -1.0, 0.0]), np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])
    horizontal = lateral * np.cos(azimuth) + forward * np.sin(azimuth)
    eye = target + distance * (horizontal * np.cos(elevation) + up * np.sin(elevation))
    f = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(f, up)
    right /= np.linalg.norm(right)
    cam_up = np.cross(right, f)
    d = point - eye
    focal = 0.5 * height / np.tan(0.5 * fovy)
    return width / 2 + focal * d @ right / (d @ f), height / 2 - focal * d @ cam_up / (d @ f)


def sagittal_mass(obs, info):
    q = obs[:4].astype(np.float64)
    x, z = flat_mass_position(q)
    return np.array([x, 0.0, z])


def frontal_mass(obs, info, l0=0.8):
    """Spec §3: the pendulum's mass at (y + l0 sin θ, l0 cos θ) in the frontal plane (world y–z)."""
    y, theta = float(obs[0]), float(obs[1])
    return np.array([0.0, y + l0 * np.sin(theta), l0 * np.cos(theta)])


def full_body_pelvis(obs, info):
    """The pelvis position of the privileged observation (indices 72-74, world frame)."""
    return obs[72:75].astype(np.float64)


def gait_mass(obs, info, r0=0.5):
    """The flat-foot model's mass (spec §1) of the support leg's state, shifted along x so that the
    cylinder's axis sits at r0 × its absolute roll (the model frame restarts at each landing)."""
    q = obs[:4].astype(np.float64)
    x, z = flat_mass_position(q)
    return np.array([x + r0 * (info["cylinder_angle"] - q[0]), 0.0, z])


def tracking_pelvis(obs, info, nq=32, nv=31, future_dt=1.0 / 30.0):
    """The lower torso, 12 cm above the pelvis origin (which sits in the gap between the hips) of
    ``observe="state"``: the origin's height is obs[0]; x and y are the retargeted reference's (geta.mocap,
    not the env) at the first future frame minus that frame's relative entries. The clip starts upright."""
    reference = geta.mocap.load("cmu_02_05").retarget("geta")
    q_ref, _, _ = reference.sample(info["reference_time"] + future_dt)
    future = obs[nq - 2 + nv + 1 :].astype(np.float64)
    return np.array([q_ref[0] - future[0], q_ref[1] - future[1], float(obs[0]) + 0.12])


# env id -> (kwargs, the robot's reference point from (obs, info), computed without the renderer).
PELVIS = {
    SAGITTAL: ({"feet": "flat", "push_force": 0.0, "reset_noise_scale": 0.02}, sagittal_mass),
    "geta/FrontalBalance-v0": ({"push_force": 0.0, "reset_noise_scale": 0.02}, frontal_mass),
    "geta/CylinderBalance-v0": ({"observe": "privileged"}, full_body_pelvis),
    # CylinderBalance-v0's defaults (flat feet, torque control: the zero action is no torque).
    "geta/CylinderWalk-v0": (
        {"observe": "privileged", "control": "torque", "feet": "flat"},
        full_body_pelvis,
    ),
    "geta/CyclicGait-v0": ({}, gait_mass),
    # Without the translucent reference ghost, which tints the robot's pixels.
    "geta/MocapTrack-v0": (
        {"start": "beginning", "render_ghost": False, "end_on_fall": False},
        tracking_pelvis,
    ),
}


def is_robot_blue(pixel):
    """The bodies' blue (0.20, 0.45, 0.85) under any Lambert factor: red stays under a third of blue. The sky
    (red/blue >= 0.44), ground, feet (grey), cylinder (orange) and push arrow (red) all fail it."""
    r, _, b = pixel.astype(int)
    return b >= 24 and r <= 0.33 * b


@pytest.mark.parametrize("env_id", list(ENVS))
@pytest.mark.parametrize("camera", list(PRESETS))
def test_the_robot_is_drawn_where_its_pelvis_projects(env_id, camera):
    if env_id not in PELVIS:
        pytest.skip(f"no independent pelvis reference for {env_id} yet: add one to PELVIS")
    kwargs, pelvis = PELVIS[env_id]
    env = gym.make(env_id, render_mode="rgb_array", camera=camera, width=320, height=240, **kwargs)
    obs, info = env.reset(seed=3)
    for _ in range(20):
        obs, _, terminated, truncated, info = env.step(np.zeros(env.action_space.shape))
        assert not (terminated or truncated)
    frame = env.render()
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8
    native = env.unwrapped._env
    _, target = native.scene()  # the point the camera tracks: a camera parameter, not the body
    u, v = project(pelvis(obs, info), target, *PRESETS[camera], native.camera_distance, 320, 240)
    assert 0 <= u < 320 and 0 <= v < 240, (u, v)
    assert is_robot_blue(frame[int(v), int(u)]), (camera, u, v, frame[int(v), int(u)])
    # Well off the body, to the side, the background shows instead.
    far = int(u) + 100 if u < 160 else int(u) - 100
    assert not is_robot_blue(frame[int(v), far])


@pytest.mark.parametrize("env_id", list(ENVS))
@pytest.mark.parametrize("camera", list(PRESETS))
def test_frames_are_not_blank_and_repeat_for_the_same_state(env_id, camera):
    frames = []
    for _ in range(2):
        env = gym.make(env_id, render_mode="rgb_array", camera=camera, width=160, height=120)
        env.reset(seed=1)
        for _ in range(30):
            env.step(np.zeros(env.action_space.shape))
        frames.append(env.render())
        frames.append(env.render())  # rendering twice changes nothing either
    assert frames[0].shape == (120, 160, 3)
    assert frames[0].std() > 10
    for other in frames[1:]:
        np.testing.assert_array_equal(frames[0], other)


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


@pytest.mark.parametrize("env_id", list(ENVS))
def test_check_env_with_rendering(env_id):
    env = gym.make(env_id, render_mode="rgb_array", width=64, height=64)
    # One frame per control step: RecordVideo's videos play in real time.
    assert env.metadata["render_fps"] * env.unwrapped.dt == pytest.approx(1.0)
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
