"""Refuse to train more runs into a study on another footing than the runs it holds (issue 22: one study, one
footing). The study scripts run it from the worktree that will train, so it reads that commit's numerics.

    python scripts/footing_guard.py <sweep dir> <precision> <algo> [<algo> ...]

For each algorithm: the footing this checkout trains here (`provenance.footing`: numerics, precision, matmul
kind) against the footings of the sweep's runs of that algorithm and precision (summary.json -> provenance).
Exits 2 with one line naming both when they differ, or when the sweep's runs already disagree; an algorithm
with no runs there yet passes. A footing of the sweep's that differs from this one by its label only passes too:
where a replay of one of its runs here (scripts/same_digits.py, studies/same_digits/same_digits.jsonl) trained the
same digits as it, from this footing, and none trained other ones.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from lf_torchrl.algorithms import ALGORITHMS

try:  # the training worktree's layout: the packaged one, or a commit from before it
    from lf_torchrl.training.provenance import footing
except ImportError:
    from lf_torchrl.provenance import footing

RECORDS = Path(__file__).resolve().parents[1] / "studies" / "same_digits" / "same_digits.jsonl"


def held(sweep: Path, algo: str, precision: str) -> dict[str, int]:
    """Footing -> how many of the sweep's runs of `algo` in `precision` it trained."""
    out: dict[str, int] = {}
    for path in sorted(sweep.rglob("summary.json")):
        summary = json.loads(path.read_text())
        if summary.get("algo") == algo and summary.get("precision") == precision:
            key = (summary.get("provenance") or {}).get("footing", "unrecorded")
            out[key] = out.get(key, 0) + 1
    return out


def same_digits(records: Path, here: str) -> set[str]:
    """The footings whose runs a replay on `here` trained bit for bit, less any a replay on `here` did not."""
    lines = records.read_text().splitlines() if records.is_file() else []
    proven, refuted = set(), set()
    for row in (json.loads(line) for line in lines if line.strip()):
        if row.get("footing_here") == here:
            (proven if row["same_digits"] else refuted).add(row["footing_there"])
    return proven - refuted


def refusal(sweep: Path, precision: str, algos: list[str], records: Path = RECORDS) -> str | None:
    """Why this checkout must not train `algos` into `sweep` (one line), or None."""
    for algo in algos:
        here = footing(ALGORITHMS[algo].numerics, precision)
        there = held(sweep, algo, precision)
        if there and set(there) - {here} - same_digits(records, here):
            runs = ", ".join(f"{k} ({n} runs)" for k, n in there.items())
            return f"footing_guard: {algo} here trains '{here}'; {sweep}'s {algo} runs: {runs}"
    return None


def main() -> int:
    if len(sys.argv) < 4:
        print(__doc__.split("\n\n")[1], file=sys.stderr)
        return 2
    why = refusal(Path(sys.argv[1]), sys.argv[2], sys.argv[3:])
    if why:
        print(why, file=sys.stderr)
    return 2 if why else 0


if __name__ == "__main__":
    sys.exit(main())
