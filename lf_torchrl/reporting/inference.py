"""Inference over seeds and over trainings, labelled by what it is.

- `rank_test`: one-sided Mann-Whitney U, exact (every split of the pooled seeds; by enumeration where seeds tie);
- `corrected`: a matrix-wide family-wise (Holm) or false-discovery (Benjamini-Hochberg) correction;
- `one_sided_bound`: the lower bound that goes with a one-sided Welch test (not a two-sided interval beside it);
- `iqm` and `stratified_bootstrap`, `probability_of_improvement`: the aggregates of Agarwal et al. (2021), on
  scipy (rliable pins an older stack than this project's);
- `variance_components`, `interaction_test`, `stratified_difference`: the same configs trained several times,
  each training a stratum: between-training against within-training (seed) variance, training x setting, and a
  claim on the pooled seeds with training as a stratum.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from scipy import stats

ALPHA = 0.05


def rank_test(a: Sequence[float], b: Sequence[float]) -> tuple[float, str]:
    """One-sided p that `a` tends to exceed `b`, and how it was computed: scipy's exact Mann-Whitney where no
    values tie, else the exact permutation distribution of U by enumeration (the normal approximation scipy
    falls back to is never used)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if len(a) < 2 or len(b) < 2:
        return math.nan, "n/a"
    pooled = np.concatenate([a, b])
    if len(np.unique(pooled)) == len(pooled):
        return float(stats.mannwhitneyu(a, b, alternative="greater", method="exact").pvalue), "Mann-Whitney U, exact"
    res = stats.permutation_test(
        (a, b),
        lambda x, y, axis: stats.mannwhitneyu(x, y, axis=axis, method="asymptotic").statistic,
        permutation_type="independent",
        alternative="greater",
        n_resamples=math.inf,
        vectorized=True,
    )
    return float(res.pvalue), "Mann-Whitney U, exact permutation (ties)"


def corrected(pvalues: Sequence[float], method: str = "holm") -> list[float]:
    """Adjusted p values over one family, in the given order; NaN stays NaN and is not counted. `holm`:
    family-wise error (Holm-Bonferroni, by hand: scipy has none); `bh`: false discovery rate (scipy's
    Benjamini-Hochberg)."""
    idx = [i for i, p in enumerate(pvalues) if not math.isnan(p)]
    out = [math.nan] * len(pvalues)
    if not idx:
        return out
    ps = np.array([pvalues[i] for i in idx])
    if method == "bh":
        adj = stats.false_discovery_control(ps, method="bh")
    elif method == "holm":
        order = np.argsort(ps, kind="stable")
        adj, running = np.empty_like(ps), 0.0
        for rank, j in enumerate(order):
            running = max(running, min(1.0, (len(ps) - rank) * ps[j]))
            adj[j] = running
    else:
        raise ValueError(f"correction {method!r}: holm or bh")
    for i, p in zip(idx, adj, strict=True):
        out[i] = float(p)
    return out


