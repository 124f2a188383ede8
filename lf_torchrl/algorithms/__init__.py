"""Learning algorithms behind one seam (`base.Algorithm`); `algo.name` picks one from `ALGORITHMS`.

A new algorithm is one module here (a subclass registered with `@register`) and one `conf/algo/<name>.yaml`.
"""

from lf_torchrl.algorithms import maddpg  # noqa: F401  (registers MADDPG and IDDPG)
from lf_torchrl.algorithms.base import ALGORITHMS, Algorithm, make_algorithm, register

__all__ = ["ALGORITHMS", "Algorithm", "make_algorithm", "register"]
