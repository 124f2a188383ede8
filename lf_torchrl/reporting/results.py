"""A sweep's runs and their statistics: what `lf-report` and the readings study (`sensitivity.py`) read.

`load_runs` finds every run dir (a `config.yaml`) under a sweep and says what each is missing;
`per_setting` gives each setting's captures per 100,000 greedy steps and capture shares over seeds;
`claims` tests the paper's claims (V-C) over seeds, one-sided, alone and Holm-corrected: captures with
Welch's t (a rank test beside it), shares with an exact sign test over seeds.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from scipy import stats

from lf_torchrl.reporting.inference import rank_test

SETTINGS = ("case1", "case2", "case3", "noncom")
STEPS = 100_000  # captures are reported per 100,000 steps, as in the paper
ALPHA = 0.05


@dataclass
class Run:
    dir: Path
    reward: str
    algo: str
    seed: int
    curriculum_episodes: int
    reading: str = "paper"  # docs/spec.md#readings (conf/reading/); runs from before the group have the paper's keys
    eval: dict | None = None
    analysis: dict | None = None  # lf-analyze's analysis.json, when there is one
    curve: list[tuple[float, float]] = field(default_factory=list)  # (episodes, greedy captures per episode)
    wall_s: float | None = None  # the training loop's seconds, from summary.json
    provenance: dict | None = None  # what trained it (summary.json; lf_torchrl/training/provenance.py)
    problem: str | None = None  # why this run is not in the averages


def load_runs(sweep: Path, algo: str | None = "maddpg", nested: bool = False) -> list[Run]:
    """Every run dir under `sweep` (one with a config.yaml), with what is missing said, not skipped.

    `nested`: also run dirs in subfolders (`<reading>/<run>`); `algo=None` keeps every algorithm.
    """
    runs = []
    for cfg_path in sorted(sweep.glob("**/config.yaml" if nested else "*/config.yaml")):
        if any(part.startswith(".") for part in cfg_path.relative_to(sweep).parts):
            continue  # Hydra's own <run>/.hydra/config.yaml
        try:
            cfg = yaml.safe_load(cfg_path.read_text())
            run = Run(
                cfg_path.parent,
                cfg["reward"]["name"],
                cfg["algo"]["name"],
                int(cfg["seed"]),
                int(cfg["curriculum"]["episodes"]),
                (cfg.get("reading") or {}).get("name", "paper"),
            )
        except (yaml.YAMLError, KeyError, TypeError, ValueError) as err:  # another tool's config.yaml beside the runs
            what = f"no key {err}" if isinstance(err, KeyError) else type(err).__name__
            raise ValueError(f"{cfg_path}: not an lf-train run's config ({what}); move it out of {sweep}") from None
        eval_path, summary = run.dir / "eval.json", run.dir / "summary.json"
        if algo is not None and run.algo != algo:
            run.problem = f"algo {run.algo}: this report is of algo={algo}"
        elif not summary.is_file():
            run.problem = "unfinished or failed: no summary.json"
        elif not eval_path.is_file():
            run.problem = "not evaluated: no eval.json (run lf-evaluate)"
        else:
            try:
                run.eval = json.loads(eval_path.read_text())
                done = json.loads(summary.read_text())
                finished, run.wall_s, run.provenance = done.get("episodes"), done.get("wall_s"), done.get("provenance")
                if run.wall_s is not None:  # seeds trained together share one loop: each its share of it
                    run.wall_s /= len(done.get("trained_with_seeds") or [run.seed])
            except json.JSONDecodeError as err:
                run.problem = f"eval.json or summary.json unreadable ({err})"
            else:
                if run.eval.get("trained_episodes") != finished:
                    run.problem = (
                        f"stale eval.json: of a checkpoint at {run.eval.get('trained_episodes')} episodes, "
                        f"the run finished at {finished} (rerun lf-evaluate)"
                    )
                    run.eval = None
        if run.problem is None and (run.dir / "analysis.json").is_file():
            run.analysis = json.loads((run.dir / "analysis.json").read_text())
        metrics = run.dir / "metrics.csv"
        if metrics.is_file():
            with metrics.open() as f:
                run.curve = [
                    (float(r["episodes"]), float(r["eval_captures_per_episode"]))
                    for r in csv.DictReader(f)
                    if r.get("eval_captures_per_episode")
                ]
        runs.append(run)
    return runs


def mean_ci(values: list[float]) -> tuple[float, float]:
    """Mean and the half-width of its 95% t interval (0 for a single value)."""
    x = np.asarray(values, dtype=float)
    if len(x) < 2:
        return float(x.mean()) if len(x) else math.nan, 0.0
    return float(x.mean()), float(stats.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x)))


def per_setting(runs: list[Run]) -> dict[str, dict]:
    """Per reward setting: each good seed's captures per 100k steps, leader and follower shares."""
    table = {}
    for setting in SETTINGS:
        good = [r for r in runs if r.reward == setting and r.eval is not None]
        per_100k = [r.eval["trained"]["captures"] * STEPS / r.eval["trained"]["steps"] for r in good]
        leader = [r.eval["trained"]["leader_captures_per_episode"] for r in good]
        total = [r.eval["trained"]["captures_per_episode"] for r in good]
        random_100k = [r.eval["random"]["captures"] * STEPS / r.eval["random"]["steps"] for r in good]
        # Shares exist only for seeds that caught something; a seed with no capture has no share.
        shares = [(lead / t, r.seed) for lead, t, r in zip(leader, total, good, strict=True) if t > 0]
        table[setting] = {
            "seeds": [r.seed for r in good],
            "captures_per_100k": per_100k,
            "leader_share_per_seed": [sh for sh, _ in shares],
            "follower_share_per_seed": [1.0 - sh for sh, _ in shares],
            "seeds_without_captures": [r.seed for r, t in zip(good, total, strict=True) if t <= 0],
            # One share estimator everywhere: the mean of the seeds' shares (the tests' unit is the seed).
            "leader_share": float(np.mean([sh for sh, _ in shares])) if shares else math.nan,
            "random_per_100k": random_100k,
        }
    return table