def one_sided_bound(a: Sequence[float], b: Sequence[float], level: float = 0.95) -> tuple[float, float]:
    """mean(a) - mean(b) and the lower bound of its one-sided Welch interval at `level`: what a one-sided test
    of a > b at 1 - level rejects exactly when the bound is above 0."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    diff = float(a.mean() - b.mean())
    if len(a) < 2 or len(b) < 2:
        return diff, math.nan
    va, vb = a.var(ddof=1) / len(a), b.var(ddof=1) / len(b)
    if va + vb == 0:
        return diff, diff
    df = (va + vb) ** 2 / (va**2 / (len(a) - 1) + vb**2 / (len(b) - 1))
    return diff, diff - float(stats.t.ppf(level, df)) * math.sqrt(va + vb)


def iqm(values: Sequence[float] | np.ndarray) -> float | np.ndarray:
    """The interquartile mean of the last axis: the mean of its middle 50% (scipy's 25% trimmed mean)."""
    return stats.trim_mean(np.asarray(values, float), 0.25, axis=-1)


def stratified_bootstrap(
    strata: Sequence[Sequence[float]],
    statistic: Callable[[list[np.ndarray]], float | np.ndarray],
    resamples: int = 2000,
    level: float = 0.95,
    seed: int = 0,
) -> tuple[float, float, float]:
    """`statistic` of the strata and its percentile interval, resampling each stratum's values (seeds) within
    the stratum (a setting, a training), as Agarwal et al. do over tasks. A fixed seed: a report repeats.

    `statistic` reduces the last axis of each stratum's array: it is given the strata once as they are and once
    with every resample a row, so that the resamples are one call of it (the draws are made one resample at a
    time, in the order a loop over resamples would make them)."""
    rng = np.random.default_rng(seed)
    arrays = [np.asarray(s, float) for s in strata]
    point = statistic(arrays)
    picks = [[rng.integers(0, len(s), len(s)) for s in arrays] for _ in range(resamples)]
    draws = statistic([s[np.stack([p[i] for p in picks])] for i, s in enumerate(arrays)])
    if np.shape(draws) != (resamples,):
        raise ValueError(
            f"stratified_bootstrap: the statistic gave shape {np.shape(draws)} for {resamples} resamples: it must "
            "reduce the last axis of each stratum's array (e.g. s[0].mean(axis=-1), not float(s[0].mean()))"
        )
    low, high = np.quantile(draws, [(1 - level) / 2, (1 + level) / 2])
    return float(point), float(low), float(high)


def probability_of_improvement(x: Sequence[float] | np.ndarray, y: Sequence[float] | np.ndarray) -> float | np.ndarray:
    """P(X > Y) + P(X = Y) / 2 over every pair of a seed of x and a seed of y (the Mann-Whitney U over n m), along
    the last axis."""
    x, y = np.asarray(x, float)[..., :, None], np.asarray(y, float)[..., None, :]
    return ((x > y) + 0.5 * (x == y)).mean(axis=(-2, -1))


def variance_components(groups: Sequence[Sequence[float]]) -> dict[str, float]:
    """One-way random-effects ANOVA over trainings (groups of seeds): the within-training (seed) variance, the
    between-training variance (method of moments, n0 for unequal sizes; floored at 0) and the F test that the
    trainings' means differ."""
    groups = [np.asarray(g, float) for g in groups if len(g)]
    k, n = len(groups), sum(len(g) for g in groups)
    grand = np.concatenate(groups).mean()
    ss_between = sum(len(g) * (g.mean() - grand) ** 2 for g in groups)
    ss_within = sum(((g - g.mean()) ** 2).sum() for g in groups)
    ms_between, ms_within = ss_between / (k - 1), ss_within / (n - k)
    n0 = (n - sum(len(g) ** 2 for g in groups) / n) / (k - 1)
    f = ms_between / ms_within if ms_within > 0 else math.inf
    return {
        "within": float(ms_within),
        "between": float(max(0.0, (ms_between - ms_within) / n0)),
        "f": float(f),
        "p": float(stats.f.sf(f, k - 1, n - k)),
    }


def _rss(design: np.ndarray, y: np.ndarray) -> tuple[float, int]:
    beta, *_ = np.linalg.lstsq(design, y, rcond=None)
    resid = y - design @ beta
    return float(resid @ resid), int(np.linalg.matrix_rank(design))


def interaction_test(cells: dict[tuple[str, str], Sequence[float]]) -> dict[str, float]:
    """Does the effect of the setting depend on the training? Two-way least squares over (training, setting) cells
    of seeds: the additive model against the one with a mean per cell, an F test on the interaction."""
    rows = [(t, s, v) for (t, s), values in cells.items() for v in values]
    trainings = sorted({t for t, _, _ in rows})
    settings = sorted({s for _, s, _ in rows})
    y = np.array([v for _, _, v in rows])
    ones = np.ones((len(rows), 1))
    t_cols = np.array([[t == x for x in trainings[1:]] for t, _, _ in rows], float).reshape(len(rows), -1)
    s_cols = np.array([[s == x for x in settings[1:]] for _, s, _ in rows], float).reshape(len(rows), -1)
    cell_cols = np.array([[(t, s) == c for c in cells] for t, s, _ in rows], float)
    rss_add, p_add = _rss(np.hstack([ones, t_cols, s_cols]), y)
    rss_full, p_full = _rss(cell_cols, y)
    df1, df2 = p_full - p_add, len(rows) - p_full
    if df1 <= 0 or df2 <= 0 or rss_full == 0:
        return {"f": math.nan, "p": math.nan, "df": (df1, df2)}
    f = ((rss_add - rss_full) / df1) / (rss_full / df2)
    return {"f": float(f), "p": float(stats.f.sf(f, df1, df2)), "df": (df1, df2)}


def stratified_difference(pairs: Sequence[tuple[Sequence[float], Sequence[float]]]) -> dict[str, float | bool]:
    """A capture claim a > b on seeds pooled over trainings, each training a stratum: the inverse-variance
    weighted mean of the trainings' differences, its one-sided z test, and whether every training's own
    difference has the same sign as the pooled one."""
    diffs, weights = [], []
    for a, b in pairs:
        a, b = np.asarray(a, float), np.asarray(b, float)
        var = a.var(ddof=1) / len(a) + b.var(ddof=1) / len(b)
        diffs.append(a.mean() - b.mean())
        weights.append(1.0 / var if var > 0 else 1e12)
    w = np.array(weights)
    pooled = float((w * np.array(diffs)).sum() / w.sum())
    se = float(1.0 / math.sqrt(w.sum()))
    return {
        "diff": pooled,
        "se": se,
        "p": float(stats.norm.sf(pooled / se)),
        "same_sign": bool(all(np.sign(d) == np.sign(pooled) for d in diffs)),
        "per_training": [float(d) for d in diffs],
    }


def replicates(pooled: dict, alpha: float = ALPHA) -> bool:
    """A claim replicates when it holds on the pooled seeds (training a stratum) and every training's effect has
    its sign."""
    return bool(pooled["p"] < alpha and pooled["same_sign"])
