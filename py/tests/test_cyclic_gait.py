"""geta.baselines.CyclicGait (the gait optimizer (3.35)), CyclicGaitPolicy and geta/CyclicGait-v0."""

import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import geta  # noqa: F401  (registers the envs)
from geta.baselines import CyclicGait, CyclicGaitPolicy

ENV = "geta/CyclicGait-v0"


def test_optimize_finds_cyclic_states_at_the_chapter3_request():
    res = CyclicGait.optimize(period=0.5, speed=0.2, n_starts=6, seed=1)
    assert res.states.shape == (len(res), 8) and res.cost.shape == (len(res),)
    ok = res.success
    assert ok.sum() >= 3, res.cost
    assert np.all(res.cost[ok] < 1e-8)
    # ∫τ² dt is a positive quadratic form of the state.
    assert np.all(res.energy > 0)
    # The printed bounds hold: θ0 ∈ [-π/4, 0], |θ1| ≤ 0.15.
    x = res.states[ok]
    assert np.all((x[:, 0] >= -np.pi / 4 - 1e-9) & (x[:, 0] <= 1e-9))
    assert np.all(np.abs(x[:, 1]) <= 0.15 + 1e-9)
    assert res.gain.shape == (2, 8)


@pytest.mark.slow
def test_twenty_optimal_states_from_random_starts():
    # Must-show of issue 6 (the dissertation's Figs. 3.7-3.8): at least 20 starts reach E < 1e-8, and the
    # optima are a family spread over the sole angle θ0 + θ1, not one point.
    res = CyclicGait.optimize(period=0.5, speed=0.2, n_starts=30, seed=0)
    ok = res.success
    assert ok.sum() >= 20, res.cost
    assert np.all(res.cost[ok] < 1e-8)
    phi = res.states[ok, 0] + res.states[ok, 1]
    assert np.ptp(phi) > 0.1, phi
    assert np.all(res.energy[ok] > 0)


def test_an_unreachable_speed_raises():
    with pytest.raises(ValueError, match="infeasible"):
        CyclicGait.optimize(speed=20.0, n_starts=1)


@pytest.mark.parametrize(
    "kwargs,error,match",
    [
        ({"n_starts": 0}, ValueError, "n_starts"),
        ({"seed": -1}, ValueError, "seed"),
        ({"params": {"wheels": 2}}, ValueError, "unknown parameter"),
        ({"params": {"m2": -1.0}}, ValueError, "m2"),
        ({"params": [1, 2]}, TypeError, "params"),
        ({"method": "newton"}, ValueError, "method"),
        ({"hip_mass": "triple"}, ValueError, "hip_mass"),
        ({"period": -0.5}, ValueError, "period"),
    ],
)
def test_optimize_rejects_bad_arguments(kwargs, error, match):
    with pytest.raises(error, match=match):
        CyclicGait.optimize(**kwargs)


def test_check_env_passes():
    env = gym.make(ENV)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
    others = [w for w in caught if "infinity" not in str(w.message)]
    assert not others, [str(w.message) for w in others]
    obs, info = env.reset(seed=0)
    assert obs.shape == (17,) and obs.dtype == np.float32
    assert info["plan_cost"] < 1e-8
    assert env.spec.max_episode_steps == 25000


def test_same_seed_same_rollout_and_pickling():
    env = gym.make(ENV, sim_params={"m2": 70.0, "I2": 15.0}, torque_noise=0.2).unwrapped
    clone = pickle.loads(pickle.dumps(env))
    traces = []
    for e in (env, clone):
        obs, _ = e.reset(seed=5)
        trace = [obs]
        for _ in range(300):
            obs, *_ = e.step(np.zeros(5, dtype=np.float32))
            trace.append(obs)
        traces.append(np.array(trace))
    np.testing.assert_array_equal(traces[0], traces[1])
    # The noise is seeded: another seed gives another rollout.
    obs, _ = env.reset(seed=6)
    other = [obs] + [env.step(np.zeros(5, dtype=np.float32))[0] for _ in range(300)]
    assert not np.array_equal(traces[0], np.array(other))


@pytest.mark.parametrize(
    "kwargs,error,match",
    [
        ({"period": 0.501}, ValueError, "period"),
        ({"sim_params": {"wheels": 1}}, ValueError, "sim_params"),
        ({"sim_params": {"m2": -70.0}}, ValueError, "sim_m2"),
        ({"sim_params": 70.0}, TypeError, "sim_params"),
        ({"torque_noise": -0.1}, ValueError, "torque_noise"),
        ({"dynamics": "quantum"}, ValueError, "dynamics"),
        ({"speed": 20.0}, ValueError, "infeasible"),
        ({"legs": 3}, ValueError, "known: period"),
    ],
)
def test_bad_kwargs_name_the_problem(kwargs, error, match):
    with pytest.raises(error, match=match):
        gym.make(ENV, **kwargs)


def test_bad_actions_raise():
    env = gym.make(ENV).unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(2))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([0, 0, np.nan, 0, 0]))


def test_policy_walks_the_planned_gait():
    # The linearized plant is the planning model: each step rolls speed · period = 0.1 rad.
    env = gym.make(ENV, dynamics="linear")
    policy = CyclicGaitPolicy(env)
    obs, info = env.reset(seed=0)
    np.testing.assert_allclose(obs[:8], policy.planned_state, rtol=1e-6, atol=1e-7)
    for _ in range(10 * 250 + 1):
        action, _ = policy.predict(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        assert not (terminated or truncated), info
    assert info["cycles"] == 10
    assert info["mean_speed"] == pytest.approx(0.2, abs=1e-4)
    assert policy.fallbacks == 0
    with pytest.raises(ValueError, match="shape"):
        policy.predict(np.zeros(9, dtype=np.float32))
    with pytest.raises(TypeError, match="roll_feedback"):
        CyclicGaitPolicy(env, roll_feedback=1)


def test_vector_env_takes_sim_params_and_matches_single_envs():
    kwargs = {"sim_params": {"m2": 70.0, "I2": 15.0}, "torque_noise": 0.2}
    vec = gym.make_vec(ENV, num_envs=2, vectorization_mode="vector_entry_point", **kwargs)
    singles = [gym.make(ENV, **kwargs).unwrapped for _ in range(2)]
    obs, _ = vec.reset(seed=3)
    for i, env in enumerate(singles):
        np.testing.assert_array_equal(obs[i], env.reset(seed=3 + i)[0])
    policy = CyclicGaitPolicy(vec)
    for _ in range(260):  # past the first landing
        actions, _ = policy.predict(obs)
        obs, *_ = vec.step(actions)
        for i, env in enumerate(singles):
            np.testing.assert_array_equal(obs[i], env.step(actions[i])[0])
    vec.close()
