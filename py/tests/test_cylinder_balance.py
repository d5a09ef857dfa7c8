"""gymnasium face of geta/CylinderBalance-v0: conventions, determinism, errors, divergence, rendering."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import geta  # noqa: F401  (registers the envs)

ENV = "geta/CylinderBalance-v0"


@pytest.mark.parametrize(
    "kwargs",
    [{}, {"feet": "geta", "observe": "privileged"}, {"control": "position", "sensor_noise": 1.0}],
)
def test_check_env_passes(kwargs):
    env = gym.make(ENV, **kwargs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
    others = [w for w in caught if "infinity" not in str(w.message)]
    assert not others, [str(w.message) for w in others]


def test_spaces_time_limit_and_float32_observations():
    env = gym.make(ENV)
    assert env.spec.max_episode_steps == 10000
    assert env.unwrapped.dt == pytest.approx(0.002)
    assert env.action_space.shape == (25,)
    obs, info = env.reset(seed=0)
    assert obs.shape == (72,) and obs.dtype == np.float32
    # At rest on the cylinder (seated by reset's hold phase, so the pelvis may lean by a few mrad):
    # upright pelvis, the accelerometer reads +g up in the pelvis frame.
    assert obs[3] == pytest.approx(1.0, abs=1e-4)
    assert np.linalg.norm(obs[7:10]) == pytest.approx(9.81, abs=1e-4)
    assert obs[9] == pytest.approx(9.81, abs=1e-3)
    # Seated: the ankle F/T normal forces (sole z) already carry the robot's weight (65 kg).
    assert obs[62] + obs[68] == pytest.approx(65.0 * 9.81, rel=0.03)
    obs, reward, terminated, truncated, info = env.step(np.zeros(25, dtype=np.float32))
    assert obs.dtype == np.float32
    # The feet carry the robot: the two ankle F/T normal forces (sole z) are loaded.
    assert obs[62] + obs[68] > 100.0
    terms = [k for k in info if k.startswith("reward_")]
    assert sorted(terms) == sorted(
        ["reward_alive", "reward_upright", "reward_feet", "reward_rest", "reward_effort"]
    )
    assert reward == pytest.approx(sum(info[k] for k in terms), rel=1e-12, abs=1e-12)
    assert info["diverged"] is False
    assert gym.make(ENV, observe="privileged").reset(seed=0)[0].shape == (91,)


def test_same_seed_same_rollout():
    traces = []
    for _ in range(2):
        env = gym.make(ENV, sensor_noise=1.0, push_time=0.05).unwrapped
        obs, _ = env.reset(seed=5)
        trace = [obs]
        for k in range(100):
            obs, _, terminated, truncated, _ = env.step(np.full(25, 0.01 * np.sin(k), dtype=np.float32))
            trace.append(obs)
            if terminated or truncated:
                obs, _ = env.reset()
                trace.append(obs)
        traces.append(np.array(trace))
    np.testing.assert_array_equal(traces[0], traces[1])


@pytest.mark.parametrize(
    "kwargs,error,needle",
    [
        ({"feet": "skis"}, ValueError, "feet"),
        ({"cylinder_radius": -0.2}, ValueError, "cylinder_radius"),
        ({"cylinder_mass": 0.0}, ValueError, "cylinder_mass"),
        ({"push_direction": "up"}, ValueError, "push_direction"),
        ({"push_time": "later"}, ValueError, "push_time"),
        ({"control": "velocity"}, ValueError, "control"),
        ({"observe": "everything"}, ValueError, "observe"),
        ({"frame_skip": 0}, ValueError, "frame_skip"),
        ({"substeps": 0}, ValueError, "substeps"),
        ({"contact_frequency": -30.0}, ValueError, "contact_frequency"),
        ({"contact_damping_ratio": 0.0}, ValueError, "contact_damping_ratio"),
        ({"sensor_noise": -1.0}, ValueError, "sensor_noise"),
        ({"mass_scale": float("nan")}, ValueError, "mass_scale"),
        ({"settle_time": -0.1}, ValueError, "settle_time"),
        ({"settle_time": 5.0}, ValueError, "settle_time"),
        ({"wheels": 2}, ValueError, "known: feet"),
        ({"cylinder_radius": [0.3]}, TypeError, "cylinder_radius"),
    ],
)
def test_bad_kwargs_raise_naming_the_parameter(kwargs, error, needle):
    with pytest.raises(error, match=needle):
        gym.make(ENV, **kwargs)


@pytest.mark.parametrize(
    "action,needle",
    [(np.full(25, np.nan), r"action\[0\]"), (np.zeros(24), "shape"), (np.zeros((1, 25)), "shape")],
)
def test_bad_actions_raise_and_leave_the_env_usable(action, needle):
    env = gym.make(ENV).unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match=needle):
        env.step(action)
    env.step(np.zeros(25, dtype=np.float32))


def test_an_absurd_torque_diverges_into_a_truncation():
    env = gym.make(ENV, torque_limit_scale=1e9).unwrapped
    env.reset(seed=0)
    for _ in range(500):
        obs, reward, terminated, truncated, info = env.step(np.ones(25, dtype=np.float32))
        if terminated:
            pytest.fail("fell before diverging")
        if truncated:
            assert info["diverged"] is True
            assert np.all(np.isfinite(obs))
            with pytest.raises(ValueError, match="reset"):
                env.step(np.zeros(25))
            return
    pytest.fail("never diverged")


def test_render_returns_a_non_blank_frame():
    env = gym.make(ENV, render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    # Robot, cylinder and ground make a frame with many distinct colours, not a blank fill.
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 50
    # The robot (blue) is in the frame.
    blue = (frame[..., 2] > frame[..., 0] + 40) & (frame[..., 2] > 100)
    assert blue.sum() > 50
