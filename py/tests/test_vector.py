"""The batched vector env: equal to single envs stepped one by one, deterministic across threads."""

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import geta  # noqa: F401
from geta import _native
from geta._registration import ENVS

SAGITTAL = "geta/SagittalCylinder-v0"
# Every registered env id (new envs join by themselves), some in more than one configuration.
VARIANTS = {
    SAGITTAL: [{"feet": "flat", "obs_noise": 0.01}, {"feet": "geta"}],
    "geta/FrontalBalance-v0": [{"push_force": 60.0}],
    "geta/CylinderBalance-v0": [{"sensor_noise": 1.0}],
}
CASES = [(env_id, kwargs) for env_id in ENVS for kwargs in VARIANTS.get(env_id, [{}])]
# Short episodes so that every run crosses several autoresets.
LIMIT = 60


def actions_for(space, k):
    n, d = space.shape
    return (0.4 * np.sin(0.37 * k + np.arange(n * d).reshape(n, d))).astype(np.float32)


def run(env, steps=200, seed=3, infos=None):
    obs, info = env.reset(seed=seed)
    trace = [(obs.copy(), None, None, None)]
    finals = []
    if infos is not None:
        infos.append(info)
    for k in range(steps):
        obs, rew, term, trunc, info = env.step(actions_for(env.action_space, k))
        trace.append((obs.copy(), rew.copy(), term.copy(), trunc.copy()))
        if infos is not None:
            infos.append(info)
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
    i1, i2 = [], []
    (t1, f1), (t2, f2) = run(ours, infos=i1), run(ref, infos=i2)
    assert_traces_equal(t1, t2)
    # Every info dict too, final_info included, with gymnasium's own comparison.
    for k, (a, b) in enumerate(zip(i1, i2, strict=True)):
        assert data_equivalence(a, b, exact=True), f"infos differ at step {k}: {set(a) ^ set(b)}"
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
@pytest.mark.parametrize("env_id,kwargs", CASES)
@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_one_and_two_threads_are_bit_identical(env_id, kwargs, mode):
    traces = []
    for threads in (1, 2):
        env = gym.make_vec(
            env_id,
            8,
            vectorization_mode="vector_entry_point",
            num_threads=threads,
            max_episode_steps=LIMIT,
            autoreset_mode=mode,
            **kwargs,
        )
        assert env.num_threads == threads
        traces.append(run(env)[0])
        # A reset with the same seed after a rollout starts the same episodes again.
        np.testing.assert_array_equal(env.reset(seed=3)[0], traces[-1][0][0])
    assert_traces_equal(*traces)


def test_metadata_spaces_and_zero_copy():
    env = gym.make_vec(SAGITTAL, 4, vectorization_mode="vector_entry_point", copy=False)
    assert env.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert env.observation_space.shape == (4, 8) and env.action_space.shape == (4, 2)
    obs1, _ = env.reset(seed=0)
    obs2, *_, info2 = env.step(np.zeros((4, 2)))
    assert obs1 is obs2 and obs2.dtype == np.float32  # the same buffer, overwritten in place
    # The info arrays are views of the info buffer, equal to what a copying batch returns.
    ref = gym.make_vec(SAGITTAL, 4, vectorization_mode="vector_entry_point")
    ref.reset(seed=0)
    assert data_equivalence(info2, ref.step(np.zeros((4, 2)))[4], exact=True)
    _, *_, info3 = env.step(np.zeros((4, 2)))
    assert np.shares_memory(info2["time"], info3["time"])


def test_actions_of_any_float_layout_step_the_same():
    # float64, float32 (widened in Rust), a transposed (non-contiguous) view, a list; ints convert.
    base = (0.25 * np.arange(8).reshape(4, 2) - 0.9).astype(np.float32)
    layouts = [base.astype(np.float64), base, np.ascontiguousarray(base.T).T, base.tolist()]
    signs = np.sign(base).astype(np.int64)
    results = []
    for actions in [*layouts, signs, signs.astype(np.float64)]:
        env = gym.make_vec(SAGITTAL, 4, vectorization_mode="vector_entry_point")
        env.reset(seed=1)
        results.append(env.step(actions)[0])
    for r in results[1:4]:
        np.testing.assert_array_equal(r, results[0])
    np.testing.assert_array_equal(results[4], results[5])
    assert not np.array_equal(results[0], results[4])
    with pytest.raises(TypeError, match="float64 or float32"):
        env._native.step(signs)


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


