"""MAPPO's whole update (GAE and every gradient step on one collected batch, lf-bench's case) with the output
layers padded (`models.NARROW` = 16) against plain (1), in one process, windows alternated, one thread.

    python benchmarks/mappo_narrow_ab.py [--seeds 1 10] [--windows 3] [overrides ...]

Prints one JSON line a population size: each way's seconds per update and their ratio.
"""

from __future__ import annotations

from lf_torchrl.runtime import prepare_process

prepare_process([], "mappo_narrow_ab")  # before torch, as the lf-* commands: on an AMD CPU, MKL's own kernels

# isort: split
import argparse
import json
import statistics

import torch

import lf_torchrl.algorithms.networks as models
from lf_torchrl.bench.on_policy import _on_policy_case

PROTOCOL = ["algo=mappo", "experiment.num_envs=200", "experiment.episodes=20000"]  # README's lf-bench command


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 10])
    parser.add_argument("--windows", type=int, default=3)
    parser.add_argument("overrides", nargs="*")
    args = parser.parse_args()
    torch.set_num_threads(1)
    for seeds in args.seeds:
        bench = argparse.Namespace(device="cpu", batches=1, seeds=seeds)
        update = _on_policy_case([f"experiment.seeds={seeds}", *PROTOCOL, *args.overrides], bench)["update"]
        seconds, padded_to = {"padded": [], "plain": []}, models.NARROW
        for _ in range(args.windows):
            for way, narrow in (("padded", padded_to), ("plain", 1)):
                models.NARROW = narrow
                seconds[way].append(update())
        models.NARROW = padded_to
        med = {k: statistics.median(v) for k, v in seconds.items()}
        line = {"seeds": seeds, "padded_s": round(med["padded"], 3), "plain_s": round(med["plain"], 3)}
        line |= {"speedup": round(med["plain"] / med["padded"], 3), "windows_s": seconds}
        print(json.dumps(line), flush=True)


if __name__ == "__main__":
    main()
