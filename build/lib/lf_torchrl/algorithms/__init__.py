"""Learning algorithms behind one seam (`base.Algorithm`); `algo.name` picks one from `ALGORITHMS`.

A new algorithm is one module here (a subclass registered with `@register`) and one `conf/algo/<name>.yaml`.
"""

from lf_torchrl.algorithms import maddpg, ppo  # noqa: F401  (register MADDPG, IDDPG, MAPPO, IPPO)
from lf_torchrl.algorithms.base import ALGORITHMS, Algorithm, LearningError, make_algorithm, register

__all__ = ["ALGORITHMS", "Algorithm", "LearningError", "make_algorithm", "register"]
