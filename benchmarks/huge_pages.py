"""Draws from full replay buffers with their rows on 2 MiB pages (`replay.HugePageStorage`) against TorchRL's
`LazyTensorStorage` (4 KiB pages), each in a process of its own (where pages come from is a process's
matter), the two alternated; ten seeds' buffers of random rows, `sample_updates` of 10 x 1,024 a seed.

    python benchmarks/huge_pages.py [--seeds 10] [--stored 1000000] [--pairs 2] [--threads 1]

Prints one JSON line a process and the ratio of the medians. Needs --seeds x --stored x 816 bytes of memory
(8.2 GB at the defaults) a process.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import torch


def one(kind: str, seeds: int, stored: int, threads: int) -> dict:
    """Fill `seeds` buffers with `stored` random rows each, then time draws (ms for 10 x 1,024 a seed)."""
    from lf_torchrl.config import make_env
    from lf_torchrl.runtime.allocator import keep_freed_memory
    from lf_torchrl.training import replay
    from lf_torchrl.training.build import transitions

    sys.path.insert(0, "tests")
    from runs import tiny_cfg

    torch.set_num_threads(threads)
    keep_freed_memory()  # as in training
    if kind == "4k":
        replay.HugePageStorage._init = replay.LazyTensorStorage._init  # TorchRL's own storage
    layout = transitions(make_env(tiny_cfg(), num_envs=1))
    gens = [torch.Generator().manual_seed(m) for m in range(seeds)]
    buffers = replay.make_buffers(stored, torch.device("cpu"), gens)
    for buffer in buffers:
        for _ in range(10):
            buffer.extend(torch.randn(stored // 10, layout.width))
    huge_kb = int(Path("/proc/meminfo").read_text().split("AnonHugePages:")[1].split()[0])
    for _ in range(3):
        replay.sample_updates(buffers, layout, 10, 1024)
    times = []
    for _ in range(9):
        start = time.perf_counter()
        replay.sample_updates(buffers, layout, 10, 1024)
        times.append((time.perf_counter() - start) * 1e3)
    return {
        "pages": kind,
        "ms": round(statistics.median(times), 2),
        "windows_ms": [round(t, 1) for t in times],
        "anon_huge_pages_gb": round(huge_kb / 2**20, 2),
        "seeds": seeds,
        "stored": stored,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--stored", type=int, default=1_000_000)
    parser.add_argument("--pairs", type=int, default=2)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--one", choices=["4k", "huge"], help=argparse.SUPPRESS)  # a child process
    args = parser.parse_args()
    if args.one:
        print(json.dumps(one(args.one, args.seeds, args.stored, args.threads)), flush=True)
        return
    found = {"4k": [], "huge": []}
    for _ in range(args.pairs):
        for kind in found:
            cmd = [sys.executable, __file__, "--one", kind, *sys.argv[1:]]
            line = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout.strip().splitlines()[-1]
            print(line, flush=True)
            found[kind].append(json.loads(line)["ms"])
    ratio = statistics.median(found["4k"]) / statistics.median(found["huge"])
    print(json.dumps({"4k_over_huge": round(ratio, 3), "4k_ms": found["4k"], "huge_ms": found["huge"]}))


if __name__ == "__main__":
    main()
