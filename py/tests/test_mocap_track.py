"""gymnasium face of geta/MocapTrack-v0: check_env, reference state initialization, errors, rendering."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import geta  # noqa: F401  (registers the envs)

ENV = "geta/MocapTrack-v0"


@pytest.mark.parametrize(
    "kwargs",
    [{}, {"clip": "deepmimic_walk", "observe": "sensors", "control": "position", "future_frames": 0}],
)
def test_check_env_passes(kwargs):
    env = gym.make(ENV, **kwargs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
    others = [w for w in caught if "infinity" not in str(w.message)]
    assert not others, [str(w.message) for w in others]


def test_a_reset_starts_on_the_reference_and_tracks_it_for_a_step():
    env = gym.make(ENV, clip="deepmimic_punch", start="beginning")
    obs, info = env.reset(seed=0)
    assert obs.shape == (61 + 1 + 2 * 32,) and obs.dtype == np.float32
    assert info["reference_time"] == 0.0 and info["pose_error"] < 1e-9
    _, reward, terminated, truncated, info = env.step(np.zeros(25, dtype=np.float32))
    terms = sum(info[k] for k in info if k.startswith("reward_"))
    assert reward == pytest.approx(terms)
    # One 2 ms step from the reference state: still close to it.
    assert reward > 0.5 and not terminated and not truncated
    assert info["reference_time"] == pytest.approx(0.002)


def test_bad_kwargs_raise_value_errors_naming_them(tmp_path):
    with pytest.raises(ValueError, match="start"):
        gym.make(ENV, start="middle")
    with pytest.raises(ValueError, match="cmu_02_05"):
        gym.make(ENV, clip="no_such_clip")
    broken = tmp_path / "broken.bvh"
    broken.write_text(
        "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n"
        "  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
        "  End Site\n  {\n    OFFSET 0 1 0\n  }\n}\nMOTION\nFrames: 1\nFrame Time: 0.01\n0 0 0 0 zero 0\n"
    )
    with pytest.raises(ValueError, match=r"broken\.bvh:14"):
        gym.make(ENV, clip=str(broken))


def test_rgb_array_frames_show_the_robot_and_its_reference_ghost():
    env = gym.make(ENV, clip="cmu_02_05", start="beginning", render_mode="rgb_array", width=96, height=96)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (96, 96, 3) and frame.dtype == np.uint8
    assert frame.std() > 5.0


def test_the_balance_filter_brings_the_demanded_cop_into_the_support_and_the_env_tracks_it():
    motion = geta.mocap.load("cmu_02_05")
    raw, balanced = motion.retarget("geta", balance=False), motion.retarget("geta")
    d_raw, d = raw.demands(), balanced.demands()
    assert d["com"].shape == (raw.num_frames, 3) and d["cop"].shape == (raw.num_frames, 2)
    # A standing clip needs the ground's push in every frame; about its weight on average.
    assert np.isfinite(d["cop"]).all() and 0.95 < d["normal_force"].mean() < 1.05
    # Rust's test pins 301 frames outside before the filter and 10 after.
    assert (d_raw["distance"] > 0).sum() > 250
    assert (d["distance"] > 0).sum() < 20
    env = gym.make(ENV, clip="cmu_02_05", start="beginning")
    obs, _ = env.reset(seed=0)
    np.testing.assert_allclose(obs[:30], balanced.frames()[0][0, 2:], atol=1e-6)
    raw_env = gym.make(ENV, clip="cmu_02_05", start="beginning", balance_reference=False)
    raw_obs, _ = raw_env.reset(seed=0)
    np.testing.assert_allclose(raw_obs[:30], raw.frames()[0][0, 2:], atol=1e-6)
    with pytest.raises(ValueError, match="support_height"):
        balanced.demands(support_height=-1.0)
    with pytest.raises(ValueError, match="balance_reference"):
        gym.make(ENV, balance_reference="yes")


def test_a_retargeted_reference_matches_the_env_and_names_missing_links(tmp_path):
    reference = geta.mocap.load("deepmimic_walk").retarget("geta")
    q, v, a = reference.frames()
    assert q.shape == (reference.num_frames, 32) and v.shape == a.shape == (reference.num_frames, 31)
    assert reference.duration == pytest.approx((reference.num_frames - 1) * reference.frame_time)
    q0, v0, _ = reference.sample(0.0)
    np.testing.assert_allclose(q0, q[0])
    assert set(reference.contacts(0.0)) <= {0, 1, 2, 3}
    env = gym.make(ENV, clip="deepmimic_walk", start="beginning")
    obs, _ = env.reset(seed=0)
    np.testing.assert_allclose(obs[:30], q0[2:], atol=1e-6)
    with pytest.raises(ValueError, match="robot"):
        geta.mocap.load("deepmimic_walk").retarget(str(tmp_path / "missing.urdf"))


def test_the_reference_ghost_can_be_left_out_of_the_frames():
    frames = {}
    for ghost in (True, False):
        env = gym.make(
            ENV, render_mode="rgb_array", width=160, height=120, start="beginning", render_ghost=ghost
        )
        env.reset(seed=0)
        for _ in range(30):
            env.step(np.zeros(env.action_space.shape))
        frames[ghost] = env.render().astype(int)
    # The ghost is translucent and sits on the robot: it changes some pixels, the rest stays.
    changed = np.any(frames[True] != frames[False], axis=-1)
    assert 0 < changed.mean() < 0.5
    with pytest.raises(ValueError, match="render_ghost"):
        gym.make(ENV, render_ghost="no")
