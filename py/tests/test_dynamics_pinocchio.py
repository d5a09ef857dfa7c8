"""geta's rigid-body dynamics against Pinocchio on 1,000 random states per robot.

Pinocchio (``pin``) is a test-only reference. Each robot is loaded by both from the same URDF;
states are converted with ``q_to_pinocchio`` / ``v_to_pinocchio``.
"""

import importlib.metadata
import pathlib
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from geta.model import Robot, humanoid

pin = pytest.importorskip("pinocchio")

N_STATES = 1000
RTOL = 1e-9
# The shared data folder sits beside the repository (../shared from the repo root).
DEEPMIMIC = pathlib.Path(__file__).resolve().parents[3] / "shared/data/models/deepmimic_humanoid.urdf"


def spherical_as_revolute_triples(src: pathlib.Path, dst: pathlib.Path) -> None:
    """Rewrites each ``spherical`` joint (unknown to urdfdom) as geta reads it: continuous joints
    ``<name>_x``, ``<name>_y``, ``<name>_z`` about the joint frame's axes, joined by massless links
    ``<name>_x_link`` and ``<name>_y_link`` (rotation Rx Ry Rz)."""
    tree = ET.parse(src)
    robot = tree.getroot()
    for joint in list(robot.findall("joint")):
        if joint.get("type") != "spherical":
            continue
        name = joint.get("name")
        parent = joint.find("parent").get("link")
        child = joint.find("child").get("link")
        origin = joint.find("origin")
        chain = [parent, f"{name}_x_link", f"{name}_y_link", child]
        robot.remove(joint)
        for mid in chain[1:3]:
            ET.SubElement(robot, "link", name=mid)
        for k, axis in enumerate(("1 0 0", "0 1 0", "0 0 1")):
            j = ET.SubElement(robot, "joint", name=f"{name}_{'xyz'[k]}", type="continuous")
            ET.SubElement(j, "parent", link=chain[k])
            ET.SubElement(j, "child", link=chain[k + 1])
            if k == 0 and origin is not None:
                j.append(origin)
            ET.SubElement(j, "axis", xyz=axis)
    tree.write(dst)


def talos_urdf() -> pathlib.Path:
    # example-robot-data (a cmeel wheel, in the test extra) installs its robots under cmeel.prefix/share,
    # with no module: the URDF is found in the distribution's file list, wherever a release puts it.
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed")
    found = [pathlib.Path(dist.locate_file(f)) for f in dist.files or [] if f.name == "talos_reduced.urdf"]
    found = [f for f in found if f.is_file()]
    if not found:
        pytest.skip(f"example-robot-data {dist.version} ships no talos_reduced.urdf")
    return found[0]


@pytest.fixture(scope="module", params=["geta_flat", "geta_geta", "deepmimic", "talos"])
def pair(request, tmp_path_factory):
    if request.param.startswith("geta_"):
        robot = humanoid(request.param.removeprefix("geta_"))
        path = robot.urdf_path
    elif request.param == "deepmimic":
        if not DEEPMIMIC.exists():
            pytest.skip(f"{DEEPMIMIC} is missing")
        path = tmp_path_factory.mktemp("urdf") / "deepmimic_revolute.urdf"
        spherical_as_revolute_triples(DEEPMIMIC, path)
        robot = Robot.from_urdf(path)
        # geta expands spherical joints itself in the same way: identical models.
        original = Robot.from_urdf(DEEPMIMIC)
        assert original.joint_names == robot.joint_names
        q = robot.neutral()
        q[7:] = 0.3
        np.testing.assert_allclose(original.mass_matrix(q), robot.mass_matrix(q), rtol=0, atol=1e-12)
    else:
        path = talos_urdf()
        robot = Robot.from_urdf(path)
    model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    return request.param, robot, model


def random_states(robot, rng, n):
    for _ in range(n):
        q = robot.neutral()
        q[:3] = rng.uniform(-1, 1, 3)
        quat = rng.normal(size=4)
        q[3:7] = quat / np.linalg.norm(quat)
        q[7:] = rng.uniform(-1.5, 1.5, robot.nq - 7)
        yield q, rng.uniform(-2, 2, robot.nv), rng.uniform(-3, 3, robot.nv)


