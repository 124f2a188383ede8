"""lf-report on a small synthetic sweep: every file, the expected numbers, and missing runs said."""

import json
import math
from pathlib import Path

import pytest
from PIL import Image
from sweeps import synthetic_run

from lf_torchrl.reporting.report import main, report
from lf_torchrl.reporting.results import (
    holm,
    load_runs,
    mean_ci,
    per_setting,
    rank,
    share_interval,
    side_claims,
    sign_test,
    welch,
)

# captures per 100k steps and the leader's share of them, per (setting, seed)
SWEEP = {
    ("case1", 0): (1000, 0.75),
    ("case1", 1): (1200, 0.75),
    ("case1", 2): (1100, 0.75),
    ("case2", 0): (900, 0.1),
    ("case2", 1): (950, 0.05),
    ("case3", 0): (1500, 0.5),
    ("case3", 1): (1600, 0.6),
    ("noncom", 0): (300, 0.4),
    ("noncom", 1): (350, 0.4),
}


@pytest.fixture
def sweep(tmp_path: Path) -> Path:
    for (setting, seed), (per_100k, leader) in SWEEP.items():
        synthetic_run(tmp_path, setting, seed, per_100k, leader)
    synthetic_run(tmp_path, "case2", 7, 5000, 0.0, finished=False)  # killed: must not be averaged
    synthetic_run(tmp_path, "case3", 8, 5000, 0.0, evaluated=False)
    return tmp_path


def test_every_figure_and_the_table(sweep: Path) -> None:
    out = report(sweep)
    for name in ("fig4_captures.png", "fig5_capture_share.png", "fig6_loci.png", "learning_curves.png"):
        with Image.open(sweep / name) as img:
            assert img.size[0] > 300 and img.size[1] > 200, name
    with Image.open(sweep / "fig6_loci.png") as img:
        assert img.size[0] > 3 * img.size[1]  # four panels side by side
    table = out["table"]
    assert table["case1"]["captures_per_100k"] == [1000, 1200, 1100]
    assert table["case2"]["seeds"] == [0, 1]  # seed 7 never finished
    assert table["case3"]["seeds"] == [0, 1]  # seed 8 was never evaluated
    assert table["case1"]["leader_share"] == pytest.approx(0.75)
    assert table["case2"]["leader_share"] == pytest.approx((0.1 + 0.05) / 2)  # the mean of the seeds' shares
    mean, ci = mean_ci([1000, 1200, 1100])
    assert mean == 1100 and ci == pytest.approx(4.302653 * 100 / 3**0.5, rel=1e-5)
    md = (sweep / "results.md").read_text()
    assert "| case1 | 3 | 1100 | ± 248 | 0.750 |" in md
    assert "`case2_maddpg_seed7`: unfinished or failed" in md and "`case3_maddpg_seed8`: not evaluated" in md
    # compute: only the averaged runs count; seeds s take 100 (s + 1) s
    assert "| case1 | 3 | 100 / 200 / 300 | 0.17 | 0.50 |" in md
    assert "| case2 | 2 | 100 / 150 / 200 | 0.08 | 0.50 |" in md
    assert f"All settings: {(600 + 300 + 300 + 300) / 3600:.2f} h of training loop." in md


def test_claims_are_tested_not_asserted(sweep: Path) -> None:
    claims = {c["claim"]: c for c in report(sweep)["claims"]}
    assert claims["case1 captures more than non-COM"]["holds"]
    assert claims["case3 captures more than case2"]["holds"]
    # the sign test over seeds: 3 seeds of 3 above one half is p = 1/8, 2 of 2 is 1/4: too few seeds to hold
    assert claims["case1: most captures are the leader's"]["p"] == pytest.approx(1 / 8)
    # the followers' contrast: case 2's two shares above non-COM's two (1 split in C(4, 2)) and case 1's three (1 in
    # C(5, 2)), exact rank tests, the larger p; their mere majority is a side figure (2 of 2 seeds: 1/4)
    assert claims["case2: the followers' share is above non-COM's and case1's"]["p"] == pytest.approx(1 / 6)
    table = per_setting(load_runs(sweep))
    assert side_claims(table)[0]["p"] == pytest.approx(1 / 4) and "followers' majority" not in claims
    assert not claims["case1: most captures are the leader's"]["holds"]
    assert 0 < claims["case3 captures more than case1"]["p"] < 0.05
    ps = [c["p"] for c in claims.values()]
    assert [c["p_holm"] for c in claims.values()] == pytest.approx(holm(ps))
    assert all(c["p_holm"] >= c["p"] for c in claims.values())


