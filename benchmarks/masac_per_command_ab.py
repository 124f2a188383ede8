"""MASAC's and ISAC's update with a previous version's `TwinCritics.per_command` against this one's, alternated in
one process on one thread (10 seeds, batch 1,024, case 2): the median of 10 updates each after 2 warm-ups.
    git show <commit>:lf_torchrl/algorithms/masac.py > /tmp/masac_old.py
    python benchmarks/masac_per_command_ab.py /tmp/masac_old.py masac isac"""

import sys, time, importlib.util, statistics, torch

sys.path.insert(0, "tests")
torch.set_num_threads(1)
from runs import tiny_cfg
from lf_torchrl.training.build import build
from test_contract import _one_batch
import lf_torchrl.algorithms.masac as new

spec = importlib.util.spec_from_file_location("masac_old", sys.argv[1])
import lf_torchrl.algorithms.base as base

reg = base.register
base.register = lambda c: c
old = importlib.util.module_from_spec(spec)
sys.modules["masac_old"] = old
spec.loader.exec_module(old)
base.register = reg
for name in sys.argv[2:]:
    cfg = tiny_cfg(
        f"algo={name}",
        "reward=case2",
        "experiment.seeds=10",
        "algo.hidden=[64,64]",
        "algo.batch_size=1024",
        "algo.learning_starts=1024",
        "experiment.num_envs=100",
    )
    parts = build(cfg)
    batch, _ = _one_batch(parts)
    alg = parts.algorithm
    times = {"old": [], "new": []}
    this = new.TwinCritics.per_command
    for i in range(12):
        for tag, per in (("old", old.TwinCritics.per_command), ("new", this)):
            new.TwinCritics.per_command = per
            t = time.perf_counter()
            alg.update(batch.clone())
            times[tag].append(time.perf_counter() - t)
    new.TwinCritics.per_command = this
    o, n = statistics.median(times["old"][2:]), statistics.median(times["new"][2:])
    print(
        f"{name}: 10 seeds, batch 1024, one thread: update {o * 1e3:.0f} ms (previous) against {n * 1e3:.0f} ms (this), ratio {n / o:.2f}"
    )
