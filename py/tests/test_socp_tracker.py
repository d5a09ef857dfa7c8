"""geta.baselines.SOCPTracker on geta/MocapTrack-v0: it keeps the robot up at the start of a clip, acts on
a vector env's whole batch exactly as on each env alone, and rejects envs and options it cannot drive."""

import gymnasium as gym
import numpy as np
import pytest

import geta


def test_the_tracker_keeps_the_robot_up_at_the_start_of_a_clip():
    env = gym.make("geta/MocapTrack-v0", clip="cmu_02_05", start="beginning")
    policy = geta.baselines.SOCPTracker(env)
    obs, _ = env.reset(seed=0)
    worst = 0.0
    for _ in range(200):
        action, _ = policy.predict(obs)
        assert action.shape == (25,) and action.dtype == np.float32 and np.all(np.abs(action) <= 1)
        obs, _, terminated, truncated, info = env.step(action)
        assert not terminated and not truncated
        worst = max(worst, info["joint_error"])
    assert worst < 0.15
    wrenches = policy.contact_wrenches()
    # Both feet planted: together they carry about the robot's weight (65 kg).
    assert wrenches.shape == (2, 6)
    assert 0.5 * 637.65 < wrenches[:, 2].sum() < 1.5 * 637.65


def test_a_batch_acts_like_its_envs_one_by_one():
    vec = gym.make_vec("geta/MocapTrack-v0", num_envs=2, vectorization_mode="vector_entry_point")
    batch = geta.baselines.SOCPTracker(vec)
    obs, _ = vec.reset(seed=5)
    actions, _ = batch.predict(obs)
    assert actions.shape == (2, 25)
    single = geta.baselines.SOCPTracker(gym.make("geta/MocapTrack-v0"))
    for i in range(2):
        np.testing.assert_array_equal(single.predict(obs[i])[0], actions[i])


def test_bad_envs_and_options_are_rejected():
    with pytest.raises(ValueError, match="MocapTrack"):
        geta.baselines.SOCPTracker(gym.make("geta/FrontalBalance-v0"))
    with pytest.raises(ValueError, match="solver"):
        geta.baselines.SOCPTracker(gym.make("geta/MocapTrack-v0"), solver="newton")
    with pytest.raises(ValueError, match="control"):
        geta.baselines.SOCPTracker(gym.make("geta/MocapTrack-v0", control="position"))
    policy = geta.baselines.SOCPTracker(gym.make("geta/MocapTrack-v0"))
    with pytest.raises(ValueError, match="row"):
        policy.predict(np.zeros((3, 126), dtype=np.float32))


def test_the_guarded_tracker_stands_through_a_whole_in_place_clip():
    # Issue 5's must-show, as far as it holds: CMU 02_05 (15.4 s) to its end with the fall guard, on the
    # balanced reference with the dissertation's norm (evals/reports/tracking.md). The closed loop is
    # chaotic (float32 observations alone move a fall by seconds), so it is judged over five floor
    # frictions: measured 5 of 5 to the end; without the guard the same tracker falls, at 14.2-15.2 s.
    runs = [
        geta.baselines.track_clip(clip="cmu_02_05", fall_guard=True, friction=f)
        for f in (0.8, 0.9, 1.0, 1.1, 1.2)
    ]
    ended = [not r["fell"] and r["time"][-1] >= r["clip_duration"] - 0.01 for r in runs]
    assert sum(ended) >= 4, [r["time"][-1] for r in runs]
    run = runs[0]
    assert run["guard_weight"].shape == run["time"].shape
    assert 0.0 < run["guard_weight"].mean() < 1.0
    unguarded = geta.baselines.track_clip(clip="cmu_02_05")
    assert unguarded["fell"] and unguarded["time"][-1] < run["clip_duration"] - 0.1
    with pytest.raises(ValueError, match="moment_weight"):
        geta.baselines.track_clip(clip="cmu_02_05", moment_weight=-1.0)


def test_softer_gains_track_an_in_place_clip_to_its_last_second_without_the_guard():
    # The same clip unguarded at PD gains 49 / 20 (the default 56 / 18 falls earlier). With the joint
    # stops the runs reach 15.2-15.4 s of the clip's 15.43 s, two of five to the end (4 of 5 before the
    # spherical joints had stops; evals/reports/tracking.md).
    runs = [
        geta.baselines.track_clip(clip="cmu_02_05", kp=49.0, kd=20.0, friction=f)
        for f in (0.8, 0.9, 1.0, 1.1, 1.2)
    ]
    reached = [r["time"][-1] / r["clip_duration"] for r in runs]
    ended = [not r["fell"] and r["time"][-1] >= r["clip_duration"] - 0.01 for r in runs]
    assert min(reached) >= 0.98, reached
    assert sum(ended) >= 2, reached
    with pytest.raises(ValueError, match="kp"):
        geta.baselines.track_clip(clip="cmu_02_05", kp=-1.0)
    with pytest.raises(ValueError, match="kd"):
        geta.baselines.SOCPTracker(gym.make("geta/MocapTrack-v0"), kd=float("nan"))


def test_the_stop_horizon_reaches_the_tracker_and_zero_is_the_unclipped_pd():
    # deepmimic_walk's references rest on joint stops (ankle yaws), so the clip changes the run.
    clipped = geta.baselines.track_clip(clip="deepmimic_walk")
    printed = geta.baselines.track_clip(clip="deepmimic_walk", stop_horizon=0.0)
    n = min(len(clipped["joint_error"]), len(printed["joint_error"]))
    assert np.any(clipped["joint_error"][:n] != printed["joint_error"][:n])
    for bad in (-0.1, float("nan")):
        with pytest.raises(ValueError, match="stop_horizon"):
            geta.baselines.track_clip(clip="deepmimic_walk", stop_horizon=bad)
        with pytest.raises(ValueError, match="stop_horizon"):
            geta.baselines.SOCPTracker(gym.make("geta/MocapTrack-v0"), stop_horizon=bad)


def test_the_guarded_policy_steps_as_track_clip_does():
    # SOCPTracker(fall_guard=True) is the policy face of track_clip's guarded run: on the same env from the
    # first frame its guard weights agree step for step, through the guard's first engagement (step 864).
    run = geta.baselines.track_clip(clip="cmu_02_05", fall_guard=True, moment_weight=0.2)
    env = gym.make("geta/MocapTrack-v0", clip="cmu_02_05", start="beginning")
    policy = geta.baselines.SOCPTracker(env, fall_guard=True, moment_weight=0.2)
    obs, _ = env.reset(seed=0)
    weights = []
    for _ in range(1000):
        action, _ = policy.predict(obs)
        weights.append(policy.guard_weight())
        obs, *_ = env.step(action)
    np.testing.assert_array_equal(weights, run["guard_weight"][:1000])
    assert max(weights) > 0.5
    with pytest.raises(TypeError, match="fall_guard"):
        geta.baselines.SOCPTracker(env, fall_guard=1)
    with pytest.raises(ValueError, match="moment_weight"):
        geta.baselines.SOCPTracker(env, moment_weight=-1.0)
    with pytest.raises(ValueError, match="num_envs"):
        policy.guard_weight(1)
