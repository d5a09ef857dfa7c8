"""The geta humanoid's facts, the Python faces of the model, and the errors for bad input."""

import os
import pathlib

import numpy as np
import pytest

from geta.model import ROBOTS_DIR, Robot, humanoid

SOURCE_ROBOTS = pathlib.Path(__file__).resolve().parents[2] / "env-core" / "assets" / "robots"

LINK = (
    '<link name="{0}"><inertial><mass value="{1}"/><inertia ixx="{2}" iyy="{3}" izz="0.1"/></inertial></link>'
)


def link(name, mass=1, ixx=0.1, iyy=0.1):
    return LINK.format(name, mass, ixx, iyy)


def urdf(*parts):
    return "<robot name='t'>" + "".join(parts) + "</robot>"


def joint(name, parent, child, kind="revolute"):
    limit = '<limit lower="-1" upper="1" effort="10" velocity="5"/>' if kind == "revolute" else ""
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<axis xyz="0 0 1"/>{limit}</joint>'
    )


@pytest.mark.parametrize("feet", ["flat", "geta"])
def test_humanoid_matches_the_dissertation_robot(feet):
    robot = humanoid(feet)
    assert (robot.nq, robot.nv, len(robot.joint_names)) == (32, 31, 25)
    assert robot.total_mass == pytest.approx(65.0, abs=1e-9)
    assert os.path.isfile(robot.urdf_path) and robot.urdf_path.endswith(f"geta_humanoid_{feet}.urdf")
    names = robot.joint_names
    for side in "lr":
        for j in ("hip_pitch", "hip_roll", "hip_yaw", "knee_pitch", "ankle_pitch", "ankle_roll", "ankle_yaw"):
            assert f"{side}_{j}" in names
        for j in ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow_pitch"):
            assert f"{side}_{j}" in names
    assert {"waist_pitch", "waist_roll", "waist_yaw"} <= set(names)
    # Standing straight: head top at 1.70 m above the sole (plus the geta teeth).
    q = robot.neutral()
    sole_z = robot.link_pose(q, "l_foot")[2, 3] - 0.075 - (0.03 if feet == "geta" else 0.0)
    head = robot.link_pose(q, "head")[2, 3]
    assert head - sole_z < 1.70 and head - sole_z > 1.35
    lo, hi = robot.joint_limits
    assert np.all(lo < hi) and np.all(robot.effort_limits > 0)
    assert Robot.from_urdf(robot.urdf_path).joint_names == names
    teeth = 0.03 if feet == "geta" else 0.0
    for foot in ("l_foot", "r_foot"):
        sole = robot.sole(foot)
        assert (sole["ankle_to_heel"], sole["ankle_to_toe"]) == pytest.approx((0.06, 0.19))
        assert sole["ankle_height"] == pytest.approx(0.075 + teeth)
        assert sole["corners"].shape == (4, 3)
    assert robot.sole("head") is None


@pytest.mark.parametrize("feet", ["flat", "geta"])
def test_humanoid_urdf_ships_inside_the_package(feet):
    robot = humanoid(feet)
    path = pathlib.Path(robot.urdf_path)
    assert path.is_file() and path.parent == ROBOTS_DIR
    # The package's copy is the file compiled into env-core, byte for byte.
    assert path.read_bytes() == (SOURCE_ROBOTS / path.name).read_bytes()
    compiled_in = Robot.humanoid(feet)
    q = robot.neutral()
    q[7:] = np.linspace(-1, 1, robot.nq - 7)
    np.testing.assert_array_equal(robot.mass_matrix(q), compiled_in.mass_matrix(q))
    pin = pytest.importorskip("pinocchio")
    model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    assert (model.nq, model.nv) == (robot.nq, robot.nv)
    assert sum(i.mass for i in model.inertias) == pytest.approx(robot.total_mass, rel=1e-12)


