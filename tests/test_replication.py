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
