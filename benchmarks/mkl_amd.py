"""MKL's own kernels against its generic code on an AMD CPU (lf_torchrl/runtime/mkl.py, issue 25), processes alternated:
a 1024^3 sgemm, the bmm of MADDPG's hidden layers, and MADDPG's update round (paper config, one seed and ten), each
in a new process with and without `LF_TORCHRL_MKL_AMD=generic` (MKL picks its kernels when torch loads).

    python benchmarks/mkl_amd.py [--pairs 3] [--seeds 1 10] [--threads 1] [overrides ...]

Prints one JSON line a process, then one a case: medians each way and their ratio.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# In the child: lf_torchrl first (as the lf-* commands import it), then torch.
CHILD = """
import lf_torchrl
import json, sys, time, torch
sys.path[:0] = [{scripts!r}, {tests!r}]
from lf_torchrl.runtime import mkl
threads, seeds, overrides = {threads}, {seeds}, {overrides!r}
torch.set_num_threads(threads)

def rate(f, flop, n):
    f()
    start = time.perf_counter()
    for _ in range(n):
        f()
    return flop / ((time.perf_counter() - start) / n) / 1e9

out = {{"branch": mkl.mkl_branch()}}
a, b = torch.randn(1024, 1024), torch.randn(1024, 1024)
out["sgemm_1024_gflop_per_s"] = round(rate(lambda: a @ b, 2 * 1024**3, 20), 1)
x, w = torch.randn(4 * seeds, 1024, 64), torch.randn(4 * seeds, 64, 64)
out["bmm_hidden_gflop_per_s"] = round(rate(lambda: torch.bmm(x, w), 2 * x.numel() * 64, max(20, 200 // seeds)), 1)
from round_ab import learner, window
algo, batches = learner(seeds, threads, overrides)
window(algo.update, batches, 5)  # Adam's state, the allocator
out["round_ms"] = round(sorted(window(algo.update, batches, 10) for _ in range(5))[2] * 1e3, 2)
print(json.dumps(out))
"""


def child(seeds: int, threads: int, overrides: list[str], generic: bool) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "LF_TORCHRL_MKL_AMD"}
    if generic:
        env["LF_TORCHRL_MKL_AMD"] = "generic"
    code = CHILD.format(
        scripts=str(ROOT / "scripts"), tests=str(ROOT / "tests"), threads=threads, seeds=seeds, overrides=overrides
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--pairs", type=int, default=3)
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 10])
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("overrides", nargs="*")
    args = parser.parse_args()
    from lf_torchrl.bench.common import machine

    for seeds in args.seeds:
        got = {"mkl": [], "generic": []}
        for pair in range(args.pairs):
            order = ("mkl", "generic") if pair % 2 == 0 else ("generic", "mkl")  # alternated
            for way in order:
                got[way].append(child(seeds, args.threads, args.overrides, generic=way == "generic"))
                print(json.dumps({"seeds": seeds, "way": way, **got[way][-1]}), flush=True)
        keys = [k for k in got["mkl"][0] if k != "branch"]
        med = {way: {k: statistics.median(r[k] for r in runs) for k in keys} for way, runs in got.items()}
        ratio = {
            "sgemm": round(med["mkl"]["sgemm_1024_gflop_per_s"] / med["generic"]["sgemm_1024_gflop_per_s"], 3),
            "bmm_hidden": round(med["mkl"]["bmm_hidden_gflop_per_s"] / med["generic"]["bmm_hidden_gflop_per_s"], 3),
            "round": round(med["generic"]["round_ms"] / med["mkl"]["round_ms"], 3),
        }
        line = {"seeds": seeds, "overrides": args.overrides, "median": med, "mkl_over_generic": ratio}
        print(json.dumps({**line, "machine": machine()}), flush=True)


if __name__ == "__main__":
    main()
