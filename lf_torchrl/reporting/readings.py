"""The readings study's numbers (docs/spec.md#readings): runs split into columns (one per reading of MADDPG, one
per other algorithm under the paper reading), each column's claims (`report.claims`, its own Holm family) with their
effects, each column against its base column, the grid against itself, and the channel per column.
`lf_torchrl.reporting.sensitivity` writes them out.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from scipy import stats

from lf_torchrl.algorithms import ALGORITHMS
from lf_torchrl.config import READINGS_FOR_ONE_REWARD
from lf_torchrl.reporting.inference import corrected, one_sided_bound
from lf_torchrl.reporting.manifest import base_of, counts_events
from lf_torchrl.reporting.results import (
    ALPHA,
    SETTINGS,
    Run,
    claims,
    holm_over,
    load_runs,
    mean_ci,
    per_setting,
    share_interval,
)


def column_of(run: Run) -> str:
    """The matrix column of a run: its reading (MADDPG), or its algorithm (under the paper reading)."""
    if run.algo == "maddpg":
        return run.reading
    return run.algo if run.reading == "paper" else f"{run.reading}+{run.algo}"


def welch_diff(a: list[float], b: list[float]) -> tuple[float, float]:
    """mean(a) - mean(b) and the half-width of its 95% Welch interval (NaN with fewer than 2 each)."""
    if len(a) < 2 or len(b) < 2:
        return (float(np.mean(a) - np.mean(b)) if a and b else math.nan), math.nan
    va, vb = np.var(a, ddof=1) / len(a), np.var(b, ddof=1) / len(b)
    df = (va + vb) ** 2 / (va**2 / (len(a) - 1) + vb**2 / (len(b) - 1)) if va + vb > 0 else 1.0
    return float(np.mean(a) - np.mean(b)), float(stats.t.ppf(0.975, df) * math.sqrt(va + vb))


def effects(table: dict[str, dict]) -> list[tuple[float, float | tuple[float, float], str]]:
    """Each claim's effect, in `report.claims` order: a capture difference with the lower bound of its one-sided
    95% Welch interval, the mean of the seeds' leader shares with its 95% bootstrap interval (low, high), or the
    followers' share contrast with its one-sided bound (low, NaN)."""
    cap = {s: table[s]["captures_per_100k"] for s in SETTINGS}

    def share(setting: str, who: str) -> tuple[float, tuple[float, float], str]:
        mean, low, high = share_interval(table[setting][f"{who}_share_per_seed"])
        return mean, (low, high), f"{who} share"

    def contrast() -> tuple[float, tuple[float, float], str]:  # the weaker of the two share differences
        mine = table["case2"]["follower_share_per_seed"]
        others = [table[o]["follower_share_per_seed"] for o in ("noncom", "case1")]
        if not mine or not all(others):
            return math.nan, (math.nan, math.nan), "follower share difference"
        diff, low = min(one_sided_bound(mine, o) for o in others)
        return diff, (low, math.nan), "follower share difference"

    out = [(*capture_bound(cap[c], cap["noncom"]), "captures / 100k") for c in ("case1", "case2", "case3")]
    out += [share("case1", "leader"), contrast()]
    out += [(*capture_bound(cap["case3"], cap[o]), "captures / 100k") for o in ("case1", "case2")]
    return out


def capture_bound(a: list[float], b: list[float]) -> tuple[float, float]:
    """mean(a) - mean(b) and the lower bound of its one-sided 95% Welch interval (the claims are one-sided)."""
    if len(a) < 2 or len(b) < 2:
        return (float(np.mean(a) - np.mean(b)) if a and b else math.nan), math.nan
    return one_sided_bound(a, b)


def load_columns(
    sweep: Path, paper: Path | None = None, order: list[str] | None = None, also: list[Path] | None = None
) -> dict[str, list[Run]]:
    """Runs per column, in `order` (a manifest's; then the paper column, the other readings and the other
    algorithms, each by name); the paper column from `paper` if the sweep has none; the runs of the folders in
    `also` (another study's) join the columns they belong to."""
    runs = load_runs(sweep, algo=None, nested=True)
    for folder in also or []:
        if not folder.is_dir():
            raise FileNotFoundError(f"{sweep / 'manifest.yaml'}: also: no study dir {folder}")
        if folder.resolve() == sweep.resolve() or sweep.resolve() in folder.resolve().parents:
            raise ValueError(f"{sweep / 'manifest.yaml'}: also: {folder} is this study's own (its runs count once)")
        runs += load_runs(folder, algo=None, nested=True)
    if paper is not None and not any(column_of(r) == "paper" for r in runs):
        runs += [r for r in load_runs(paper, "maddpg") if r.reading == "paper"]
    found: dict[str, list[Run]] = {}
    for r in runs:
        found.setdefault(column_of(r), []).append(r)
    given = [c for c in order or [] if c in found]
    rest = sorted(set(found) - set(given), key=lambda c: (c != "paper", c in ALGORITHMS, c))
    return {c: found[c] for c in given + rest}


def matrix(columns: dict[str, list[Run]]) -> dict[str, dict]:
    """Per column: the table, the tested claims with their effects, the seeds per setting and any borrowed settings."""
    out = {}
    paper = [r for r in columns.get("paper", []) if r.eval is not None]
    for col, runs in columns.items():
        good = [r for r in runs if r.eval is not None]
        borrowed = []
        if col in READINGS_FOR_ONE_REWARD:
            own = READINGS_FOR_ONE_REWARD[col]
            borrowed = sorted({r.reward for r in paper if r.reward != own})
            good = [r for r in good if r.reward == own] + [r for r in paper if r.reward != own]
        table = per_setting(good)
        tested = claims(table)
        for c, (value, ci, unit) in zip(tested, effects(table), strict=True):
            c["effect"], c["effect_ci"], c["unit"] = value, ci, unit
            c["repeat"] = set(c["settings"]) <= set(borrowed)  # only borrowed runs: the paper column's test again
        holm_over(tested, [not c["repeat"] for c in tested])  # each column its own family of its own tests
        out[col] = {"table": table, "claims": tested, "borrowed": borrowed, "footing": footings(good)}
    return out