def welch(a: list[float], b: list[float], greater: bool = True) -> tuple[float, bool]:
    """One-sided Welch t-test p-value that mean(a) > mean(b) (or <), and whether it holds at ALPHA."""
    if len(a) < 2 or len(b) < 2:
        return math.nan, False
    res = stats.ttest_ind(a, b, equal_var=False, alternative="greater" if greater else "less")
    p = float(res.pvalue)
    return p, bool(p < ALPHA)


def rank(a: list[float], b: list[float]) -> float:
    """One-sided Mann-Whitney U p-value that a tends to exceed b, exact (`inference.rank_test`): the rank test
    beside Welch, robust to a seed far from the rest."""
    return rank_test(a, b)[0]


def sign_test(shares: list[float], threshold: float = 0.5) -> tuple[float, bool]:
    """Exact one-sided sign test over seeds that most seeds' share exceeds `threshold`, and whether it holds
    at ALPHA. A seed's share is bounded and, across seeds, often bimodal: the seed is the unit, counted
    above or below the threshold (ties dropped), not averaged into a t statistic whose tiny variance would
    make a tiny p. With n seeds the smallest p is 2^-n (10 seeds: 0.00098)."""
    above = sum(s > threshold for s in shares)
    n = sum(s != threshold for s in shares)
    if n < 2:
        return math.nan, False
    p = float(stats.binomtest(above, n, 0.5, alternative="greater").pvalue)
    return p, bool(p < ALPHA)


def share_interval(shares: list[float]) -> tuple[float, float, float]:
    """Mean of the seeds' shares and its 95% percentile-bootstrap interval over seeds (fixed resampling
    seed, so a report is reproducible); NaN bounds with fewer than 2 seeds. Stays inside [0, 1]."""
    x = np.asarray(shares, dtype=float)
    if len(x) < 2:
        return (float(x.mean()) if len(x) else math.nan), math.nan, math.nan
    if np.ptp(x) == 0:
        return float(x[0]), float(x[0]), float(x[0])
    res = stats.bootstrap((x,), np.mean, n_resamples=9999, method="percentile", rng=np.random.default_rng(0))
    return float(x.mean()), float(res.confidence_interval.low), float(res.confidence_interval.high)


