"""geta.baselines.FullBodyBalance on geta/CylinderBalance-v0 (rapier): the simulated robot is the reference.

The controller's internals are tested in Rust (baselines/tests/full_body_*.rs) against our own dynamics;
here it closes the loop on the env: it holds the robot on the free cylinder and recovers from the
dissertation's hip pushes (20 N flat, 40 N geta, 100 ms), a batch acts as the single envs do, and bad
input raises. The 100-seed figures are evals/eval_full_body_push.py's.

The position-mapping PID (2.30) holds geta feet through the push, and the torque mapping
(2.21)-(2.29) holds both feet. The other torque-controlled runs are strict xfails (geta's cylinder
keeps rocking above 0.01 rad/s, sensor noise topples it); they flip to failures the day they pass,
so the marks must then go.
"""

import gymnasium as gym
import numpy as np
import pytest

import geta  # noqa: F401  (registers the envs)
from geta.baselines import FullBodyBalance

ENV = "geta/CylinderBalance-v0"
NJ = 25


def run_batch(num_envs: int, seconds: float, seed: int = 0, **kwargs):
    """Runs a vector env under one batched policy until every env ended once or ``seconds`` passed.

    Returns per env: survived (no termination, no divergence), max pelvis tilt and the largest cylinder
    roll rate over the last second.
    """
    steps = int(round(seconds / 0.002))
    venv = gym.make_vec(
        ENV, num_envs, vectorization_mode="vector_entry_point", max_episode_steps=steps, **kwargs
    )
    policy = FullBodyBalance(venv)
    obs, _ = venv.reset(seed=seed)
    alive = np.ones(num_envs, dtype=bool)
    survived = np.zeros(num_envs, dtype=bool)
    tilt = np.zeros(num_envs)
    late_speed = np.zeros(num_envs)
    start = np.ones(num_envs, dtype=bool)
    for step in range(steps):
        action, _ = policy.predict(obs, episode_start=start)
        start[:] = False
        obs, _, terminated, truncated, info = venv.step(action)
        tilt = np.where(alive, np.maximum(tilt, info["tilt"]), tilt)
        if step >= steps - 500:
            late_speed = np.where(alive, np.maximum(late_speed, np.abs(info["cylinder_speed"])), late_speed)
        ended = alive & (terminated | truncated)
        survived |= ended & ~terminated & ~info["diverged"].astype(bool)
        alive &= ~ended
        if not alive.any():
            break
    venv.close()
    return survived, tilt, late_speed


@pytest.mark.parametrize(("feet", "force"), [("flat", 20.0), ("geta", 40.0)])
def test_recovers_from_the_papers_hip_push(feet, force):
    survived, tilt, late_speed = run_batch(2, 4.0, feet=feet, push_force=force, push_time=1.0)
    assert survived.all(), f"{feet} {force} N: survived {survived}, max tilt {tilt}"
    # Upright after the push: the pelvis stays well inside the fall angle (0.8 rad).
    assert tilt.max() < 0.3, tilt


def test_position_control_recovers_geta_feet_from_a_40_newton_push():
    survived, tilt, _ = run_batch(2, 4.0, feet="geta", control="position", push_force=40.0, push_time=1.0)
    assert survived.all(), f"max tilt {tilt}"
    assert tilt.max() < 0.3, tilt


def test_a_batch_acts_as_one_policy_per_env():
    n, kwargs = 2, {"feet": "geta", "push_force": 40.0, "push_time": 0.1}
    venv = gym.make_vec(ENV, n, vectorization_mode="vector_entry_point", **kwargs)
    batched = FullBodyBalance(venv)
    singles = [gym.make(ENV, **kwargs) for _ in range(n)]
    policies = [FullBodyBalance(e) for e in singles]
    obs, _ = venv.reset(seed=3)
    single_obs = [e.reset(seed=3 + i)[0] for i, e in enumerate(singles)]
    for _ in range(150):
        actions, _ = batched.predict(obs)
        assert actions.shape == (n, NJ) and actions.dtype == np.float32
        for i in range(n):
            a, _ = policies[i].predict(single_obs[i])
            np.testing.assert_array_equal(actions[i], a)
            single_obs[i] = singles[i].step(a)[0]
        obs = venv.step(actions)[0]