def test_link_pose_and_com_of_a_pendulum():
    text = urdf(
        '<link name="base"><inertial><mass value="2"/><inertia ixx="1" iyy="1" izz="1"/></inertial></link>',
        '<link name="arm"><inertial><origin xyz="0 0 -0.5"/><mass value="1"/>'
        '<inertia ixx="0.1" iyy="0.1" izz="0.1"/></inertial></link>',
        '<joint name="j" type="continuous"><parent link="base"/><child link="arm"/>'
        '<origin xyz="0 0 1"/><axis xyz="0 1 0"/></joint>',
    )
    robot = Robot.from_urdf_string(text)
    q = robot.neutral()
    q[7] = np.pi / 2
    pose = robot.link_pose(q, "arm")
    np.testing.assert_allclose(pose[:3, 3], [0, 0, 1], atol=1e-15)
    # The arm's CoM swings to -x: (0,0,-0.5) rotated +90 deg about y.
    np.testing.assert_allclose(robot.com(q), [-0.5 / 3, 0, 1 / 3], atol=1e-15)


@pytest.mark.parametrize(
    "text, match",
    [
        (urdf(link("a"), joint("j", "a", "missing")), 'missing link "missing"'),
        (urdf(link("a"), link("b"), joint("j1", "a", "b"), joint("j2", "b", "a")), "cycle"),
        (
            urdf(*map(link, "abc"), joint("j1", "a", "b"), joint("j2", "c", "b")),
            "child of both",
        ),
        (
            urdf(link("a", iyy=-1)),
            'link "a".*not positive definite',
        ),
        (urdf(link("a", mass=0)), "mass"),
        (urdf(link("a"), link("b"), joint("j", "a", "b", kind="ball")), 'joint "j".*unknown type "ball"'),
        (urdf(link("a"), link("b"), joint("j", "a", "b").replace("<limit", "<nolimit")), "<limit>"),
        ("<robot><link name='a'>", "invalid URDF XML"),
        ("<model/>", "expected <robot>"),
    ],
)
def test_bad_urdfs_name_the_element(text, match):
    with pytest.raises(ValueError, match=match):
        Robot.from_urdf_string(text)


def test_missing_file_and_bad_feet():
    with pytest.raises(OSError, match="nowhere.urdf"):
        Robot.from_urdf("/nowhere.urdf")
    with pytest.raises(ValueError, match="feet"):
        humanoid("wooden")


def test_wrong_shapes_and_values_raise_value_errors():
    robot = humanoid()
    q, v = robot.neutral(), np.zeros(robot.nv)
    with pytest.raises(ValueError, match=r"q must have shape \(32,\), got \[3\]"):
        robot.mass_matrix(np.zeros(3))
    with pytest.raises(ValueError, match="q must have shape"):
        robot.com(np.zeros((32, 1)))
    with pytest.raises(ValueError, match=r"v must have shape \(31,\)"):
        robot.nonlinear_effects(q, np.zeros(32))
    with pytest.raises(ValueError, match="a must have shape"):
        robot.inverse_dynamics(q, v, np.zeros(5))
    with pytest.raises(ValueError, match="tau must have shape"):
        robot.forward_dynamics(q, v, np.zeros(30))
    with pytest.raises(ValueError, match="unit norm"):
        robot.mass_matrix(np.zeros(32))
    bad = q.copy()
    bad[10] = np.nan
    with pytest.raises(ValueError, match=r"q\[10\] = NaN is not finite"):
        robot.com(bad)
    with pytest.raises(ValueError, match='unknown link "hoof"'):
        robot.jacobian(q, "hoof")
    with pytest.raises(ValueError, match="point must have shape"):
        robot.jacobian(q, "l_foot", point=[1.0, 2.0])
    with pytest.raises(ValueError, match="v must have shape"):
        robot.v_to_pinocchio(q, np.zeros(3))
    with pytest.raises(ValueError, match="could not convert"):
        robot.com(["not", "numbers"] * 16)
    # Lists are accepted like arrays.
    assert robot.com(list(q)).shape == (3,)
