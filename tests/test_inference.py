"""The inference engine on data with known answers: enumeration, hand-computed adjustments and bounds, and
synthetic trainings built with known variance components, interactions and flips."""

import itertools
import math

import numpy as np
import pytest
from scipy import stats

from lf_torchrl.reporting import inference as inf


def enumerated_rank_p(a: list[float], b: list[float]) -> float:
    """The one-sided Mann-Whitney p by enumerating every split of the pooled values."""
    pooled, n = [*a, *b], len(a)

    def u(x, y) -> float:
        return sum((xi > yi) + 0.5 * (xi == yi) for xi in x for yi in y)

    seen, splits = u(a, b), list(itertools.combinations(range(len(pooled)), n))
    hits = 0
    for idx in splits:
        x = [pooled[i] for i in idx]
        y = [pooled[i] for i in range(len(pooled)) if i not in idx]
        hits += u(x, y) >= seen - 1e-12
    return hits / len(splits)


@pytest.mark.parametrize(
    ("a", "b", "method"),
    [
        ([3.1, 5.2, 4.4, 6.0], [1.0, 2.5, 4.9], "Mann-Whitney U, exact"),
        ([9.0, 8.0, 7.5, 6.0, 5.5], [1.0, 2.0, 3.0, 4.0, 5.0], "Mann-Whitney U, exact"),
        ([2.0, 2.0, 3.0, 5.0], [1.0, 2.0, 2.0, 4.0], "Mann-Whitney U, exact permutation (ties)"),
    ],
)
def test_the_rank_test_is_exact_against_enumeration(a, b, method) -> None:
    p, how = inf.rank_test(a, b)
    assert how == method
    assert p == pytest.approx(enumerated_rank_p(a, b), abs=1e-12)


def test_matrix_wide_holm_and_bh_against_hand_computed_adjustments() -> None:
    ps = [0.01, 0.04, 0.03, 0.5, math.nan]
    assert inf.corrected(ps, "holm")[:4] == pytest.approx([0.04, 0.09, 0.09, 0.5])
    assert inf.corrected(ps, "bh")[:4] == pytest.approx([0.04, 0.16 / 3, 0.16 / 3, 0.5])
    assert math.isnan(inf.corrected(ps, "holm")[4]) and math.isnan(inf.corrected(ps, "bh")[4])
    with pytest.raises(ValueError, match="holm or bh"):
        inf.corrected(ps, "bonferroni")


def test_the_one_sided_bound_by_hand_and_against_the_one_sided_test() -> None:
    diff, low = inf.one_sided_bound([1, 2, 3], [0, 1, 2])  # se sqrt(2/3), df 4
    assert diff == 1 and low == pytest.approx(1 - stats.t.ppf(0.95, 4) * math.sqrt(2 / 3))
    rng = np.random.default_rng(1)
    for _ in range(200):  # the bound is above 0 exactly when the one-sided Welch test rejects at 0.05
        a, b = rng.normal(0.8, 1, 7), rng.normal(0, 1.5, 9)
        p = stats.ttest_ind(a, b, equal_var=False, alternative="greater").pvalue
        assert (inf.one_sided_bound(a, b)[1] > 0) == (p < 0.05)


def test_the_iqm_and_its_stratified_bootstrap_by_hand() -> None:
    assert inf.iqm([1, 2, 3, 4, 5, 6, 7, 8]) == 4.5  # the middle half: 3, 4, 5, 6
    assert inf.iqm([0, 0, 1, 100]) == 0.5  # a far seed does not move it
    pooled_mean = lambda strata: np.concatenate(strata, axis=-1).mean(axis=-1)  # noqa: E731
    # resampled within each stratum, two constant strata always pool to the same mean: a point interval
    assert inf.stratified_bootstrap([[0, 0, 0], [10, 10, 10]], pooled_mean) == (5.0, 5.0, 5.0)
    point, low, high = inf.stratified_bootstrap([[0, 1, 2, 3, 4, 5, 6, 7]], lambda s: inf.iqm(s[0]))
    assert point == 3.5 and low < 3.5 < high and low >= 0 and high <= 7


def test_the_bootstrap_s_resamples_in_one_call_are_those_of_a_loop_over_resamples() -> None:
    strata = [[3.0, 1.0, 4.0, 1.0, 5.0], [9.0, 2.0, 6.0], [5.0, 3.0, 5.0, 8.0, 9.0, 7.0, 9.0, 3.0]]
    rng = np.random.default_rng(0)  # the reference: one resample at a time, each stratum in turn, scalar statistics
    draws = []
    for _ in range(300):
        resample = [np.asarray(s)[rng.integers(0, len(s), len(s))] for s in strata]
        draws.append(float(np.mean([inf.iqm(r) for r in resample])) + inf.probability_of_improvement(*resample[:2]))
    statistic = lambda s: np.mean([inf.iqm(r) for r in s], axis=0) + inf.probability_of_improvement(s[0], s[1])  # noqa: E731
    _, low, high = inf.stratified_bootstrap(strata, statistic, resamples=300)
    assert (low, high) == tuple(np.quantile(draws, [0.025, 0.975]))
    with pytest.raises(ValueError, match="reduce the last axis"):  # a statistic of one resample, not of many
        inf.stratified_bootstrap(strata, lambda s: float(s[0].mean()))


def test_the_probability_of_improvement_by_hand() -> None:
    assert inf.probability_of_improvement([1, 2], [0, 2]) == 0.625  # 1 + 0 + 1 + 0.5 over 4 pairs
    assert inf.probability_of_improvement([5, 6], [1, 2]) == 1.0


def test_variance_components_recover_known_ones() -> None:
    rng = np.random.default_rng(0)
    groups = [rng.normal(rng.normal(0, 3), 1, 10) for _ in range(400)]  # between sd 3, within sd 1
    got = inf.variance_components(groups)
    assert got["within"] == pytest.approx(1, rel=0.05) and got["between"] == pytest.approx(9, rel=0.15)
    same = [rng.normal(0, 1, 10) for _ in range(3)]  # no between-training variance: the F test does not reject
    assert inf.variance_components(same)["p"] > 0.01


def test_the_interaction_test_tells_additive_from_crossed() -> None:
    rng = np.random.default_rng(2)
    effect = {"case2": 10.0, "noncom": 0.0}
    additive = {
        (t, s): rng.normal(effect[s] + shift, 1, 10) for t, shift in (("grid", 0), ("again", -3)) for s in effect
    }
    crossed = {(t, s): rng.normal(effect[s] * sign, 1, 10) for t, sign in (("grid", 1), ("again", -1)) for s in effect}
    assert inf.interaction_test(additive)["p"] > 0.05
    assert inf.interaction_test(crossed)["p"] < 1e-6 and inf.interaction_test(crossed)["df"] == (1, 36)


def test_a_claim_that_flips_in_one_training_does_not_replicate() -> None:
    rng = np.random.default_rng(3)
    holds = (rng.normal(10, 1, 10), rng.normal(0, 1, 10))
    flips = (rng.normal(0, 1, 10), rng.normal(2, 1, 10))
    big = (rng.normal(30, 1, 10), rng.normal(0, 1, 10))
    pooled = inf.stratified_difference([holds, flips, big])
    assert pooled["p"] < 0.05 and not pooled["same_sign"] and not inf.replicates(pooled)
    again = inf.stratified_difference([holds, big])
    assert again["same_sign"] and inf.replicates(again)
    assert again["per_training"] == pytest.approx([holds[0].mean() - holds[1].mean(), big[0].mean() - big[1].mean()])