def v_permutation(robot):
    """Index array p with v_pin = v[p], read from v_to_pinocchio itself."""
    probe = np.arange(robot.nv, dtype=float)
    return robot.v_to_pinocchio(robot.neutral(), probe).astype(int)


def close(ours, ref):
    scale = max(1.0, float(np.max(np.abs(ref))))
    return float(np.max(np.abs(ours - ref))) / scale


def test_joint_order_and_layout_match_pinocchio(pair):
    _, robot, model = pair
    assert model.nv == robot.nv
    p = v_permutation(robot)
    assert [robot.joint_names[i - 6] for i in p[6:]] == list(model.names)[2:]
    # Each joint's value lands at Pinocchio's idx_q for that joint name.
    q = robot.neutral()
    q[7:] = np.linspace(-1.2, 1.3, robot.nq - 7)
    qp = robot.q_to_pinocchio(q)
    assert qp.shape == (model.nq,)
    for j, name in enumerate(robot.joint_names):
        jm = model.joints[model.getJointId(name)]
        if jm.nq == 2:
            np.testing.assert_allclose(qp[jm.idx_q : jm.idx_q + 2], [np.cos(q[7 + j]), np.sin(q[7 + j])])
        else:
            assert qp[jm.idx_q] == q[7 + j]
    np.testing.assert_array_equal(qp[:7], q[:7])


def test_dynamics_match_pinocchio_on_random_states(pair):
    name, robot, model = pair
    data = model.createData()
    p = v_permutation(robot)
    # A point on a distal link, and one on the base, for the Jacobians.
    links = [robot.link_names[-1], robot.link_names[0]]
    points = [np.array([0.05, -0.03, 0.02]), np.array([-0.1, 0.02, 0.07])]
    frame_ids = []
    for link, point in zip(links, points, strict=True):
        f = model.frames[model.getFrameId(link)]
        frame_ids.append(
            model.addFrame(
                pin.Frame(
                    f"{link}_point",
                    f.parentJoint,
                    f.placement * pin.SE3(np.eye(3), point),
                    pin.FrameType.OP_FRAME,
                )
            )
        )
    data = model.createData()
    rng = np.random.default_rng(12345)
    worst = dict.fromkeys(["M", "c", "rnea", "aba", "com", "J", "Jdot_v", "Ag"], 0.0)
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for q, v, a in random_states(robot, rng, N_STATES):
        qp, vp, ap = robot.q_to_pinocchio(q), v[p], a[p]
        m_ref = pin.crba(model, data, qp)
        m_ref = np.triu(m_ref) + np.triu(m_ref, 1).T
        worst["M"] = max(worst["M"], close(robot.mass_matrix(q)[np.ix_(p, p)], m_ref))
        c_ref = pin.nonLinearEffects(model, data, qp, vp)
        worst["c"] = max(worst["c"], close(robot.nonlinear_effects(q, v)[p], c_ref))
        tau = robot.inverse_dynamics(q, v, a)
        worst["rnea"] = max(worst["rnea"], close(tau[p], pin.rnea(model, data, qp, vp, ap)))
        a_ref = pin.aba(model, data, qp, vp, tau[p])
        worst["aba"] = max(worst["aba"], close(robot.forward_dynamics(q, v, tau)[p], a_ref))
        worst["com"] = max(worst["com"], close(robot.com(q), pin.centerOfMass(model, data, qp)))
        pin.forwardKinematics(model, data, qp, vp, np.zeros(model.nv))
        pin.updateFramePlacements(model, data)
        for link, point, fid in zip(links, points, frame_ids, strict=True):
            j_ref = pin.computeFrameJacobian(model, data, qp, fid, lwa)
            worst["J"] = max(worst["J"], close(robot.jacobian(q, link, point)[:, p], j_ref))
            jd_ref = pin.getFrameClassicalAcceleration(model, data, fid, lwa).vector
            worst["Jdot_v"] = max(worst["Jdot_v"], close(robot.jacobian_dot_v(q, v, link, point), jd_ref))
        pin.ccrba(model, data, qp, vp)
        worst["Ag"] = max(worst["Ag"], close(robot.centroidal_momentum_matrix(q)[:, p], data.Ag))
    print(name, {k: f"{x:.1e}" for k, x in worst.items()})
    assert max(worst.values()) < RTOL, worst
