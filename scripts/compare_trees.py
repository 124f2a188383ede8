"""Do two source trees train the same digits? The same lf-train runs from each (a worktree of the base commit and
this tree, each with its own python), then every tensor of their final checkpoints, metrics.csv without its wall
times, and the final evaluation compared.

    python scripts/compare_trees.py --base /path/to/base-worktree --base-python /path/to/venv/bin/python \
        --out outputs/scratch/compare [--algos maddpg iddpg mappo ippo] [--episodes 3000]

Each algorithm runs one seed alone and a 2-seed population, at threads=1. The base tree is driven as
`python -m lf_torchrl.cli train` (or `python -m lf_torchrl.train`, the layout before the package), this one as
`python -m lf_torchrl.cli train`. Prints one JSON line per
run and exits 1 if any differs.
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
from pathlib import Path

import torch

HERE = Path(__file__).resolve().parents[1]
WALL = {"wall_s", "frames_per_s"}
NOT_DIGITS = {"config", "provenance", "metrics", "format"}  # config gained keys; provenance names commit and host


RUN_KEYS = ("format", "config", "progress", "env", "rng", "metrics", "provenance", "buffer")


def load(path: Path) -> dict:
    """A checkpoint with the algorithm's state under "algorithm", as one written before that key would be read."""
    payload = torch.load(path, map_location="cpu", weights_only=False)  # our own fresh checkpoints
    if "algorithm" not in payload:
        payload = {k: v for k, v in payload.items() if k in RUN_KEYS} | {
            "algorithm": {k: v for k, v in payload.items() if k not in RUN_KEYS}
        }
    return payload


def tensors(obj: object, prefix: str = "") -> dict[str, torch.Tensor]:
    """Every tensor in a nested payload, by its path."""
    if isinstance(obj, torch.Tensor):
        return {prefix: obj}
    out: dict[str, torch.Tensor] = {}
    items = obj.items() if isinstance(obj, dict) else enumerate(obj) if isinstance(obj, (list, tuple)) else []
    for k, v in items:
        out.update(tensors(v, f"{prefix}.{k}"))
    return out


def rows(run_dir: Path) -> list[dict]:
    with (run_dir / "metrics.csv").open() as f:
        return [{k: v for k, v in r.items() if k not in WALL} for r in csv.DictReader(f)]


def compare(a: Path, b: Path) -> dict:
    pa, pb = load(a / "checkpoint.pt"), load(b / "checkpoint.pt")
    ta = tensors({k: v for k, v in pa.items() if k not in NOT_DIGITS})
    tb = tensors({k: v for k, v in pb.items() if k not in NOT_DIGITS})
    differ = sorted(k for k in ta.keys() | tb.keys() if k not in ta or k not in tb or not torch.equal(ta[k], tb[k]))
    fa = json.loads((a / "summary.json").read_text())["final_eval"]
    fb = json.loads((b / "summary.json").read_text())["final_eval"]
    return {
        "tensors": len(ta),
        "tensors_differ": differ[:10],
        "metrics_rows": len(rows(a)),
        "metrics_equal": rows(a) == rows(b),
        "final_eval_equal": fa == fb,
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--base", type=Path, required=True)
    p.add_argument("--base-python", default=sys.executable)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--algos", nargs="+", default=["maddpg", "iddpg", "mappo", "ippo"])
    p.add_argument("--episodes", type=int, default=3000)
    args = p.parse_args()
    packaged = (args.base / "lf_torchrl" / "cli").is_dir()  # the base's layout: the packaged one, or the one before
    trees = {
        "base": (
            args.base,
            [args.base_python, "-m", *(["lf_torchrl.cli", "train"] if packaged else ["lf_torchrl.train"])],
        ),
        "head": (HERE, [sys.executable, "-m", "lf_torchrl.cli", "train"]),
    }
    failed = False
    for algo in args.algos:
        protocol = ["experiment=ppo"] if algo in ("mappo", "ippo") else []
        for seeds in (1, 2):
            common = [
                f"algo={algo}",
                *protocol,
                f"experiment.episodes={args.episodes}",
                "experiment.seeds=" + str(seeds),
            ]
            common += ["threads=1", "logger=none", "reward=case2", "seed=0"]
            dirs = {}
            for name, (tree, cmd) in trees.items():
                d = args.out / name / f"{algo}_s{seeds}_seed0"
                if not (d / "summary.json").is_file():
                    out = subprocess.run(
                        [*cmd, *common, f"hydra.run.dir={d}"], cwd=tree, capture_output=True, text=True
                    )
                    if out.returncode != 0:
                        raise SystemExit(f"{name} {algo} x{seeds}: {out.stderr[-2000:]}")
                dirs[name] = d
            for s in range(seeds):
                a, b = (Path(str(dirs[n]).replace("seed0", f"seed{s}")) for n in ("base", "head"))
                got = {"algo": algo, "population": seeds, "seed": s, **compare(a, b)}
                same = not got["tensors_differ"] and got["metrics_equal"] and got["final_eval_equal"]
                failed |= not same
                print(json.dumps({**got, "same": same}), flush=True)
    raise SystemExit(1 if failed else 0)


if __name__ == "__main__":
    main()
