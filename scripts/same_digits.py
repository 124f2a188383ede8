"""Does this machine train the digits of a committed run? Retrain the start of it here, from a worktree of the commit
that trained it, with its overrides and its population, and compare its metrics.csv row by row, every seed, bit for
bit (the timing columns left out). A footing names the machine's matmul kind; this says whether two kinds make the
same digits, so that one study column can grow on either (issue 22: one footing).

    python scripts/same_digits.py <run dir> [--seconds 150] [--generic] [--out outputs/footings/same_digits.jsonl]

<run dir> is the population's first seed (`outputs/sensitivity/paper/case2_mappo_seed0`). The replay runs at
--threads (1; the run's own are recorded beside) for --seconds, then stops. On an AMD CPU the
commit may predate `lf_torchrl/mkl.py`: MKL's own kernels are then preloaded (LD_PRELOAD) as today's package loads
them, or not with --generic (MKL's generic code: the control, whose digits should differ). Prints one JSON line,
also appended to --out: the run, its footing, this machine's, how many rows of each seed matched, and the first
row and columns that did not.
"""

from __future__ import annotations

import lf_torchrl  # noqa: F401  (before torch: on an AMD CPU, MKL's own kernels, as the replay will have them)

# isort: split
import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from lf_torchrl import mkl
from lf_torchrl.provenance import cpu_model, footing

TIMING = {"wall_s", "frames_per_s"}  # the host's, not the training's
REPO = Path(__file__).resolve().parents[1]


def compare(new: Path, old: Path) -> dict:
    """How many rows of two metrics.csv files agree in every column but the timing ones, from the first on, and how
    many of those carry losses (rows after the first update); the first row that does not (1-based) and its
    columns, or None."""
    a, b = (list(csv.DictReader(p.open())) for p in (new, old))
    same = 0
    for x, y in zip(a, b, strict=False):
        bad = [k for k in y if k not in TIMING and x.get(k, "") != y[k]]  # a column not written yet is empty
        if bad:
            break
        same += 1
    else:
        bad = []
    trained = sum(1 for y in b[:same] if any(v for k, v in y.items() if k.startswith("loss_")))
    difference = {"row": same + 1, "columns": bad} if bad else None
    return {"rows_same": same, "rows_same_with_losses": trained, "first_difference": difference}


def seed_dirs(first: Path, seeds: list[int]) -> list[Path]:
    """The population's seed dirs from its first one (`..._seed0` -> `..._seed1`, as lf-train names them)."""
    stem = first.name[: -len(f"seed{seeds[0]}")]
    return [first.parent / f"{stem}seed{s}" for s in seeds] if len(seeds) > 1 else [first]


def replay(run: Path, seed: int, seconds: int, generic: bool, threads: int, where: Path) -> Path:
    """Train the run's config from a worktree of its commit into `where` for `seconds`; the replay's first seed dir.
    A replay that stops by itself before then (a key the commit does not know, say) ends the script, its error
    named."""
    commit = json.loads((run / "summary.json").read_text())["provenance"]["commit"]
    overrides = [o for o in _overrides(run) if not o.startswith(("threads=", "logger=", "resume="))]
    wt = where / "worktree"
    subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(wt), commit], check=True)
    env = dict(os.environ, PYTHONPATH=str(wt))
    if mkl.library() is not None and not generic:  # MKL's own kernels, whether or not the commit loads them itself
        env["LD_PRELOAD"] = str(mkl.library())
    if generic:
        env["LF_TORCHRL_MKL_AMD"] = "generic"
    out = where / f"replay_seed{seed}"
    cmd = [sys.executable, "-m", "lf_torchrl.train", *overrides, f"threads={threads}", "logger=none"]
    cmd.append(f"hydra.run.dir={out}")
    log = where / "replay.log"
    try:
        with log.open("w") as f:
            done = subprocess.run(cmd, cwd=wt, env=env, timeout=seconds, stdout=f, stderr=subprocess.STDOUT)
        lines = [ln.strip() for ln in log.read_text().splitlines() if ln.strip() and "HYDRA_FULL_ERROR" not in ln]
        last = " | ".join(lines[-3:]) or "(no output)"
        sys.exit(f"same_digits: the replay at {commit[:7]} stopped by itself (exit {done.returncode}): {last}")
    except subprocess.TimeoutExpired:
        pass  # stopped on purpose: the rows written so far are what is compared
    finally:
        subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(wt)], check=False)
    return out


def _overrides(run: Path) -> list[str]:
    path = run / ".hydra" / "overrides.yaml"
    if not path.is_file():
        sys.exit(f"same_digits: {path} is missing: the run's overrides are what the replay trains")
    lines = path.read_text().splitlines()
    return [line[2:].strip() for line in lines if line.startswith("- ")]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--seconds", type=int, default=150)
    parser.add_argument("--threads", type=int, default=1, help="the replay's torch threads")
    parser.add_argument("--generic", action="store_true", help="on an AMD CPU, MKL's generic code (the control)")
    parser.add_argument("--out", type=Path, default=REPO / "outputs" / "footings" / "same_digits.jsonl")
    args = parser.parse_args()
    if not (args.run / "summary.json").is_file():
        sys.exit(f"same_digits: {args.run / 'summary.json'} is missing: give a run's first seed dir")
    _overrides(args.run)  # before a worktree is made
    summary = json.loads((args.run / "summary.json").read_text())
    prov = summary["provenance"]
    seeds = summary.get("trained_with_seeds") or prov["seeds_trained_together"]  # older summaries: the latter
    with tempfile.TemporaryDirectory() as tmp:
        first = replay(args.run, seeds[0], args.seconds, args.generic, args.threads, Path(tmp))
        per_seed = {
            f"seed{s}": compare(new / "metrics.csv", old / "metrics.csv")
            for s, new, old in zip(seeds, seed_dirs(first, seeds), seed_dirs(args.run, seeds), strict=True)
            if (new / "metrics.csv").is_file()
        }
    here = footing(prov["numerics"], prov["precision"])  # the commit's numerics: the replay trains its code
    row = {
        "run": str(args.run.resolve().relative_to(REPO)) if args.run.resolve().is_relative_to(REPO) else str(args.run),
        "commit": prov["commit"][:7],
        "footing_there": prov["footing"],
        "cpu_there": prov.get("cpu"),
        "footing_here": here.rsplit(" MKL path", 1)[0] if args.generic else here,  # generic: no MKL path of its own
        "cpu_here": cpu_model(),
        "seconds": args.seconds,
        "threads_here": args.threads,
        "env_here": {k: os.environ[k] for k in ("ATEN_CPU_CAPABILITY", "MKL_CBWR") if k in os.environ},
        "mkl_here": "generic" if args.generic else mkl.use_mkl_kernels(),
        "threads_there": next((o.split("=", 1)[1] for o in _overrides(args.run) if o.startswith("threads=")), None),
        "seeds": per_seed,
        "same_digits": bool(per_seed)
        and all(s["first_difference"] is None and s["rows_same_with_losses"] for s in per_seed.values()),
    }
    print(json.dumps(row), flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with args.out.open("a") as f:
        f.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main()
