"""gymnasium conventions and bad-input errors of the simplified-model envs."""

import pickle
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import geta  # noqa: F401  (registers the envs)

SAGITTAL = "geta/SagittalCylinder-v0"
FRONTAL = "geta/FrontalBalance-v0"
VARIANTS = [
    (SAGITTAL, {"feet": "flat"}),
    (SAGITTAL, {"feet": "geta"}),
    (SAGITTAL, {"feet": "flat", "observe": "measured"}),
    (SAGITTAL, {"feet": "geta", "observe": "measured", "obs_noise": 0.01}),
    (FRONTAL, {}),
    (FRONTAL, {"observe": "measured"}),
]


@pytest.mark.parametrize("env_id,kwargs", VARIANTS)
def test_check_env_passes(env_id, kwargs):
    env = gym.make(env_id, **kwargs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
    # The only warnings allowed are gymnasium's heuristic about unbounded Box observations,
    # which its own MuJoCo envs trigger too.
    others = [w for w in caught if "infinity" not in str(w.message)]
    assert not others, [str(w.message) for w in others]


@pytest.mark.parametrize("env_id,kwargs", VARIANTS)
def test_observations_are_float32_and_info_has_each_reward_term(env_id, kwargs):
    env = gym.make(env_id, **kwargs)
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs.shape == env.observation_space.shape
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert obs.dtype == np.float32
    terms = [k for k in info if k.startswith("reward_")]
    assert len(terms) == 4
    assert reward == pytest.approx(sum(info[k] for k in terms), rel=1e-12, abs=1e-12)
    assert info["diverged"] is False


def test_make_without_importing_geta_first():
    code = (
        "import gymnasium as gym, sys\n"
        "assert 'geta' not in sys.modules\n"
        "env = gym.make('geta:geta/SagittalCylinder-v0')\n"
        "obs, _ = env.reset(seed=0)\n"
        "print(obs.shape)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "(8,)"


def test_time_limit_is_ten_seconds():
    env = gym.make(SAGITTAL)
    assert env.spec.max_episode_steps == 5000
    assert env.unwrapped.dt == pytest.approx(0.002)


def test_same_seed_same_rollout_and_pickling():
    env = gym.make(SAGITTAL, feet="geta", obs_noise=0.01)
    clone = pickle.loads(pickle.dumps(env.unwrapped))
    traces = []
    for e in (env.unwrapped, clone):
        obs, _ = e.reset(seed=11)
        trace = [obs]
        for k in range(200):
            obs, *_ = e.step(np.array([0.01 * np.sin(k), 0.0], dtype=np.float32))
            trace.append(obs)
        traces.append(np.array(trace))
    np.testing.assert_array_equal(traces[0], traces[1])


@pytest.mark.parametrize(
    "kwargs,needle",
    [
        ({"feet": "spiky"}, "feet"),
        ({"radius": 0.0}, "radius"),
        ({"m0": -1.0}, "m0"),
        ({"m2": float("nan")}, "m2"),
        ({"I1": 0}, "I1"),
        ({"observe": "all"}, "observe"),
        ({"wheels": 2}, "known: feet"),
        ({"push_time": "later"}, "push_time"),
    ],
)
def test_bad_kwargs_raise_value_error_naming_the_parameter(kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        gym.make(SAGITTAL, **kwargs)


def test_non_scalar_kwarg_is_a_type_error():
    with pytest.raises(TypeError, match="radius"):
        gym.make(SAGITTAL, radius=[0.5])


@pytest.mark.parametrize(
    "action,error,needle",
    [
        ([np.nan, 0.0], ValueError, r"action\[0\]"),
        ([0.0, np.inf], ValueError, r"action\[1\]"),
        ([0.0], ValueError, "shape"),
        ([[0.0, 0.0]], ValueError, "shape"),
        (np.zeros(3), ValueError, "shape"),
    ],
)
def test_bad_actions_raise_and_leave_the_env_usable(action, error, needle):
    env = gym.make(SAGITTAL).unwrapped
    env.reset(seed=0)
    with pytest.raises(error, match=needle):
        env.step(action)
    env.step(np.zeros(2, dtype=np.float32))


def test_step_before_reset_is_an_error():
    env = gym.make(FRONTAL).unwrapped
    with pytest.raises(ValueError, match="reset"):
        env.step(np.zeros(1))


def test_divergence_truncates_with_a_flag():
    env = gym.make(
        SAGITTAL, dt=0.2, fall_angle=1e9, max_leg_travel=1e9, toe_length=1e9, heel_length=1e9
    ).unwrapped
    env.reset(seed=1)
    for _ in range(1000):
        obs, reward, terminated, truncated, info = env.step(np.array([1.0, -1.0]))
        if truncated:
            assert info["diverged"] is True
            assert np.all(np.isfinite(obs))
            with pytest.raises(ValueError, match="reset"):
                env.step(np.zeros(2))
            return
        if terminated:
            env.reset()
    pytest.fail("never diverged")
