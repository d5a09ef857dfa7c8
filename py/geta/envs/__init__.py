"""gymnasium classes of the geta envs, one module per env version."""

from geta.envs.base import GetaEnv
from geta.envs.cyclic_gait_v0 import CyclicGaitEnv
from geta.envs.cylinder_balance_v0 import CylinderBalanceEnv
from geta.envs.cylinder_walk_v0 import CylinderWalkEnv
from geta.envs.frontal_balance_v0 import FrontalBalanceEnv
from geta.envs.mocap_track_v0 import MocapTrackEnv
from geta.envs.sagittal_cylinder_v0 import SagittalCylinderEnv

__all__ = [
    "CyclicGaitEnv",
    "CylinderBalanceEnv",
    "CylinderWalkEnv",
    "FrontalBalanceEnv",
    "GetaEnv",
    "MocapTrackEnv",
    "SagittalCylinderEnv",
]
