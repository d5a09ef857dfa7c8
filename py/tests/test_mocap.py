"""geta.mocap: shipped clips, the Motion API, and errors for bad input.

Independent references: scipy's Rotation/Slerp for interpolation and forward kinematics done
here in numpy from the exposed parents, offsets and rotations.
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from geta import mocap


def _scipy(q_wxyz):
    return Rotation.from_quat(np.asarray(q_wxyz)[..., [1, 2, 3, 0]])


def test_shipped_clips_load_without_the_data_set():
    names = mocap.clips()
    for required in ("cmu_02_05", "cmu_05_12", "cmu_07_02", "deepmimic_walk", "deepmimic_punch"):
        assert required in names
    m = mocap.load("cmu_02_05")
    assert m.num_frames == 927
    assert m.frame_time == pytest.approx(0.016667)
    assert m.duration == pytest.approx(926 * 0.016667)
    assert "CC_Base_L_Thigh" in m.joint_names
    w = mocap.load("deepmimic_walk")
    assert w.num_frames == 39
    assert w.joint_names[:3] == ["root", "chest", "neck"]


def test_sample_interpolates_by_slerp_and_lerp():
    m = mocap.load("cmu_07_02")
    dt = m.frame_time
    t = 10.3 * dt
    root, rot = m.sample(t)
    r0, q0 = m.sample(10 * dt)
    r1, q1 = m.sample(11 * dt)
    np.testing.assert_allclose(root, 0.7 * r0 + 0.3 * r1, atol=1e-12)
    for j in range(m.num_joints):
        ref = Slerp([0.0, 1.0], Rotation.concatenate([_scipy(q0[j]), _scipy(q1[j])]))(0.3)
        assert (ref.inv() * _scipy(rot[j])).magnitude() < 1e-9
    # frames are exact at frame times, and times are clamped to the clip
    np.testing.assert_allclose(m.sample(10 * dt)[0], m.root_positions()[10], atol=1e-12)
    np.testing.assert_allclose(m.sample(-1.0)[0], m.root_positions()[0])
    np.testing.assert_allclose(m.sample(1e3)[0], m.root_positions()[-1])


def test_positions_are_the_forward_kinematics_of_the_local_rotations():
    m = mocap.load("deepmimic_punch")
    parents, offsets = m.parents, m.offsets
    t = 0.5
    root, rot = m.sample(t)
    glob = [None] * m.num_joints
    pos = np.zeros((m.num_joints, 3))
    for j, p in enumerate(parents):
        if p < 0:
            glob[j], pos[j] = _scipy(rot[j]), root + offsets[j]
        else:
            glob[j] = glob[p] * _scipy(rot[j])
            pos[j] = pos[p] + glob[p].apply(offsets[j])
    np.testing.assert_allclose(m.positions(t), pos, atol=1e-12)


def test_velocities_match_differences_of_samples():
    m = mocap.load("cmu_07_02")
    k, dt = 50, m.frame_time
    v, w = m.velocities(k * dt)
    r = m.root_positions()
    np.testing.assert_allclose(v, (r[k + 1] - r[k - 1]) / (2 * dt), atol=1e-12)
    q = m.rotations()
    hip = m.joint_names.index("CC_Base_L_Thigh")
    body = (_scipy(q[k - 1, hip]).inv() * _scipy(q[k + 1, hip])).as_rotvec() / (2 * dt)
    np.testing.assert_allclose(w[hip], body, atol=1e-9)
    a, _ = m.accelerations(k * dt)
    vv = lambda i: (r[i + 1] - r[i - 1]) / (2 * dt)  # noqa: E731
    np.testing.assert_allclose(a, (vv(k + 1) - vv(k - 1)) / (2 * dt), atol=1e-9)


def test_subclip_keeps_the_frames_in_range():
    m = mocap.load("cmu_07_02")
    s = m.subclip(0.5, 1.5)
    assert s.num_frames == round(1.5 / m.frame_time) - round(0.5 / m.frame_time) + 1
    np.testing.assert_allclose(s.root_positions()[0], m.root_positions()[round(0.5 / m.frame_time)])
    with pytest.raises(ValueError, match="subclip"):
        m.subclip(1.0, 0.5)


def test_contacts_of_a_standing_clip_are_mostly_face():
    m = mocap.load("cmu_02_05")
    c = m.contacts()
    assert set(c) == {"left", "right"}
    face = mocap.CONTACT_STATES.index("face")
    for states in c.values():
        assert states.shape == (m.num_frames,)
        assert np.mean(states == face) > 0.9
    assert 0.08 < m.floor_height < 0.11
    with pytest.raises(ValueError, match="height_tol"):
        m.contacts(height_tol=-1.0)


def test_corrected_walk_keeps_planted_feet_still():
    m = mocap.load("cmu_07_02")
    fixed = m.correct_feet()
    assert fixed.num_frames == m.num_frames
    c = m.contacts()
    none = mocap.CONTACT_STATES.index("none")
    toe = {
        "left": m.joint_names.index("CC_Base_L_MidToe1"),
        "right": m.joint_names.index("CC_Base_R_MidToe1"),
    }
    p0, p1 = m.frame_positions(), fixed.frame_positions()

    def slide(p):
        worst = 0.0
        for foot, states in c.items():
            planted = (states[1:] == mocap.CONTACT_STATES.index("face")) & (states[:-1] != none)
            d = np.linalg.norm(np.diff(p[:, toe[foot], :2], axis=0), axis=1)
            worst = max(worst, d[planted].max())
        return worst

    assert slide(p1) < slide(p0)


def test_malformed_files_raise_value_error_naming_file_and_line(tmp_path):
    bvh = tmp_path / "bad.bvh"
    bvh.write_text(
        "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition"
        " Zrotation Yrotation Xrotation\n JOINT LHipJoint\n {\n OFFSET 0 0 0\n CHANNELS 3 Zrotation"
        " Yrotation Xrotation\n End Site\n {\n OFFSET 0 1 0\n }\n }\n}\nMOTION\nFrames: 2\n"
        "Frame Time: 0.01\n0 0 0 0 0 0 0 0 0\n0 0 0 0 0 0 0 0\n"
    )
    with pytest.raises(ValueError, match=r"bad\.bvh:20: motion line has 8 values"):
        mocap.load(bvh, length_unit=0.01)
    dm = tmp_path / "bad.txt"
    dm.write_text('{"Loop": "none", "Frames": [[0.1, 0, 0]]}')
    with pytest.raises(ValueError, match=r"bad\.txt.*frame 0 has 3 numbers"):
        mocap.load(dm)
    with pytest.raises(FileNotFoundError):
        mocap.load(tmp_path / "missing.bvh")
    with pytest.raises(TypeError):
        mocap.load(3)
    with pytest.raises(ValueError, match="finite"):
        mocap.load("deepmimic_walk").sample(float("nan"))
