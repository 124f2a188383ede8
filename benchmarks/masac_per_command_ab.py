"""MASAC's and ISAC's update with a previous version's `TwinCritics.per_command` against this one's, alternated in
one process on one thread (10 seeds, batch 1,024, case 2): the median of 10 updates each after 2 warm-ups.

    git show <commit>:lf_torchrl/algorithms/masac.py > /tmp/masac_old.py
    python benchmarks/masac_per_command_ab.py /tmp/masac_old.py masac isac
"""

import importlib.util
import statistics
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).parents[1] / "tests"))
torch.set_num_threads(1)

from test_contract import _one_batch

import lf_torchrl.algorithms.base as base
import lf_torchrl.algorithms.masac as new
from lf_torchrl.training.build import build
from runs import tiny_cfg

spec = importlib.util.spec_from_file_location("masac_old", sys.argv[1])
registering, base.register = base.register, lambda cls: cls  # the old module's classes stay out of the registry
old = importlib.util.module_from_spec(spec)
sys.modules["masac_old"] = old
spec.loader.exec_module(old)
base.register = registering

for name in sys.argv[2:]:
    cfg = tiny_cfg(
        f"algo={name}",
        "reward=case2",
        "experiment.seeds=10",
        "experiment.num_envs=100",
        "algo.hidden=[64,64]",
        "algo.batch_size=1024",
        "algo.learning_starts=1024",
    )
    parts = build(cfg)
    batch, _ = _one_batch(parts)
    this = new.TwinCritics.per_command
    times = {"previous": [], "this": []}
    for _ in range(12):
        for tag, per_command in (("previous", old.TwinCritics.per_command), ("this", this)):
            new.TwinCritics.per_command = per_command
            start = time.perf_counter()
            parts.algorithm.update(batch.clone())
            times[tag].append(time.perf_counter() - start)
    new.TwinCritics.per_command = this
    before, after = (statistics.median(times[k][2:]) * 1e3 for k in ("previous", "this"))
    print(f"{name}: update {before:.0f} ms (previous) against {after:.0f} ms (this), {after / before:.2f}x")
