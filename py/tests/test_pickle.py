"""geta envs and vector envs pickle by recreating themselves from their id and kwargs, so they travel to
worker processes (gymnasium's AsyncVectorEnv, SB3's SubprocVecEnv, Ray)."""

import copy
import pickle
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

import gymnasium as gym
import numpy as np
from gymnasium.vector import AsyncVectorEnv, AutoresetMode, SyncVectorEnv

import geta  # noqa: F401

SAGITTAL = "geta/SagittalCylinder-v0"
FRONTAL = "geta/FrontalBalance-v0"


def episode(env, steps=60, seed=4):
    """Observations and rewards of a seeded run, as one flat array."""
    obs, _ = env.reset(seed=seed)
    out = [np.ravel(obs)]
    shape = env.action_space.shape
    for k in range(steps):
        obs, reward, terminated, truncated, _ = env.step(
            np.full(shape, 0.3 * np.sin(0.2 * k), dtype=np.float32)
        )
        out += [np.ravel(obs), np.ravel(reward)]
        if np.ndim(terminated) == 0 and (terminated or truncated):
            break  # a single env (vector envs reset themselves)
    return np.concatenate(out)


def test_single_envs_pickle_with_their_wrappers_and_kwargs():
    for env_id, kwargs in ((SAGITTAL, {"feet": "geta", "obs_noise": 0.02}), (FRONTAL, {"push_force": 50.0})):
        env = gym.make(env_id, max_episode_steps=30, **kwargs)
        for clone in (pickle.loads(pickle.dumps(env)), copy.deepcopy(env)):
            assert clone.spec.max_episode_steps == 30 and clone.unwrapped.geta_kwargs == kwargs
            np.testing.assert_array_equal(episode(clone), episode(env))


def make_geta_env():
    return gym.make(SAGITTAL, max_episode_steps=25, feet="geta")


def test_async_vector_env_of_geta_envs_equals_sync():
    # With "spawn", each env travels pickled into a fresh interpreter that has not imported geta.
    sync = SyncVectorEnv([make_geta_env] * 2, autoreset_mode=AutoresetMode.SAME_STEP)
    envs = [make_geta_env() for _ in range(2)]
    asyn = AsyncVectorEnv(
        [lambda e=e: e for e in envs], context="spawn", autoreset_mode=AutoresetMode.SAME_STEP
    )
    try:
        np.testing.assert_array_equal(episode(asyn), episode(sync))
    finally:
        asyn.close()


def test_vector_env_pickles_and_steps_in_another_process():
    env = gym.make_vec(
        SAGITTAL, 4, vectorization_mode="vector_entry_point", max_episode_steps=20, feet="geta"
    )
    clone = pickle.loads(pickle.dumps(env))
    assert clone.spec.id == SAGITTAL and clone.max_episode_steps == 20 and clone.num_envs == 4
    here = episode(env)
    np.testing.assert_array_equal(episode(clone), here)
    with ProcessPoolExecutor(1, mp_context=get_context("spawn")) as pool:
        there = pool.submit(episode, env).result()
    np.testing.assert_array_equal(there, here)