@pytest.mark.parametrize("env_id", list(ENVS))
@pytest.mark.parametrize(
    "kwargs,error,needle",
    [
        ({"num_envs": 0}, ValueError, "num_envs"),
        ({"num_envs": -3}, ValueError, "num_envs"),
        ({"num_envs": 2, "num_threads": 0}, ValueError, "num_threads"),
        ({"num_envs": 2, "num_threads": 10_000}, ValueError, "num_threads"),
        ({"num_envs": 2, "num_threads": _native.MAX_THREADS + 1}, ValueError, "num_threads"),
        ({"num_envs": 2, "num_threads": 1.5}, TypeError, "num_threads"),
        ({"num_envs": 2, "num_threads": -1}, ValueError, "num_threads"),
        ({"num_envs": 2.0}, TypeError, "num_envs"),
        ({"num_envs": 2, "no_such_kwarg": 1.0}, ValueError, "no_such_kwarg"),
    ],
)
def test_bad_sizes_are_clear_errors(env_id, kwargs, error, needle):
    kwargs = dict(kwargs)
    n = kwargs.pop("num_envs")
    with pytest.raises(error, match=needle):
        gym.make_vec(env_id, n, vectorization_mode="vector_entry_point", **kwargs)


def test_a_bad_kwarg_value_names_the_kwarg():
    with pytest.raises(ValueError, match="feet"):
        gym.make_vec(SAGITTAL, 2, vectorization_mode="vector_entry_point", feet="spiky")


@pytest.mark.parametrize("env_id", list(ENVS))
def test_bad_action_batches_leave_the_batch_untouched(env_id):
    env = gym.make_vec(env_id, 3, vectorization_mode="vector_entry_point")
    d = env.single_action_space.shape[0]
    with pytest.raises(ValueError, match="reset"):
        env.step(np.zeros((3, d)))
    env.reset(seed=0)
    for bad in (np.zeros((2, d)), np.zeros((3, d + 1)), np.zeros(3 * d), np.zeros((4, d))):
        with pytest.raises(ValueError, match="shape"):
            env.step(bad)
    nan = np.zeros((3, d))
    nan[2, d - 1] = np.nan
    with pytest.raises(ValueError, match=rf"actions\[2, {d - 1}\]"):
        env.step(nan)
    ref = gym.make_vec(env_id, 3, vectorization_mode="vector_entry_point")
    ref.reset(seed=0)
    np.testing.assert_array_equal(env.step(np.zeros((3, d)))[0], ref.step(np.zeros((3, d)))[0])


def test_vector_env_pickles_by_recreating_from_its_spec():
    env = gym.make_vec(SAGITTAL, 3, vectorization_mode="vector_entry_point", feet="geta")
    clone = pickle.loads(pickle.dumps(env))
    a, b = run(env, steps=50)[0], run(clone, steps=50)[0]
    assert_traces_equal(a, b)


def test_a_list_of_seeds_seeds_each_env_as_sync_vector_env():
    n = 3
    ours = gym.make_vec(SAGITTAL, n, vectorization_mode="vector_entry_point", obs_noise=0.01)
    ref = SyncVectorEnv([lambda: gym.make(SAGITTAL, obs_noise=0.01) for _ in range(n)])
    seeds = [11, 4, 11]
    o1, _ = ours.reset(seed=seeds)
    o2, _ = ref.reset(seed=seeds)
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(o1[0], o1[2])  # equal seeds, equal episodes
    assert not np.array_equal(o1[0], o1[1])
    # None entries continue that env's stream, in both.
    o1, _ = ours.reset(seed=[None, 5, None])
    o2, _ = ref.reset(seed=[None, 5, None])
    np.testing.assert_array_equal(o1, o2)
    with pytest.raises(ValueError, match="3 entries"):
        ours.reset(seed=[1, 2])
    with pytest.raises(TypeError, match="seed"):
        ours.reset(seed=-1)


