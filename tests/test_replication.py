"""The replication report on synthetic trainings with known answers: a claim that holds in every training
replicates, one that flips in a training does not, and the trainings are read from the study's manifest."""

from pathlib import Path

import pytest
import yaml
from sweeps import synthetic_run

from lf_torchrl.reporting.replication import replication_report

NOISE = (0, 40, -30, 10, 25)


def training(root: Path, name: str, case2: int, noncom: int, others: int = 1000) -> str:
    for seed, n in enumerate(NOISE):
        for setting, per in (("case1", others), ("case2", case2), ("case3", others), ("noncom", noncom)):
            synthetic_run(root / name, setting, seed, per + n, 0.05)
    return name


def study(tmp_path: Path, trainings: list[str]) -> Path:
    s = tmp_path / "study"
    s.mkdir()
    entries = [{"name": t, "sweep": str(tmp_path / t), "algo": "maddpg"} for t in trainings]
    (s / "manifest.yaml").write_text(yaml.safe_dump({"name": "synthetic", "trainings": {"paper": entries}}))
    return s


def claim(out: dict, name: str) -> dict:
    return next(c for c in out["paper"]["claims"] if c["claim"] == name)


def test_a_claim_that_holds_in_every_training_replicates(tmp_path: Path) -> None:
    s = study(tmp_path, [training(tmp_path, "grid", 1500, 1000), training(tmp_path, "again", 1400, 1000)])
    out = replication_report(s)
    c = claim(out, "case2 captures more than non-COM")
    assert c["replicates"] and [own[2] for own in c["own"]] == [True, True]
    assert not claim(out, "case1 captures more than non-COM")["replicates"]  # no effect anywhere
    leader = next(c for c in out["paper"]["shares"] if c["claim"] == "case1: most captures are the leader's")
    assert [n for n, _, _ in leader["own"]] == ["grid", "again"] and not leader["replicates"]  # a 0.05 share
    text = (s / "results.md").read_text()
    assert "| case2 captures more than non-COM | grid: yes" in text and "| **yes** |" in text
    assert out["paper"]["settings"]["case2"]["components"]["between"] > 0  # 1500 against 1400
    assert out["paper"]["interaction"]["df"] == (3, 32)


def test_a_claim_that_flips_in_one_training_does_not_replicate(tmp_path: Path) -> None:
    s = study(tmp_path, [training(tmp_path, "grid", 2500, 1000), training(tmp_path, "flipped", 900, 1000)])
    c = claim(replication_report(s), "case2 captures more than non-COM")
    assert c["pooled"]["p"] < 0.05 and not c["pooled"]["same_sign"] and not c["replicates"]
    assert [own[2] for own in c["own"]] == [True, False]


def test_a_study_without_trainings_is_named(tmp_path: Path) -> None:
    (tmp_path / "manifest.yaml").write_text("name: x\n")
    with pytest.raises(ValueError, match=r"manifest\.yaml: no trainings"):
        replication_report(tmp_path)


def test_a_third_training_says_which_of_the_first_two_is_the_outlier(tmp_path: Path) -> None:
    names = [training(tmp_path, "grid", 1500, 1000), training(tmp_path, "retrained", 1200, 1000)]
    s = study(tmp_path, [*names, training(tmp_path, "replicate", 1210, 1000)])
    (gap,) = replication_report(s)["paper"]["gaps"]  # case 2 only: the other settings agree
    assert gap["setting"] == "case2" and gap["gap"]["p"] < 0.05
    assert gap["later"][0]["side"] == "like retrained, unlike grid"
    assert "like retrained, unlike grid" in (s / "results.md").read_text()
    assert list(gap["footings"]) == ["grid", "retrained", "replicate"]  # each training's footings, beside the verdict
    assert "Footings: grid: " in (s / "results.md").read_text()


def curve_run(path: Path, rows: list[tuple[int, float, float]]) -> None:
    """A finished run dir whose metrics.csv holds (frames a seed, wall s, greedy captures per episode) evaluations."""
    import csv

    path.mkdir(parents=True)
    with (path / "metrics.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["batch", "frames", "wall_s", "eval_captures_per_episode"])
        w.writerow([0, 50, 1.0, ""])  # a row without an evaluation
        w.writerows([i + 1, fr, wall, ev] for i, (fr, wall, ev) in enumerate(rows))
    (path / "summary.json").write_text("{}")


def test_two_families_on_one_basis_from_their_curves(tmp_path: Path) -> None:
    from lf_torchrl.reporting.replication import families_on_one_basis

    for seed, final in ((0, 50.0), (1, 60.0)):  # the off-policy family's final captures: 55 on average
        curve_run(
            tmp_path / f"case2_maddpg_seed{seed}", [(1000, 100.0, 10.0), (2000, 200.0, 40.0), (4000, 400.0, final)]
        )
    curve_run(tmp_path / "case2_mappo_seed0", [(1000, 40.0, 56.0), (2000, 80.0, 70.0)])  # reaches 55 at 40 s
    curve_run(tmp_path / "case2_mappo_seed1", [(1000, 40.0, 30.0), (2000, 80.0, 54.0)])  # never does
    (row,) = families_on_one_basis(tmp_path, "maddpg", "mappo")
    assert row["setting"] == "case2" and row["frames"] == (4000, 2000) and row["off_final"] == 55.0
    assert row["off_at_on_frames"] == 40.0 and row["on_final"] == 62.0  # at 2,000 env-steps; (70 + 54) / 2
    assert row["time_fraction"] == 0.1 and row["never"] == 1  # 40 s of maddpg's 400
