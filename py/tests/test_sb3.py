"""The stable-baselines3 adapter: the Rust batch behaves as SB3's DummyVecEnv of the single envs.

Needs the ``[train]`` extra (stable-baselines3, torch); skipped without it.
"""

import pickle

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3", reason="stable-baselines3 is in the [train] extra, not installed")

from stable_baselines3.common.env_checker import check_env  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv, VecMonitor  # noqa: E402

import geta  # noqa: E402, F401
from geta.sb3 import GetaSB3VecEnv, make_vec_env  # noqa: E402

SAGITTAL = "geta/SagittalCylinder-v0"
LIMIT = 60


def actions(k, n, d=2):
    # Small on the first envs (they run into the time limit), large on the last (they fall).
    amplitude = np.linspace(0.05, 0.3, n)[:, None]
    return (amplitude * np.sin(0.29 * k + np.arange(n * d).reshape(n, d))).astype(np.float32)


def rollout(venv, steps=200, seed=7):
    venv.seed(seed)
    out = [("reset", venv.reset())]
    for k in range(steps):
        venv.step_async(actions(k, venv.num_envs))
        obs, rew, done, infos = venv.step_wait()
        out.append((obs, rew, done, infos))
    return out


@pytest.mark.parametrize("env_id,kwargs", [(SAGITTAL, {"feet": "flat"}), ("geta/FrontalBalance-v0", {})])
def test_sb3_check_env_passes_on_the_single_env(env_id, kwargs):
    check_env(gym.make(env_id, **kwargs), warn=True)


def test_adapter_equals_dummy_vec_env_with_sb3_semantics():
    n, kwargs = 4, {"feet": "geta", "obs_noise": 0.01}
    ours = make_vec_env(SAGITTAL, n, monitor=False, max_episode_steps=LIMIT, **kwargs)
    ref = DummyVecEnv([lambda: gym.make(SAGITTAL, max_episode_steps=LIMIT, **kwargs) for _ in range(n)])
    assert isinstance(ours, VecEnv)
    a, b = rollout(ours), rollout(ref)
    ended = truncated = terminated = 0
    for (o1, *r1), (o2, *r2) in zip(a[1:], b[1:], strict=True):
        np.testing.assert_array_equal(o1, o2)
        rew1, done1, infos1 = r1
        rew2, done2, infos2 = r2
        np.testing.assert_array_equal(rew1, rew2)
        assert rew1.dtype == rew2.dtype
        np.testing.assert_array_equal(done1, done2)
        for i1, i2 in zip(infos1, infos2, strict=True):
            assert set(i1) == set(i2)
            for key in i2:
                np.testing.assert_array_equal(i1[key], i2[key], err_msg=key)
            if "terminal_observation" in i2:
                ended += 1
                truncated += i2["TimeLimit.truncated"]
                terminated += not i2["TimeLimit.truncated"]
    np.testing.assert_array_equal(a[0][1], b[0][1])
    assert truncated > 0 and terminated > 0, "the run should cross time limits and terminations"
    assert ended == truncated + terminated


def test_attributes_methods_and_seeding():
    venv = make_vec_env(SAGITTAL, 3, monitor=False, max_episode_steps=40)
    assert venv.get_attr("dt") == [0.002] * 3
    assert venv.get_attr("render_mode", indices=[1]) == [None]
    assert venv.env_method("get_wrapper_attr", "max_episode_steps") == [40] * 3
    assert venv.has_attr("elapsed_steps") and not venv.has_attr("no_such_thing")
    venv.set_attr("max_episode_steps", 5)
    assert venv.get_attr("max_episode_steps") == [5] * 3
    with pytest.raises(ValueError, match="whole Rust batch"):
        venv.set_attr("max_episode_steps", 5, indices=[0])
    with pytest.raises(AttributeError, match="get_wrapper_attr"):
        venv.env_method("render")
    assert venv.env_is_wrapped(gym.wrappers.TimeLimit) == [True] * 3
    assert venv.env_is_wrapped(gym.wrappers.RecordVideo) == [False] * 3
    assert venv.seed(3) == [3, 4, 5]
    first = venv.reset()
    venv.seed(3)
    np.testing.assert_array_equal(venv.reset(), first)
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((2, 2)))


def test_bad_sizes_are_clear_errors():
    with pytest.raises(ValueError, match="n_envs"):
        make_vec_env(SAGITTAL, 0)
    with pytest.raises(ValueError, match="num_threads"):
        make_vec_env(SAGITTAL, 2, num_threads=0)
    with pytest.raises(TypeError, match="n_envs"):
        make_vec_env(SAGITTAL, 2.5)


def test_adapter_pickles_by_recreating_from_its_arguments():
    venv = make_vec_env(SAGITTAL, 2, monitor=False, feet="geta", max_episode_steps=30)
    clone = pickle.loads(pickle.dumps(venv))
    assert isinstance(clone, GetaSB3VecEnv) and clone.get_attr("max_episode_steps") == [30, 30]
    for (o1, *_), (o2, *_) in zip(rollout(venv, 50), rollout(clone, 50), strict=True):
        np.testing.assert_array_equal(o1, o2)
    # SB3's own wrappers do not pickle (VecEnvWrapper keeps a mappingproxy); the geta batch inside does.
    monitored = make_vec_env(SAGITTAL, 2, feet="geta")
    assert isinstance(monitored, VecMonitor)
    inner = pickle.loads(pickle.dumps(monitored.venv))
    np.testing.assert_array_equal(VecMonitor(inner).reset().shape, (2, 6))


def test_subproc_vec_env_of_geta_envs_equals_the_adapter():
    # The envs travel to the worker processes pickled (EzPickle recreates them from their arguments).
    envs = [gym.make(SAGITTAL, max_episode_steps=LIMIT) for _ in range(2)]
    sub = SubprocVecEnv([lambda e=e: e for e in envs], start_method="spawn")
    try:
        a, b = (
            rollout(sub, 80),
            rollout(make_vec_env(SAGITTAL, 2, monitor=False, max_episode_steps=LIMIT), 80),
        )
    finally:
        sub.close()
    for (o1, *_), (o2, *_) in zip(a, b, strict=True):
        np.testing.assert_array_equal(o1, o2)


@pytest.mark.slow
def test_ppo_trains_through_the_adapter():
    from stable_baselines3 import PPO

    venv = make_vec_env(
        SAGITTAL,
        8,
        num_threads=2 if geta._native.MAX_THREADS >= 2 else 1,
        seed=0,
        max_episode_steps=200,
        push_force=60.0,
    )
    model = PPO("MlpPolicy", venv, n_steps=256, batch_size=256, n_epochs=2, seed=0, device="cpu")
    model.learn(total_timesteps=4096)
    assert model.num_timesteps >= 4096
    # VecMonitor saw whole episodes (time limits and falls) go through SB3's bookkeeping.
    assert len(model.ep_info_buffer) > 0
    assert all(0 < ep["l"] <= 200 for ep in model.ep_info_buffer)
    obs = venv.reset()
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (8, 2) and np.all(np.abs(action) <= 1.0)