def footings(runs: list[Run]) -> dict[str, list[str]]:
    """What trained a column's runs: footing -> the runs' names (`unrecorded` where a summary has none)."""
    found: dict[str, list[str]] = {}
    for r in runs:
        label = (r.provenance or {}).get("footing", "unrecorded")
        found.setdefault(label, []).append(r.dir.name)
    return dict(sorted(found.items()))


def own_tests(col: dict, key: str = "holds_holm") -> tuple[int, int]:
    """(claims that hold by `key`, claims tested) among a column's own tests: repeats are not counted. `key`:
    `holds_holm` (Holm within the column), `holds_matrix` (Holm over the matrix), `holds_bh` (BH over it)."""
    own = [c for c in col["claims"] if not c["repeat"] and not math.isnan(c["p"])]
    return sum(c[key] for c in own), len(own)


def matrix_wide(tested: dict[str, dict]) -> dict[str, dict]:
    """Every column's own tests as one family: Holm's family-wise correction (`p_holm_matrix`, `holds_matrix`)
    and Benjamini-Hochberg's false discovery rate (`p_bh_matrix`, `holds_bh`) over the whole matrix."""
    own = [c for col in tested.values() for c in col["claims"] if not c["repeat"] and not math.isnan(c["p"])]
    for method, p_key, holds_key in (("holm", "p_holm_matrix", "holds_matrix"), ("bh", "p_bh_matrix", "holds_bh")):
        for c, p in zip(own, corrected([c["p"] for c in own], method), strict=True):
            c[p_key], c[holds_key] = p, bool(p < ALPHA)
    for col in tested.values():
        for c in col["claims"]:
            c.setdefault("p_holm_matrix", math.nan)
            c.setdefault("holds_matrix", False)
            c.setdefault("p_bh_matrix", math.nan)
            c.setdefault("holds_bh", False)
    return tested


def channel(runs: list[Run]) -> dict[str, dict[str, tuple[float, float] | None]]:
    """Per COM setting, from analysis.json: the cost of forcing "free" (captures/episode), speaker and listener bits."""
    out = {}
    for setting in ("case1", "case2", "case3"):
        found = [r.analysis for r in runs if r.reward == setting and r.analysis]
        info = [a["information"] for a in found if a.get("information")]
        out[setting] = {
            "free_cost": mean_ci([-a["intervention_change"]["free/push_kept"] for a in found]) if found else None,
            "speaker_bits": mean_ci([i["speaker_bits"] for i in info]) if info else None,
            "listener_bits": mean_ci([float(np.mean(i["listener_bits_per_follower"])) for i in info]) if info else None,
            "seeds": len(found),
        }
    return out


def welch_rows(a: dict[str, dict], b: dict[str, dict], settings: tuple[str, ...] = SETTINGS) -> list[dict]:
    """Captures per 100k of table `a` against table `b` (`per_setting`), per setting with runs on both
    sides: the means, the difference with its 95% Welch interval and the two-sided Welch p."""
    rows = []
    for s in settings:
        x, y = a[s]["captures_per_100k"], b[s]["captures_per_100k"]
        if not x or not y:
            continue
        diff, ci = welch_diff(x, y)
        p = float(stats.ttest_ind(x, y, equal_var=False).pvalue) if len(x) > 1 and len(y) > 1 else math.nan
        rows.append(
            {
                "setting": s,
                "n": (len(x), len(y)),
                "means": (float(np.mean(x)), float(np.mean(y))),
                "diff": diff,
                "ci": ci,
                "p": p,
            }
        )
    return rows


def against_base(tested: dict[str, dict]) -> dict[str, dict]:
    """Each column's own runs against its base column's (`manifest.base_of`: the paper column, or the reading it
    extends, respawn for respawn_narrow, so that events meet events), per setting (`welch_rows`). Left out:
    settings a column borrows from the paper column, columns whose base has no runs, and events against steps."""
    out = {}
    for c, t in tested.items():
        base = base_of(c, list(tested))
        events_meet_steps = counts_events(c) != counts_events(base)  # respawn: no base
        if c == "paper" or base not in tested or events_meet_steps:
            continue
        settings = tuple(s for s in SETTINGS if s not in t["borrowed"])
        out[c] = {"base": base, "rows": welch_rows(t["table"], tested[base]["table"], settings)}
    return out


def grid_against_itself(tested: dict[str, dict], columns: dict[str, list[Run]], paper: Path | None) -> dict | None:
    """The same configs trained twice: the sweep's own paper column (the study's footing) against the grid
    in `paper` (another code version and precision), per setting (`welch_rows`); None unless both exist.
    (`load_columns` takes the paper column from `paper` only when the sweep has none of its own.)"""
    if paper is None or "paper" not in tested:
        return None
    if any(paper.resolve() in r.dir.resolve().parents for r in columns["paper"]):
        return None  # the paper column is the grid itself
    grid = [r for r in load_runs(paper, "maddpg") if r.reading == "paper" and r.eval is not None]
    return {
        "rows": welch_rows(tested["paper"]["table"], per_setting(grid)),
        "footings": (tested["paper"]["footing"], footings(grid)),
    }
