"""gymnasium face of geta/CylinderWalk-v0: check_env, the command kwargs and their errors."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import geta  # noqa: F401  (registers the envs)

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
