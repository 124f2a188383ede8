"""MADDPG's update round of two commits, each from a git worktree of it, in new processes alternated (A, B, A, B,
...): issue 25's "against the previous commit alternately on the same machine". `benchmarks/round_ab.py` times the
round against `tests/reference_round.py` in one process, but that reference shares today's models (the Gumbel draw,
the joint action, the loss class), so it is not the older commit as a user ran it; this is.

    python benchmarks/round_commits.py <commit A> <commit B> [--seeds 10] [--precision bf16] [--pairs 8]
        [--windows 3] [--rounds 5] [--out FILE]

Each process builds the paper config's learner (S seeds, batches [S, batch_size] from its games, one thread),
times `--windows` windows of `--rounds` rounds after one warm-up window, and prints its median. Prints one JSON
line a process, then the summary: each commit's median of medians, and the ratio A/B of each pair and their
median (above 1: B is faster). On an AMD CPU each commit loads MKL as its own code does (an older one runs MKL's
generic code: what its users got).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
# round_ab.learner and round_ab.window, written out: a child runs an older commit's package, and round_ab imports
# tests/reference_round.py, which needs today's models; this needs only `build`, as old as a85ab84.
CHILD = """
from lf_torchrl.runtime import prepare_process

prepare_process([], "round_commits")  # before torch, as the lf-* commands: on an AMD CPU, MKL's own kernels
import json, statistics, sys, time
import torch
from hydra import compose, initialize_config_dir
from lf_torchrl.config import CONF_DIR, register_configs, resolve_defaults
from lf_torchrl.training.build import build
seeds, precision, windows, rounds = int(sys.argv[1]), sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
torch.set_num_threads(1)
register_configs()
with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
    over = [f"experiment.seeds={seeds}", "threads=1", f"algo.precision={precision}"]
    cfg = resolve_defaults(compose(config_name="config", overrides=over))
cfg.experiment.num_envs = cfg.algo.batch_size  # one step of every game gives a seed's batch
parts = build(cfg)
with torch.no_grad():
    td = parts.env.rollout(3, parts.algorithm.policy, break_when_any_done=False)
keep = td.select(*parts.transitions.keys)
batches = [keep[:, t].reshape(seeds, -1) for t in range(3)]
def window():
    start = time.perf_counter()
    for r in range(rounds):
        parts.algorithm.update(batches[r % 3])
    return (time.perf_counter() - start) / rounds * 1e3
window()
times = [window() for _ in range(windows)]
print(json.dumps({"median_ms": round(statistics.median(times), 2), "windows_ms": [round(t, 1) for t in times]}))
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("commits", nargs=2)
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--precision", default="bf16", choices=["fp32", "bf16"])
    parser.add_argument("--pairs", type=int, default=8)
    parser.add_argument("--windows", type=int, default=3)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--out", type=Path, help="also append the lines here")
    args = parser.parse_args()
    resolve = ["git", "-C", str(REPO), "rev-parse", "--short"]
    args.commits = [
        subprocess.run([*resolve, c], capture_output=True, text=True, check=True).stdout.strip() for c in args.commits
    ]
    lines, medians = [], {c: [] for c in args.commits}
    with tempfile.TemporaryDirectory() as tmp:
        trees = {c: Path(tmp) / f"wt{i}" for i, c in enumerate(args.commits)}
        for c, wt in trees.items():
            subprocess.run(["git", "-C", str(REPO), "worktree", "add", "-q", "--detach", str(wt), c], check=True)
        try:
            for pair in range(args.pairs):
                for c, wt in trees.items():
                    cmd = [sys.executable, "-c", CHILD, str(args.seeds), args.precision, str(args.windows)]
                    done = subprocess.run(
                        [*cmd, str(args.rounds)],
                        cwd=wt,
                        env={**os.environ, "PYTHONPATH": str(wt)},
                        capture_output=True,
                        text=True,
                    )
                    if done.returncode != 0:
                        sys.exit(f"round_commits: {c} failed: {done.stderr.strip().splitlines()[-1]}")
                    row = {"commit": c, "pair": pair, "seeds": args.seeds, "precision": args.precision}
                    row |= json.loads(done.stdout.strip().splitlines()[-1])
                    medians[c].append(row["median_ms"])
                    lines.append(row)
                    print(json.dumps(row), flush=True)
        finally:
            for wt in trees.values():
                subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(wt)], check=False)
    a, b = (medians[c] for c in args.commits)
    ratios = [x / y for x, y in zip(a, b, strict=True)]
    summary = {
        "commits": args.commits,
        "seeds": args.seeds,
        "precision": args.precision,
        "median_ms": [round(statistics.median(a), 2), round(statistics.median(b), 2)],
        "pair_ratios": [round(r, 3) for r in ratios],
        "median_ratio": round(statistics.median(ratios), 3),
    }
    lines.append(summary)
    print(json.dumps(summary), flush=True)
    if args.out:
        with args.out.open("a") as f:
            f.writelines(json.dumps(line) + "\n" for line in lines)


if __name__ == "__main__":
    main()
