"""Does this machine train the digits of a committed run? Retrain the start of it here, from a worktree of the commit
that trained it, with its overrides and its population, and compare its metrics.csv row by row, every seed, bit for
bit (the timing columns left out). A footing names the machine's matmul kind; this says whether two kinds make the
same digits, so that one study column could grow on either (issue 22: one footing).

    python scripts/same_digits.py <run dir> [--seconds 150] [--threads N] [--generic] [--out FILE]

<run dir> is the population's first seed (`studies/readings/paper/case2_mappo_seed0`). The replay runs for
--seconds at --threads (default: the run's own `threads=`, else 1), then stops. On an AMD CPU the commit may predate
`lf_torchrl/runtime/mkl.py`: MKL's own kernels are then preloaded (LD_PRELOAD) as today's commands load them, or
not with
--generic (MKL's generic code). Prints one JSON line, also appended to --out (studies/same_digits/same_digits.jsonl):
the run, its footing and this machine's, how many rows of each seed matched, and the first row and columns that
did not.
"""

from __future__ import annotations

from lf_torchrl.runtime import prepare_process

prepare_process([], "same_digits")  # before torch, as the lf-* commands: on an AMD CPU, MKL's own kernels

# isort: split
import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml
from omegaconf import OmegaConf

from lf_torchrl.runtime import mkl
from lf_torchrl.training import loop as train
from lf_torchrl.training.provenance import cpu_model, footing

TIMING = {"wall_s", "frames_per_s"}  # the host's, not the training's
REPO = Path(__file__).resolve().parents[1]


def compare(new: Path, old: Path) -> dict:
    """How many rows of two metrics.csv files agree in every column but the timing ones, from the first on, and how
    many of those carry losses (rows after the first update); the first row that does not (1-based) and its
    columns, or None. A replay that wrote no metrics.csv agrees on nothing."""
    if not new.is_file():
        return {"rows_same": 0, "rows_same_with_losses": 0, "first_difference": {"row": 1, "columns": ["(no file)"]}}
    a, b = (list(csv.DictReader(p.open())) for p in (new, old))
    same, bad = 0, []
    for x, y in zip(a, b, strict=False):
        bad = [k for k in y if k not in TIMING and x.get(k, "") != y[k]]  # a column not written yet is empty
        if bad:
            break
        same += 1
    trained = sum(1 for y in b[:same] if any(v for k, v in y.items() if k.startswith("loss_")))
    difference = {"row": same + 1, "columns": bad} if bad else None
    return {"rows_same": same, "rows_same_with_losses": trained, "first_difference": difference}


def seed_dirs(first: Path, seeds: list[int]) -> list[Path]:
    """The population's seed dirs from its first one, as lf-train names them (`lf_torchrl.training.loop.seed_dirs`)."""
    return train.seed_dirs(first, OmegaConf.create({"seed": seeds[0], "experiment": {"seeds": len(seeds)}}))


def overrides(run: Path) -> list[str]:
    path = run / ".hydra" / "overrides.yaml"
    if not path.is_file():
        sys.exit(f"same_digits: {path} is missing: the run's overrides are what the replay trains")
    return [str(o) for o in yaml.safe_load(path.read_text()) or []]


