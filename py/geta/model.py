"""Robot models and their rigid-body dynamics (a thin face over env-core's ``model`` and ``dynamics``).

``Robot`` holds a URDF kinematic tree with a floating base at the root link and a preallocated
dynamics workspace. Layout (the same as Pinocchio's ``JointModelFreeFlyer``, up to joint order):

* ``q`` (``nq`` = 7 + joints): base position in the world, base orientation as a unit quaternion
  (x, y, z, w), then joint positions in ``robot.joint_names`` order (depth-first, URDF document order);
* ``v`` (``nv`` = 6 + joints): base linear and angular velocity, both in the base frame, then joint rates.

``robot.q_to_pinocchio(q)`` and ``robot.v_to_pinocchio(q, v)`` convert to the layout of
``pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer())``.
"""

from pathlib import Path

from geta._native import Robot

__all__ = ["ROBOTS_DIR", "Robot", "humanoid"]

#: The URDFs shipped inside the package (copies of ``env-core/assets/robots``; a test keeps them equal).
ROBOTS_DIR = Path(__file__).resolve().parent / "assets" / "robots"


def humanoid(feet: str = "flat") -> Robot:
    """The shipped geta humanoid (1.70 m, 65 kg, 25 joints, 31 DOF); ``feet`` is "flat" or "geta".

    It is loaded from the package's own URDF, which ``robot.urdf_path`` names, so the path is valid
    in an installed wheel (e.g. for ``pin.buildModelFromUrdf(robot.urdf_path)``).
    """
    return Robot.humanoid(feet, urdf_path=ROBOTS_DIR / f"geta_humanoid_{feet}.urdf")
