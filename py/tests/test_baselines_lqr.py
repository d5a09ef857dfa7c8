"""The LQR balance baseline against the dissertation's push-recovery claims (spec §6, chapter 2)."""

import gymnasium as gym
import numpy as np
import pytest

import geta
from geta.baselines import LQRBalance

SAGITTAL = "geta/SagittalCylinder-v0"


def test_flat_feet_recover_from_20n_100ms_at_a_random_time():
    env = gym.make(SAGITTAL, feet="flat", push_force=20.0, push_duration=0.1, push_time="random")
    result = geta.evaluate(LQRBalance(env), env, n_episodes=100, seed=0)
    assert result.success.sum() >= 99, result.success.sum()
    assert np.all(result.lengths[result.success] == 5000)


def test_geta_feet_recover_from_40n_100ms_and_bring_the_cylinder_to_rest():
    env = gym.make(SAGITTAL, feet="geta", push_force=40.0, push_duration=0.1)
    policy = LQRBalance(env)
    speeds = []
    for episode in range(100):
        obs, info = env.reset(seed=episode)
        pushed = False
        for step in range(5000):
            action, _ = policy.predict(obs, episode_start=np.array([step == 0]))
            obs, _, terminated, truncated, info = env.step(action)
            pushed |= info["push_force"] != 0.0
            assert not terminated, f"episode {episode} fell at step {step}"
            if truncated:
                break
        assert pushed
        speeds.append(abs(info["cylinder_speed"]))
    # "Freeze": the cylinder ends at rest (the push ends by 2.1 s; 8 s later it has settled).
    assert max(speeds) < 1e-3, max(speeds)


def test_a_push_beyond_the_limit_is_not_survived():
    # The test must be able to fail: far past the sweep's failure point the baseline falls.
    env = gym.make(SAGITTAL, feet="flat", push_force=80.0)
    result = geta.evaluate(LQRBalance(env), env, n_episodes=5, seed=0)
    assert result.success_rate == 0.0


def test_frontal_loop_recovers_and_centres_the_cop():
    env = gym.make("geta/FrontalBalance-v0", push_force=20.0)
    result = geta.evaluate(LQRBalance(env), env, n_episodes=20, seed=0)
    assert result.success_rate == 1.0
    _, _, _, _, info = env.step(np.zeros(1))
    assert abs(info["cop"]) < 1e-3


@pytest.mark.parametrize(
    "kwargs", [{"feet": "flat", "observe": "measured"}, {"feet": "geta", "obs_noise": 1e-3}]
)
def test_batched_policy_equals_one_policy_per_env(kwargs):
    n = 4
    venv = gym.make_vec(SAGITTAL, n, vectorization_mode="vector_entry_point", max_episode_steps=300, **kwargs)
    batched = LQRBalance(venv)
    singles = [gym.make(SAGITTAL, max_episode_steps=300, **kwargs) for _ in range(n)]
    policies = [LQRBalance(e) for e in singles]
    obs, _ = venv.reset(seed=7)
    single_obs = [e.reset(seed=7 + i)[0] for i, e in enumerate(singles)]
    start = np.ones(n, dtype=bool)
    for _ in range(250):
        actions, _ = batched.predict(obs, episode_start=start)
        expected = [p.predict(o)[0] for p, o in zip(policies, single_obs, strict=True)]
        np.testing.assert_array_equal(actions, np.stack(expected))
        obs, _, term, trunc, _ = venv.step(actions)
        single_obs = [e.step(a)[0] for e, a in zip(singles, actions, strict=True)]
        start = term | trunc
        assert not start.any()


def test_bad_inputs_are_clear_errors():
    env = gym.make(SAGITTAL)
    with pytest.raises(TypeError, match="geta env"):
        LQRBalance(gym.make("InvertedPendulum-v5"))
    with pytest.raises(ValueError, match="Q"):
        LQRBalance(env, Q=np.eye(3))
    with pytest.raises(ValueError, match="R"):
        LQRBalance(env, R=-np.eye(2))
    with pytest.raises(ValueError, match="observer"):
        LQRBalance(env, observer={"Qo": np.eye(8)})
    policy = LQRBalance(env)
    with pytest.raises(ValueError, match="obs"):
        policy.predict(np.zeros(5, dtype=np.float32))
    with pytest.raises(ValueError, match="finite"):
        policy.predict(np.full(8, np.nan, dtype=np.float32))


def test_gains_are_exposed():
    policy = LQRBalance(gym.make(SAGITTAL))
    assert policy.K.shape == (2, 8)
    assert policy.F.shape == (8, 4)