def test_holm_by_hand() -> None:
    # sorted 0.005, 0.01, 0.03, 0.04 -> x4, x3, x2, x1 = 0.02, 0.03, 0.06, 0.04 -> running max 0.06
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    adjusted = holm([0.2, math.nan, 0.6])  # NaN is no test: the family is two
    assert adjusted[0] == pytest.approx(0.4) and math.isnan(adjusted[1]) and adjusted[2] == pytest.approx(0.6)
    assert holm([0.9, 0.8]) == pytest.approx([1.0, 1.0])  # 2 x 0.8 capped at 1, and monotone after it


def test_the_sign_test_counts_seeds_above_one_half() -> None:
    assert sign_test([0.6] * 10)[0] == pytest.approx(2**-10) and sign_test([0.6] * 10)[1]
    assert sign_test([0.6] * 8 + [0.4] * 2)[0] == pytest.approx((45 + 10 + 1) / 1024)  # P(X >= 8), X ~ B(10, 1/2)
    assert sign_test([0.5, 0.6, 0.7, 0.8])[0] == pytest.approx(1 / 8)  # the tie at one half is dropped
    # bimodal seeds, mean 0.58: a t-test on the shares would lean towards "most"; 6 of 10 above is no evidence
    assert sign_test([0.9] * 6 + [0.1] * 4)[0] == pytest.approx((210 + 120 + 45 + 10 + 1) / 1024)
    assert math.isnan(sign_test([0.9])[0])


def test_the_share_interval_is_a_seed_bootstrap_inside_zero_one() -> None:
    shares = [0.9, 0.85, 0.1, 0.95, 0.05, 0.8]
    mean, low, high = share_interval(shares)
    assert mean == pytest.approx(sum(shares) / 6) and 0.0 <= low < mean < high <= 1.0
    assert share_interval(shares) == (mean, low, high)  # a fixed resampling seed: reproducible reports
    assert share_interval([0.2, 0.2]) == (0.2, 0.2, 0.2)


def test_the_rank_test_beside_welch() -> None:
    assert rank([3, 4, 5], [0, 1, 2]) == pytest.approx(1 / 20)  # exact: 1 of the C(6, 3) orderings
    # one far seed drags Welch's mean; the ranks say the other four are all below
    a, b = [100.0, 1, 2, 3, 4], [5.0, 6, 7, 8, 9]
    assert welch(a, b)[0] < 0.3 and rank(a, b) > 0.9


def test_a_single_seed_gives_no_test(tmp_path: Path) -> None:
    synthetic_run(tmp_path, "case1", 0, 1000, 0.5)
    synthetic_run(tmp_path, "noncom", 0, 300, 0.5)
    claims = {c["claim"]: c for c in report(tmp_path)["claims"]}
    assert not claims["case1 captures more than non-COM"]["holds"]
    assert "n/a (fewer than 2 seeds)" in (tmp_path / "results.md").read_text()


def test_empty_sweep_and_bad_arguments(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="no run dir"):
        report(tmp_path)
    with pytest.raises(SystemExit) as exit_:
        main(["run=x"])
    assert exit_.value.code == 2