def test_the_env_kwargs_set_the_model():
    policy = FullBodyBalance(gym.make(ENV, feet="geta", cylinder_radius=0.3, cylinder_mass=100.0))
    m = policy.models
    assert m["r0"] == 0.3 and m["m0"] == 100.0
    assert m["I0"] == pytest.approx(0.5 * 100.0 * 0.3**2)
    assert m["a_t"] == pytest.approx(0.095) and m["h_t"] == pytest.approx(0.105)
    assert "a_t" not in FullBodyBalance(gym.make(ENV)).models
    privileged = FullBodyBalance(gym.make(ENV, observe="privileged"))
    obs, _ = gym.make(ENV, observe="privileged").reset(seed=0)
    action, state = privileged.predict(obs)
    assert state is None and action.shape == (NJ,) and np.all(np.abs(action) <= 1.0)


def test_the_estimator_assumes_the_envs_sensor_noise():
    # Its IMU fusion and pitch-bias estimate run only when told the sensors are noisy, and the env
    # kwarg tells it unless the config says otherwise.
    env = gym.make(ENV, feet="geta", sensor_noise=1.0)
    policies = [
        FullBodyBalance(env),
        FullBodyBalance(env, config={"sensor_noise": 1.0}),
        FullBodyBalance(env, config={"sensor_noise": 0.0}),
    ]
    obs, _ = env.reset(seed=2)
    differs = False
    for step in range(50):
        actions = [p.predict(obs, episode_start=np.array([step == 0]))[0] for p in policies]
        np.testing.assert_array_equal(actions[0], actions[1])
        differs |= not np.array_equal(actions[0], actions[2])
        obs = env.step(actions[0])[0]
    assert differs


def test_bad_input_raises_errors_that_name_the_problem():
    with pytest.raises(ValueError, match="CylinderBalance"):
        FullBodyBalance(gym.make("geta/SagittalCylinder-v0"))
    with pytest.raises(TypeError, match="geta env"):
        FullBodyBalance(object())
    with pytest.raises(ValueError, match="kp_joint"):
        FullBodyBalance(gym.make(ENV), config={"w_posture": 1.0})
    with pytest.raises(ValueError, match="kd_joint"):
        FullBodyBalance(gym.make(ENV), config={"kd_joint": "stiff"})
    with pytest.raises(ValueError, match="dt"):
        FullBodyBalance(gym.make(ENV), config={"dt": -1.0})
    policy = FullBodyBalance(gym.make(ENV))
    obs = gym.make(ENV).reset(seed=0)[0]
    with pytest.raises(ValueError, match="row"):
        policy.predict(np.stack([obs, obs]))
    with pytest.raises(ValueError, match=r"\(1, 72\)"):
        policy.predict(np.zeros(73, dtype=np.float32))
    with pytest.raises(ValueError, match="episode_start"):
        policy.predict(obs, episode_start=[True, False])
    bad = obs.copy()
    bad[20] = np.nan
    with pytest.raises(ValueError, match="finite"):
        policy.predict(bad)


@pytest.mark.slow
@pytest.mark.parametrize(("feet", "force"), [("flat", 20.0), ("geta", 40.0)])
def test_balances_20_s_after_the_push(feet, force):
    survived, tilt, late_speed = run_batch(2, 20.0, feet=feet, push_force=force)
    assert survived.all(), f"max tilt {tilt}"
    if feet == "geta":
        assert late_speed.max() < 0.01, late_speed


@pytest.mark.slow
def test_position_control_balances_geta_feet_20_s_after_a_40_newton_push():
    # Survival only: the cylinder keeps rocking above 0.01 rad/s (evals/reports/full_body_push.md).
    survived, tilt, _ = run_batch(2, 20.0, feet="geta", control="position", push_force=40.0)
    assert survived.all(), f"max tilt {tilt}"


GETA_SEED_0_FALLS = pytest.mark.xfail(
    strict=True,
    reason="geta's episode 0 falls at 2.6 s: its IMU pitch bias (0.0105 rad, 2.1 sigma) rolls the "
    "cylinder 0.2 m before the bias state has learnt it",
)


@pytest.mark.slow
@pytest.mark.parametrize("feet", ["flat", pytest.param("geta", marks=GETA_SEED_0_FALLS)])
def test_balances_60_s_with_default_sensor_noise(feet):
    # Episodes 0 and 1 of the batch; not every episode holds yet (torque, seeds 0-29 of the Rust
    # loop: flat 22/30, geta 29/30, evals/reports/full_body_push.md).
    survived, tilt, _ = run_batch(2, 60.0, feet=feet, push_force=0.0, sensor_noise=1.0)
    assert survived.all(), f"max tilt {tilt}"