def test_masked_reset_infos_name_only_the_reset_envs():
    n = 3
    mode = AutoresetMode.DISABLED
    ours = gym.make_vec(
        SAGITTAL, n, vectorization_mode="vector_entry_point", autoreset_mode=mode, max_episode_steps=4
    )
    ref = SyncVectorEnv(
        [lambda: gym.make(SAGITTAL, max_episode_steps=4) for _ in range(n)], autoreset_mode=mode
    )
    for env in (ours, ref):
        env.reset(seed=1)
        for _ in range(4):
            env.step(np.zeros((n, 2), dtype=np.float32))
    mask = np.array([False, True, False])
    (o1, i1), (o2, i2) = ours.reset(options={"reset_mask": mask}), ref.reset(options={"reset_mask": mask})
    np.testing.assert_array_equal(o1, o2)
    assert data_equivalence(i1, i2, exact=True)
    with pytest.raises(TypeError, match="bool"):
        ours.reset(options={"reset_mask": np.array([0, 1, 0])})


def test_get_attr_and_call_match_sync_vector_env():
    n = 2
    ours = gym.make_vec(
        SAGITTAL, n, vectorization_mode="vector_entry_point", max_episode_steps=50, feet="geta"
    )
    ref = SyncVectorEnv([lambda: gym.make(SAGITTAL, max_episode_steps=50, feet="geta") for _ in range(n)])
    for name in ("dt", "render_mode", "observation_space", "action_space", "geta_kwargs"):
        assert ours.get_attr(name) == ref.get_attr(name), name
        assert ours.call(name) == ref.call(name), name
    assert ours.get_attr("max_episode_steps") == (50, 50)
    assert ours.get_attr("env_id") == (SAGITTAL, SAGITTAL)
    assert all(s.id == SAGITTAL for s in ours.get_attr("spec"))
    for env in (ours, ref):
        env.reset(seed=0)
        for _ in range(7):
            env.step(np.zeros((n, 2), dtype=np.float32))
    assert ours.get_attr("elapsed_steps") == ref.get_attr("_elapsed_steps") == (7, 7)
    with pytest.raises(AttributeError, match="elapsed_steps"):
        ours.get_attr("no_such_thing")
    with pytest.raises(TypeError, match="without arguments"):
        ours.call("dt", 1)


def test_set_attr_changes_the_time_limit_of_the_batch():
    env = gym.make_vec(SAGITTAL, 2, vectorization_mode="vector_entry_point", max_episode_steps=100)
    env.set_attr("max_episode_steps", 6)
    assert env.get_attr("max_episode_steps") == (6, 6)
    env.reset(seed=0)
    truncs = [env.step(np.zeros((2, 2)))[3].copy() for _ in range(6)]
    assert not np.any(truncs[:5]) and truncs[5].all()
    env.set_attr("max_episode_steps", [9, 9])
    assert env.max_episode_steps == 9
    env.set_attr("max_episode_steps", None)
    assert env.max_episode_steps is None
    with pytest.raises(ValueError, match="one value for the whole batch"):
        env.set_attr("max_episode_steps", [3, 4])
    with pytest.raises(ValueError, match="max_episode_steps"):
        env.set_attr("max_episode_steps", 0)
    with pytest.raises(AttributeError, match="max_episode_steps"):
        env.set_attr("dt", 0.1)


def test_metadata_declares_the_autoreset_mode():
    for mode in AutoresetMode:
        env = gym.make_vec(SAGITTAL, 2, vectorization_mode="vector_entry_point", autoreset_mode=mode)
        assert env.metadata["autoreset_mode"] == mode
        assert env.metadata["render_fps"] == 500
    with pytest.raises(ValueError, match="autoreset_mode"):
        gym.make_vec(SAGITTAL, 2, vectorization_mode="vector_entry_point", autoreset_mode="sometimes")