def _analysis(run: Path, free_change: float, commands: bool) -> None:
    keys = [f"{m}/push_{p}" for p in ("kept", "removed") for m in ("kept", "free", "random", "shuffled")]
    change = {k: (free_change if k.startswith("free") else 0.0) for k in keys}
    info = (
        {
            "speaker_bits": 0.3,
            "speaker_bits_shuffled": 0.001,
            "listener_bits_per_follower": [0.05] * 3,
            "listener_bits_shuffled": [0.0004] * 3,
        }
        if commands
        else {}
    )
    meaning = (
        {
            "command_frequency": [0.5, 0.5, 0, 0, 0, 0, 0],
            "follower_mean_force_given_heard_command": {"0": [[0.1, 0.0]] * 3, "1": [[-0.5, 0.0]] * 3},
        }
        if commands
        else {}
    )
    conf = {"occupied_area": 0.2, "hull_area": 0.3, "distance_to_escape_point": 0.5}
    roles = {
        "mean_distance_to_prey": [1.0, 0.3, 0.3, 0.3],
        "capture_share": [0.1, 0.3, 0.3, 0.3],
        "follower_sees_prey": [0.8] * 3,
    }
    (run / "analysis.json").write_text(
        json.dumps(
            {
                "intervention_change": change,
                "information": info,
                "meaning": meaning,
                "confinement": {"trained": conf, "random": conf},
                "roles": roles,
            }
        )
    )


def test_analysis_section_and_figures(sweep: Path) -> None:
    for seed, change in ((0, -12.0), (1, -14.0)):
        _analysis(sweep / f"case1_maddpg_seed{seed}", change, True)
        _analysis(sweep / f"noncom_maddpg_seed{seed}", 0.0, False)
    report(sweep)
    for name in ("fig_interventions.png", "fig_command_meaning.png"):
        assert (sweep / name).is_file()
    md = (sweep / "results.md").read_text()
    assert "## What the channel carries" in md
    mean, ci = mean_ci([-12.0, -14.0])
    assert f"| case1 (2 seeds) | {mean:+.2f} ± {ci:.2f} |" in md and "| noncom (2 seeds) | +0.00 ± 0.00 |" in md
    assert "| case1 | 0.300 | 0.001 | 0.050 | 0.000 |" in md


def test_zero_capture_seeds_other_algos_and_stale_evaluations(tmp_path: Path) -> None:
    for seed, (per_100k, share) in enumerate([(0, 0.0), (0, 0.0), (1000, 0.9)]):
        synthetic_run(tmp_path, "case2", seed, per_100k, share)
    synthetic_run(tmp_path, "case3", 0, 800, 0.0)  # every capture is a follower's
    synthetic_run(tmp_path, "case1", 0, 5000, 0.5, algo="iddpg")  # another algorithm: not in this report
    stale = synthetic_run(tmp_path, "case1", 1, 5000, 0.5)
    meta = json.loads((stale / "eval.json").read_text())
    meta["trained_episodes"] = 5000  # evaluated from a checkpoint before the run finished
    (stale / "eval.json").write_text(json.dumps(meta))
    out = report(tmp_path)
    case2 = out["table"]["case2"]
    assert case2["seeds"] == [0, 1, 2] and case2["seeds_without_captures"] == [0, 1]
    assert case2["follower_share_per_seed"] == pytest.approx([0.1])  # zero-capture seeds have no share
    assert case2["leader_share"] == pytest.approx(0.9)
    assert out["table"]["case3"]["leader_share"] == 0.0  # a real 0, drawn as an all-follower bar
    assert out["table"]["case1"]["seeds"] == []
    assert "algo iddpg" in out["problems"]["case1_iddpg_seed0"]
    assert "stale eval.json" in out["problems"]["case1_maddpg_seed1"]
    with Image.open(tmp_path / "fig5_capture_share.png") as img:
        rgb = img.convert("RGB")
        width, height = rgb.size
        column = [rgb.getpixel((int(width * 0.61), y)) for y in range(height)]
        assert any(r > 180 and g < 80 and b < 80 for r, g, b in column)  # case 3's red follower bar is there
