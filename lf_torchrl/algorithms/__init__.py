"""Learning algorithms behind one seam (`base.Algorithm`); `algo.name` picks one from `ALGORITHMS`.

A new algorithm is one module in this package (a subclass registered with `@register`) and one
`conf/algo/<name>.yaml`: every module here is imported, so its registration needs no edit elsewhere. An
algorithm from another package registers through the `lf_torchrl.algorithms` entry-point group.
"""

import importlib
import pkgutil
from importlib.metadata import entry_points

from lf_torchrl.algorithms.base import (
    ALGORITHMS,
    PRECISIONS,
    Algorithm,
    LearningCheck,
    LearningError,
    OffPolicy,
    OffPolicyConfig,
    OnPolicy,
    OnPolicyConfig,
    algorithm_class,
    make_algorithm,
    register,
)

__all__ = [
    "ALGORITHMS",
    "PRECISIONS",
    "Algorithm",
    "LearningCheck",
    "LearningError",
    "OffPolicy",
    "OffPolicyConfig",
    "OnPolicy",
    "OnPolicyConfig",
    "algorithm_class",
    "make_algorithm",
    "register",
]

for _module in pkgutil.iter_modules(__path__):  # each module registers the algorithms it defines
    importlib.import_module(f"{__name__}.{_module.name}")
for _entry in entry_points(group="lf_torchrl.algorithms"):  # and installed packages theirs
    _entry.load()
