"""geta: fast Rust RL environments of a humanoid balancing on a rolling cylinder.

Importing geta registers its environments with gymnasium under the ``geta/`` namespace.
"""

from geta._native import __version__
from geta._registration import register_envs

register_envs()

__all__ = ["__version__"]
