"""geta: fast Rust RL environments of a humanoid balancing on a rolling cylinder.

Importing geta registers its environments with gymnasium under the ``geta/`` namespace.
"""

from geta import baselines, control, mocap, model
from geta._native import __version__
from geta._registration import register_envs
from geta.evaluation import Evaluation, evaluate
from geta.replay import RecordEpisode, replay

register_envs()

__all__ = [
    "Evaluation",
    "RecordEpisode",
    "__version__",
    "baselines",
    "control",
    "evaluate",
    "mocap",
    "model",
    "replay",
]
