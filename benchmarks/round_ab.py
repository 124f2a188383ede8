"""MADDPG's update round against the round it replaced (tests/reference_round.py: the same bits, issue 25), in one
process, windows alternated, on the paper config's networks and batch (4 actors + 4 critics a seed, 1,024).

    python benchmarks/round_ab.py [--seeds 1 10] [--windows 7] [--rounds 10] [--threads 1] [overrides ...]

Prints one JSON line a population size: each round's median ms and the old/new ratio.
"""

from __future__ import annotations

from lf_torchrl.runtime import prepare_process

prepare_process([], "round_ab")  # before torch, as the lf-* commands: on an AMD CPU, MKL's own kernels

# isort: split
import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import reference_round

from lf_torchrl.config import CONF_DIR, register_configs, resolve_defaults
from lf_torchrl.training.build import build


def learner(seeds: int, threads: int, overrides: list[str]):
    """The paper config's learner for `seeds` seeds and batches [seeds, batch_size] from its games."""
    register_configs()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose(config_name="config", overrides=[f"experiment.seeds={seeds}", f"threads={threads}", *overrides])
    cfg = resolve_defaults(cfg)
    cfg.experiment.num_envs = cfg.algo.batch_size  # one step of every game gives a seed's batch
    parts = build(cfg)
    with torch.no_grad():
        td = parts.env.rollout(3, parts.algorithm.policy, break_when_any_done=False)  # [seeds * games, 3]
    keep = td.select(*parts.transitions.keys)
    batches = [keep[:, t].reshape(seeds, -1) for t in range(3)]
    return parts.algorithm, batches


def window(update, batches, rounds: int) -> float:
    start = time.perf_counter()
    for r in range(rounds):
        update(batches[r % len(batches)])
    return (time.perf_counter() - start) / rounds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 10])
    parser.add_argument("--windows", type=int, default=7)
    parser.add_argument("--rounds", type=int, default=10)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("overrides", nargs="*")
    args = parser.parse_args()
    for seeds in args.seeds:
        algo, batches = learner(seeds, args.threads, args.overrides)
        rounds = {"old": lambda b, algo=algo: reference_round.update(algo, b), "new": algo.update}
        for update in rounds.values():
            window(update, batches, 3)  # Adam's state, the allocator
        times = {name: [] for name in rounds}
        for _ in range(args.windows):
            for name, update in rounds.items():
                times[name].append(window(update, batches, args.rounds))
        med = {name: statistics.median(v) for name, v in times.items()}
        print(
            json.dumps(
                {
                    "seeds": seeds,
                    "precision": algo.cfg.precision,
                    "threads": torch.get_num_threads(),
                    "old_round_ms": round(med["old"] * 1e3, 2),
                    "new_round_ms": round(med["new"] * 1e3, 2),
                    "speedup": round(med["old"] / med["new"], 3),
                    "windows_ms": {n: [round(t * 1e3, 1) for t in v] for n, v in times.items()},
                }
            ),
            flush=True,
        )


if __name__ == "__main__":
    main()
