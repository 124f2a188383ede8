"""Minor page faults and milliseconds a MADDPG update round with glibc's defaults against the kept heap
(`lf_torchrl/runtime/allocator.py`), each in a process of its own, on the paper config's learner.

    python benchmarks/heap_faults.py [--seeds 10] [--rounds 20]
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))


def measure(heap: str, seeds: int, rounds: int) -> dict:
    import lf_torchrl.training.build

    if heap == "default":
        lf_torchrl.training.build.keep_freed_memory = lambda: False  # build() would set the kept heap
    from round_ab import learner

    algo, batches = learner(seeds, 1, [])
    for b in batches:  # Adam's state; the heap reaches its size
        algo.update(b)
    faults, start = resource.getrusage(resource.RUSAGE_SELF).ru_minflt, time.perf_counter()
    for r in range(rounds):
        algo.update(batches[r % len(batches)])
    seconds = time.perf_counter() - start
    return {
        "heap": heap,
        "seeds": seeds,
        "minor_faults_per_round": round((resource.getrusage(resource.RUSAGE_SELF).ru_minflt - faults) / rounds, 1),
        "round_ms": round(seconds / rounds * 1e3, 1),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--rounds", type=int, default=20)
    parser.add_argument("--heap", choices=["default", "kept"], help=argparse.SUPPRESS)  # the child's
    args = parser.parse_args()
    if args.heap:
        print(json.dumps(measure(args.heap, args.seeds, args.rounds)))
        return
    for heap in ("default", "kept", "default", "kept"):
        cmd = [sys.executable, __file__, "--heap", heap, "--seeds", str(args.seeds), "--rounds", str(args.rounds)]
        out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
        print(out.strip().splitlines()[-1], flush=True)


if __name__ == "__main__":
    main()
