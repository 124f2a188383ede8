"""Two sets of runs of one setting compared: each seed's greedy captures per 100k steps (eval.json), the
difference of the means with its 95% Welch interval, Welch's two-sided p and Mann-Whitney's.

    python scripts/welch_cells.py studies/round_checks/round_check studies/paper_grid --reward case2
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from scipy import stats

from lf_torchrl.reporting.readings import welch_diff
from lf_torchrl.reporting.results import load_runs, per_setting


def cell(sweep: Path, reward: str, algo: str) -> dict:
    runs = [r for r in load_runs(sweep, None) if r.algo == algo]  # a sweep dir may hold other algorithms' cells
    bad = [f"{r.dir}: {r.problem}" for r in runs if r.reward == reward and r.problem]
    if bad:
        raise SystemExit("welch_cells: " + "; ".join(bad))
    row = per_setting(runs)[reward]
    if not row["seeds"]:
        raise SystemExit(f"welch_cells: no evaluated {algo} x {reward} run under {sweep}")
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("new", type=Path)
    parser.add_argument("base", type=Path)
    parser.add_argument("--reward", default="case2")
    parser.add_argument("--algo", default="maddpg")
    args = parser.parse_args()
    a, b = cell(args.new, args.reward, args.algo), cell(args.base, args.reward, args.algo)
    x, y = a["captures_per_100k"], b["captures_per_100k"]
    diff, half = welch_diff(x, y)
    out = {
        "reward": args.reward,
        "new": {"dir": str(args.new), "seeds": a["seeds"], "captures_per_100k": [round(v) for v in x]},
        "base": {"dir": str(args.base), "seeds": b["seeds"], "captures_per_100k": [round(v) for v in y]},
        "base_range": [round(min(y)), round(max(y))],
        "difference": round(diff),
        "ci95_half_width": round(half),
        "welch_p": float(stats.ttest_ind(x, y, equal_var=False).pvalue),
        "mann_whitney_p": float(stats.mannwhitneyu(x, y, alternative="two-sided").pvalue),
        "leader_share_new": round(a["leader_share"], 4),
        "leader_share_base": round(b["leader_share"], 4),
    }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
