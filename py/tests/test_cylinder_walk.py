"""gymnasium face of geta/CylinderWalk-v0: check_env, the command kwargs and their errors."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import geta

ENV = "geta/CylinderWalk-v0"


@pytest.mark.parametrize("kwargs", [{}, {"speed": 0.05, "feet": "flat", "observe": "privileged"}])
def test_check_env_passes(kwargs):
    env = gym.make(ENV, **kwargs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
    others = [w for w in caught if "infinity" not in str(w.message)]
    assert not others, [str(w.message) for w in others]


def test_spaces_info_and_time_limit():
    env = gym.make(ENV)
    assert env.spec.max_episode_steps == 20000
    assert env.action_space.shape == (25,)
    obs, info = env.reset(seed=0)
    assert obs.shape == (72,) and obs.dtype == np.float32
    assert info["steps"] == 0 and info["roll_per_step"] == 0.0
    obs, reward, terminated, truncated, info = env.step(np.zeros(25, dtype=np.float32))
    assert info["steps"] == 0
    terms = sum(info[k] for k in info if k.startswith("reward_"))
    assert reward == pytest.approx(terms)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"roll_per_step": 0.1, "speed": 0.2}, "speed"),
        ({"roll_per_step": 0.0}, "roll_per_step"),
        ({"speed": -1.0}, "speed"),
        ({"rest_weight": 1.0}, "rest_weight"),
    ],
)
def test_bad_kwargs_raise_value_error_naming_the_parameter(kwargs, name):
    with pytest.raises(ValueError, match=name):
        gym.make(ENV, **kwargs)


def test_static_walk_starts_by_shifting_toward_the_support_foot():
    env = gym.make(ENV)
    policy = geta.baselines.StaticWalk(env)
    obs, _ = env.reset(seed=0)
    for _ in range(600):
        action, _ = policy.predict(obs)
        assert action.shape == (25,) and action.dtype == np.float32
        obs, _, terminated, truncated, info = env.step(action)
        assert not (terminated or truncated)
    trace = policy.trace()
    # State b of the half step: the planned COM heads for the right (support) foot, y < 0.
    assert trace["phase"] == 1 and trace["steps"] == 0
    assert trace["reference_com"][1] < -0.01


@pytest.mark.parametrize(
    ("env_id", "kwargs", "match"),
    [
        ("geta/CylinderBalance-v0", {}, "CylinderWalk"),
        (ENV, {"speed": 0.05}, "roll_per_step"),
        (ENV, {"control": "torque"}, "position"),
    ],
)
def test_static_walk_rejects_what_it_cannot_walk(env_id, kwargs, match):
    with pytest.raises(ValueError, match=match):
        geta.baselines.StaticWalk(gym.make(env_id, **kwargs))


@pytest.mark.parametrize(
    ("settings", "match"), [({"gain": 1.0}, "shift_ratio"), ({"shift_time": 0.0}, "shift_time")]
)
def test_static_walk_settings_errors_name_the_key(settings, match):
    with pytest.raises(ValueError, match=match):
        geta.baselines.StaticWalk(gym.make(ENV), settings=settings)