def holm(pvalues: list[float]) -> list[float]:
    """Holm-Bonferroni adjusted p-values, in the given order; NaN stays NaN and is not counted.

    By hand because scipy offers only the Benjamini-Hochberg FDR control, and this family-wise
    correction is the one for "does each claim hold"; statsmodels is not worth a dependency for it.
    """
    order = sorted((p, i) for i, p in enumerate(pvalues) if not math.isnan(p))
    adjusted, running = [math.nan] * len(pvalues), 0.0
    for rank, (p, i) in enumerate(order):
        running = max(running, min(1.0, (len(order) - rank) * p))
        adjusted[i] = running
    return adjusted


FOLLOWERS_CONTRAST = "case2: the followers' share is above non-COM's and case1's"
FOLLOWERS_MAJORITY = "case2: most captures are the followers'"  # a side figure: with 3 followers it can hardly fail


def claims(table: dict[str, dict]) -> list[dict]:
    """The paper's claims (V-C), each with its test over seeds and the settings it reads. Captures: Welch's
    t, one-sided, with the exact Mann-Whitney rank test's p beside it (`p_rank`); the leader's share in case 1:
    the exact sign test; the followers' claim in case 2 as a contrast that can fail: their share in case 2 above
    their share in non-COM and in case 1 (both, exact rank tests over seeds: the larger p). Holm's correction
    runs over the claims given (`holm_over`); the followers' majority (`side_claims`) is not among them."""

    def captures(a: str, b: str, name: str) -> dict:
        x, y = table[a]["captures_per_100k"], table[b]["captures_per_100k"]
        p, holds = welch(x, y)
        return {"claim": name, "test": "Welch t, one-sided", "settings": (a, b), "p": p, "holds": holds,
                "p_rank": rank(x, y)}  # fmt: skip

    def share(setting: str, who: str, name: str) -> dict:
        p, holds = sign_test(table[setting][f"{who}_share_per_seed"])
        return {"claim": name, "test": f"sign test, {who} share > 0.5", "settings": (setting,), "p": p,
                "holds": holds, "p_rank": math.nan}  # fmt: skip

    def contrast(name: str) -> dict:
        mine = table["case2"]["follower_share_per_seed"]
        p = max(rank(mine, table[other]["follower_share_per_seed"]) for other in ("noncom", "case1"))
        return {"claim": name, "test": "Mann-Whitney U, exact, vs each", "settings": ("case2", "noncom", "case1"),
                "p": p, "holds": bool(p < ALPHA), "p_rank": p}  # fmt: skip

    out = [captures(case, "noncom", f"{case} captures more than non-COM") for case in ("case1", "case2", "case3")]
    out.append(share("case1", "leader", "case1: most captures are the leader's"))
    out.append(contrast(FOLLOWERS_CONTRAST))
    out += [captures("case3", other, f"case3 captures more than {other}") for other in ("case1", "case2")]
    return holm_over(out, [True] * len(out))


def side_claims(table: dict[str, dict]) -> list[dict]:
    """Claims reported beside the family, not in it: the followers' majority of case 2's captures (sign test)."""
    p, holds = sign_test(table["case2"]["follower_share_per_seed"])
    return [{"claim": FOLLOWERS_MAJORITY, "test": "sign test, follower share > 0.5", "p": p, "holds": holds}]


def holm_over(tested: list[dict], family: list[bool]) -> list[dict]:
    """Holm-adjust the claims in the family (`p_holm`, `holds_holm`); the rest get NaN and no verdict."""
    adjusted = iter(holm([c["p"] for c, own in zip(tested, family, strict=True) if own]))
    for c, own in zip(tested, family, strict=True):
        c["p_holm"] = next(adjusted) if own else math.nan
        c["holds_holm"] = bool(c["p_holm"] < ALPHA)
    return tested


def intervention_table(runs: list[Run]) -> dict[str, dict[str, tuple[float, float]]]:
    """Capture change per lf-analyze intervention and setting: (mean, 95% CI) over the analysed seeds."""
    table: dict[str, dict[str, tuple[float, float]]] = {}
    for setting in SETTINGS:
        found = [r.analysis["intervention_change"] for r in runs if r.reward == setting and r.analysis]
        if found:
            keys = [k for k in found[0] if k != "kept/push_kept"]
            table[setting] = {k: mean_ci([f[k] for f in found]) for k in keys}
    return table