def replay(commit: str, args: list[str], seed: int, env: dict, seconds: int, where: Path) -> Path:
    """Train `args` from a worktree of `commit` into `where` for `seconds` (or until it ends); the replay's first seed
    dir. A replay that fails (a key the commit does not know, say) ends the script, its error named."""
    wt = where / "worktree"
    subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(wt), commit], check=True)
    out, log = where / f"replay_seed{seed}", where / "replay.log"
    cmd = [sys.executable, "-m", "lf_torchrl.train", *args, f"hydra.run.dir={out}"]
    try:
        with log.open("w") as f:
            done = subprocess.run(cmd, cwd=wt, env={**env, "PYTHONPATH": str(wt)}, timeout=seconds, stdout=f, stderr=f)
        if done.returncode != 0:
            lines = [ln.strip() for ln in log.read_text().splitlines() if ln.strip() and "HYDRA_FULL_ERROR" not in ln]
            sys.exit(
                f"same_digits: the replay at {commit[:7]} failed (exit {done.returncode}): {' | '.join(lines[-3:])}"
            )
    except subprocess.TimeoutExpired:
        pass  # stopped on purpose: the rows written so far are what is compared
    finally:
        subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(wt)], check=False)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--seconds", type=int, default=150)
    parser.add_argument("--threads", type=int, default=None, help="the replay's torch threads (the run's own)")
    parser.add_argument("--generic", action="store_true", help="on an AMD CPU, MKL's generic code")
    parser.add_argument("--out", type=Path, default=REPO / "studies" / "same_digits" / "same_digits.jsonl")
    args = parser.parse_args()
    if not (args.run / "summary.json").is_file():
        sys.exit(f"same_digits: {args.run / 'summary.json'} is missing: give a run's first seed dir")
    if args.generic and mkl.cpu_vendor() != "AuthenticAMD":
        sys.exit("same_digits: --generic is MKL's generic code on an AMD CPU; MKL runs its own kernels on this one")
    summary = json.loads((args.run / "summary.json").read_text())
    prov = summary["provenance"]
    commit = prov.get("commit")
    known = commit and subprocess.run(["git", "-C", str(REPO), "cat-file", "-e", f"{commit}^{{commit}}"]).returncode
    if not commit or known != 0:
        sys.exit(f"same_digits: {args.run}'s provenance names no commit of this repository ({commit!r})")
    seeds = summary.get("trained_with_seeds") or prov["seeds_trained_together"]  # older summaries: the latter
    theirs = overrides(args.run)
    threads_there = next((o.split("=", 1)[1] for o in theirs if o.startswith("threads=")), None)
    threads = args.threads if args.threads is not None else int(threads_there or 1) or 1  # 0: the free cores
    train_args = [o for o in theirs if not o.startswith(("threads=", "logger=", "resume="))]
    train_args += [f"threads={threads}", "logger=none"]
    env = dict(os.environ)
    if args.generic:
        env[mkl.ENV] = "generic"
    elif mkl.library() is not None:  # MKL's own kernels, whether or not the commit loads them itself
        env["LD_PRELOAD"] = " ".join(filter(None, [str(mkl.library()), env.get("LD_PRELOAD")]))
    with tempfile.TemporaryDirectory() as tmp:
        first = replay(commit, train_args, seeds[0], env, args.seconds, Path(tmp))
        per_seed = {
            f"seed{s}": compare(new / "metrics.csv", old / "metrics.csv")
            for s, new, old in zip(seeds, seed_dirs(first, seeds), seed_dirs(args.run, seeds), strict=True)
        }
    # this machine's footing for the commit's numerics (the replay trains its code); generic MKL: no path of its own
    here = footing(prov["numerics"], prov["precision"], prov.get("device", "cpu"), bool(prov.get("compiled")))
    row = {
        "run": str(args.run.resolve().relative_to(REPO)) if args.run.resolve().is_relative_to(REPO) else str(args.run),
        "commit": commit[:7],
        "recorded_there": prov.get("recorded"),  # "at training", or rebuilt from git history
        "dirty_there": prov.get("dirty"),
        "footing_there": prov["footing"],
        "cpu_there": prov.get("cpu"),
        "footing_here": here.rsplit(" MKL path", 1)[0] if args.generic else here,
        "cpu_here": cpu_model(),
        "mkl_here": "generic" if args.generic else mkl.use_mkl_kernels(),
        "env_here": {k: os.environ[k] for k in ("ATEN_CPU_CAPABILITY", "MKL_CBWR") if k in os.environ},
        "seconds": args.seconds,
        "threads_here": threads,
        "threads_there": threads_there,
        "seeds": per_seed,
        "same_digits": all(s["first_difference"] is None and s["rows_same_with_losses"] for s in per_seed.values()),
    }
    print(json.dumps(row), flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with args.out.open("a") as f:
        f.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main()
