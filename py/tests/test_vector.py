"""The batched vector env: equal to single envs stepped one by one, deterministic across threads."""

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import geta  # noqa: F401
from geta import _native

SAGITTAL = "geta/SagittalCylinder-v0"
CASES = [
    (SAGITTAL, {"feet": "flat", "obs_noise": 0.01}),
    (SAGITTAL, {"feet": "geta"}),
    ("geta/FrontalBalance-v0", {"push_force": 60.0}),
]
# Short episodes so that every run crosses several autoresets.
LIMIT = 120


def actions_for(space, k):
    n, d = space.shape
    return (0.4 * np.sin(0.37 * k + np.arange(n * d).reshape(n, d))).astype(np.float32)


def run(env, steps=400, seed=3):
    obs, info = env.reset(seed=seed)
    trace = [(obs.copy(), None, None, None)]
    finals = []
    for k in range(steps):
        obs, rew, term, trunc, info = env.step(actions_for(env.action_space, k))
        trace.append((obs.copy(), rew.copy(), term.copy(), trunc.copy()))
        if "final_obs" in info:
            finals.append((k, info["_final_obs"].copy(), np.stack(info["final_obs"][info["_final_obs"]])))
    return trace, finals


def assert_traces_equal(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        for u, v in zip(x, y, strict=True):
            if u is None:
                assert v is None
            else:
                np.testing.assert_array_equal(u, v)


@pytest.mark.parametrize("env_id,kwargs", CASES)
@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_vector_env_equals_sync_vector_env_of_single_envs(env_id, kwargs, mode):
    n = 5
    ours = gym.make_vec(
        env_id,
        n,
        vectorization_mode="vector_entry_point",
        max_episode_steps=LIMIT,
        autoreset_mode=mode,
        **kwargs,
    )
    ref = SyncVectorEnv(
        [lambda: gym.make(env_id, max_episode_steps=LIMIT, **kwargs) for _ in range(n)], autoreset_mode=mode
    )
    (t1, f1), (t2, f2) = run(ours), run(ref)
    assert_traces_equal(t1, t2)
    assert sum(int(x[2].sum() + x[3].sum()) for x in t1[1:]) > n, "the run should cross autoresets"
    assert len(f1) == len(f2)
    for (k1, m1, o1), (k2, m2, o2) in zip(f1, f2, strict=True):
        assert k1 == k2
        np.testing.assert_array_equal(m1, m2)
        np.testing.assert_array_equal(o1, o2)


def test_infos_match_sync_vector_env():
    n = 3
    ours = gym.make_vec(SAGITTAL, n, vectorization_mode="vector_entry_point")
    ref = SyncVectorEnv([lambda: gym.make(SAGITTAL) for _ in range(n)])
    for env in (ours, ref):
        env.reset(seed=0)
    a = np.zeros((n, 2), dtype=np.float32)
    _, _, _, _, i1 = ours.step(a)
    _, _, _, _, i2 = ref.step(a)
    assert set(i1) == set(i2)
    for key in i2:
        np.testing.assert_array_equal(i1[key], i2[key], err_msg=key)


@pytest.mark.skipif(_native.MAX_THREADS < 2, reason="needs 2 cores")
@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_one_and_two_threads_are_bit_identical(mode):
    kwargs = {"feet": "geta", "obs_noise": 0.02}
    traces = []
    for threads in (1, 2):
        env = gym.make_vec(
            SAGITTAL,
            16,
            vectorization_mode="vector_entry_point",
            num_threads=threads,
            max_episode_steps=LIMIT,
            autoreset_mode=mode,
            **kwargs,
        )
        assert env.num_threads == threads
        traces.append(run(env)[0])
    assert_traces_equal(*traces)


def test_metadata_spaces_and_zero_copy():
    env = gym.make_vec(SAGITTAL, 4, vectorization_mode="vector_entry_point", copy=False)
    assert env.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert env.observation_space.shape == (4, 8) and env.action_space.shape == (4, 2)
    obs1, _ = env.reset(seed=0)
    obs2, *_ = env.step(np.zeros((4, 2)))
    assert obs1 is obs2 and obs2.dtype == np.float32  # the same buffer, overwritten in place


def test_disabled_mode_resets_with_a_mask():
    env = gym.make_vec(
        SAGITTAL,
        2,
        vectorization_mode="vector_entry_point",
        autoreset_mode=AutoresetMode.DISABLED,
        max_episode_steps=5,
    )
    obs, _ = env.reset(seed=0)
    for _ in range(5):
        obs, _, term, trunc, _ = env.step(np.zeros((2, 2)))
    assert trunc.all()
    with pytest.raises(ValueError, match="reset_mask"):
        env.step(np.zeros((2, 2)))
    before = obs.copy()
    obs, _ = env.reset(options={"reset_mask": np.array([True, False])})
    np.testing.assert_array_equal(obs[1], before[1])
    assert not np.array_equal(obs[0], before[0])
    obs, _ = env.reset(options={"reset_mask": np.array([False, True])})
    env.step(np.zeros((2, 2)))


@pytest.mark.parametrize(
    "kwargs,error,needle",
    [
        ({"num_envs": 0}, ValueError, "num_envs"),
        ({"num_envs": -3}, ValueError, "num_envs"),
        ({"num_envs": 2, "num_threads": 0}, ValueError, "num_threads"),
        ({"num_envs": 2, "num_threads": 10_000}, ValueError, "num_threads"),
        ({"num_envs": 2, "num_threads": 1.5}, TypeError, "num_threads"),
        ({"num_envs": 2, "feet": "spiky"}, ValueError, "feet"),
    ],
)
def test_bad_sizes_are_clear_errors(kwargs, error, needle):
    n = kwargs.pop("num_envs")
    with pytest.raises(error, match=needle):
        gym.make_vec(SAGITTAL, n, vectorization_mode="vector_entry_point", **kwargs)


def test_bad_action_batches_leave_the_batch_untouched():
    env = gym.make_vec(SAGITTAL, 3, vectorization_mode="vector_entry_point")
    with pytest.raises(ValueError, match="reset"):
        env.step(np.zeros((3, 2)))
    obs, _ = env.reset(seed=0)
    for bad in (np.zeros((2, 2)), np.zeros((3, 3)), np.zeros(6)):
        with pytest.raises(ValueError, match="shape"):
            env.step(bad)
    nan = np.zeros((3, 2))
    nan[2, 1] = np.nan
    with pytest.raises(ValueError, match=r"actions\[2, 1\]"):
        env.step(nan)
    ref = gym.make_vec(SAGITTAL, 3, vectorization_mode="vector_entry_point")
    ref.reset(seed=0)
    np.testing.assert_array_equal(env.step(np.zeros((3, 2)))[0], ref.step(np.zeros((3, 2)))[0])


def test_vector_env_pickles_by_recreating_from_its_spec():
    env = gym.make_vec(SAGITTAL, 3, vectorization_mode="vector_entry_point", feet="geta")
    clone = pickle.loads(pickle.dumps(env))
    a, b = run(env, steps=50)[0], run(clone, steps=50)[0]
    assert_traces_equal(a, b)
