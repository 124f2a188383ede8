"""lf-report over several readings: the claims matrix from a synthetic sweep with known answers."""

import json
import math
from pathlib import Path

import pytest
import yaml
from PIL import Image
from sweeps import synthetic_run

from lf_torchrl.reporting.readings import own_tests
from lf_torchrl.reporting.report import main
from lf_torchrl.reporting.results import holm
from lf_torchrl.reporting.sensitivity import sensitivity_report

CASE1_BEATS_NONCOM = 0  # index in report.claims
CASE1_LEADER_MOSTLY = 3


def _reading_run(root: Path, reading: str, setting: str, seed: int, per_100k: int, leader: float, **kw) -> None:
    folder = root if reading == "paper" else root / reading
    run = synthetic_run(folder, setting, seed, per_100k, leader, **kw)
    cfg = yaml.safe_load((run / "config.yaml").read_text())
    cfg["reading"] = {"name": reading}
    (run / "config.yaml").write_text(yaml.safe_dump(cfg))


def _sweeps(tmp_path: Path) -> tuple[Path, Path]:
    paper, sweep = tmp_path / "paper", tmp_path / "sensitivity"
    noise = (0, 40, -30, 10)
    for seed, n in enumerate(noise):
        for setting in ("case1", "case2", "case3", "noncom"):
            # paper: case1 no better than non-COM, the leader rarely captures
            _reading_run(paper, "paper", setting, seed, 1000 + n, 0.05)
            # respawn: case1 far above non-COM and mostly the leader's
            per = {"case1": 3000, "noncom": 300}.get(setting, 1000)
            _reading_run(sweep, "respawn", setting, seed, per + n, 0.8 if setting == "case1" else 0.1)
            if setting != "case3":  # narrow_view: case3 never ran
                _reading_run(sweep, "narrow_view", setting, seed, 1000 + n, 0.05)
            # respawn_narrow: respawn's events, but case 2 loses 300 of them
            _reading_run(sweep, "respawn_narrow", setting, seed, per + n - (300 if setting == "case2" else 0), 0.1)
        _reading_run(sweep, "prose_case3", "case3", seed, 2000 + n, 0.05)
        if seed < 2:
            synthetic_run(sweep, "case1", seed, 500 + n, 0.02, algo="iddpg")  # the paper reading, decentralised critics
    _reading_run(sweep, "narrow_view", "case2", 9, 1, 0.0, finished=False)  # killed: named, not averaged
    (sweep / "manifest.yaml").write_text(yaml.safe_dump(MANIFEST))  # the study's facts: order, wording, looks
    return sweep, paper


MANIFEST = {
    "name": "synthetic",
    "columns": ["paper", "respawn", "narrow_view", "respawn_narrow", "prose_case3", "iddpg", "mappo", "ippo"],
    "describe": {"mappo": "the paper reading trained by MAPPO", "iddpg": "decentralised critics"},
    "interim_looks": [
        {"cells": ["respawn x case1"], "what": "2 seeds, then 2 more as p was 0.1", "by_p": True},
        {"cells": ["iddpg x case1"], "what": "1 seed, then 1 more", "by_p": False},
    ],
    "cells": [],  # read from the runs by scripts/study_manifest.py; the report does not need them
}


def test_claims_matrix_with_known_answers(tmp_path: Path) -> None:
    sweep, paper = _sweeps(tmp_path)
    out = sensitivity_report(sweep, paper)
    m = out["matrix"]
    assert list(m) == ["paper", "respawn", "narrow_view", "respawn_narrow", "prose_case3", "iddpg"]
    assert not m["paper"]["claims"][CASE1_BEATS_NONCOM]["holds_holm"]
    assert m["respawn"]["claims"][CASE1_BEATS_NONCOM]["holds_holm"]
    assert m["respawn"]["claims"][CASE1_BEATS_NONCOM]["effect"] == 2700  # 3000 + n vs 300 + n, same noise
    # 4 seeds of 4 with the leader's share at 0.8: the sign test's smallest p at n = 4 is 1/16, no verdict yet
    assert m["respawn"]["claims"][CASE1_LEADER_MOSTLY]["p"] == 1 / 16
    assert m["paper"]["claims"][CASE1_LEADER_MOSTLY]["p"] == 1.0  # 0 of 4 above one half
    # prose_case3 has its own case 3 and borrows the paper's other settings: case 3 beats case 1 there
    assert m["prose_case3"]["borrowed"] == ["case1", "case2", "noncom"]
    assert m["prose_case3"]["claims"][5]["holds_holm"] and m["prose_case3"]["claims"][5]["effect"] == 1000
    assert m["iddpg"]["table"]["case1"]["seeds"] == [0, 1] and m["iddpg"]["table"]["case2"]["seeds"] == []
    assert any("narrow_view/case2_maddpg_seed9" in name for name in out["problems"])
    text = (sweep / "results.md").read_text()
    assert "Cells with no finished run: narrow_view x case3" in text and "**events**" in text
    assert "| respawn (events) |" in text and "| narrow_view |" in text  # event counts are marked per row
    assert "iddpg x case2" in text
    # against the base column: IDDPG's 500 + n (seeds 0-1) vs the paper's 1000 + n (seeds 0-3); prose_case3
    # has only its own case 3; narrow_view's case 1 is the paper's to the capture; respawn_narrow's events
    # meet respawn's; respawn (events) has no base
    vs = {c: {r["setting"]: r for r in a["rows"]} for c, a in out["against_base"].items()}
    assert list(vs) == ["narrow_view", "respawn_narrow", "prose_case3", "iddpg"]
    assert out["against_base"]["respawn_narrow"]["base"] == "respawn"
    assert [vs["respawn_narrow"][s]["diff"] for s in ("case1", "case2", "case3", "noncom")] == [0, -300, 0, 0]
    assert vs["iddpg"]["case1"]["diff"] == (500 + 540) / 2 - (1000 + 1040 + 970 + 1010) / 4
    assert vs["iddpg"]["case1"]["p"] < 0.01 and list(vs["iddpg"]) == ["case1"]
    assert list(vs["prose_case3"]) == ["case3"] and vs["prose_case3"]["case3"]["diff"] == 1000
    assert vs["narrow_view"]["case1"]["diff"] == 0 and vs["narrow_view"]["case1"]["p"] > 0.99
    assert "| iddpg | paper | -485 ± " in text and "| prose_case3 | paper | - | - | +1,000 ± " in text
    assert "| respawn_narrow (events) | respawn (events) | +0 ± 50 (p 1) | -300 ± 50 (p " in text
    with Image.open(sweep / "fig_readings.png") as img:  # three panels: respawn's events get their own axis
        assert img.size[0] > 4 * img.size[1]


def test_mappo_and_ippo_are_columns_of_their_own_against_the_paper_column(tmp_path: Path) -> None:
    """On-policy runs under the paper reading: a column each, after iddpg, its own Holm family, compared with
    the paper column's MADDPG per setting; the leader of MAPPO's case 1 captures most (0.7 in 4 seeds of 4)."""
    sweep, paper = _sweeps(tmp_path)
    for seed, n in enumerate((0, 40, -30, 10)):
        for setting in ("case1", "case2", "case3", "noncom"):
            synthetic_run(sweep, setting, seed, 2000 + n, 0.7 if setting == "case1" else 0.2, algo="mappo")
            synthetic_run(sweep, setting, seed, 1500 + n, 0.2, algo="ippo")
    out = sensitivity_report(sweep, paper)
    m = out["matrix"]
    assert list(m)[-3:] == ["iddpg", "mappo", "ippo"]
    assert m["mappo"]["table"]["case1"]["seeds"] == [0, 1, 2, 3]
    assert m["mappo"]["claims"][CASE1_LEADER_MOSTLY]["p"] == 1 / 16  # 4 of 4 above one half
    assert m["ippo"]["claims"][CASE1_LEADER_MOSTLY]["p"] == 1.0
    assert m["mappo"]["claims"][CASE1_BEATS_NONCOM]["effect"] == 0  # the same 2000 + n in both settings
    vs = {r["setting"]: r for r in out["against_base"]["mappo"]["rows"]}
    assert out["against_base"]["mappo"]["base"] == "paper"
    assert vs["case2"]["diff"] == 1000  # 2000 + n against the paper column's 1000 + n
    text = (sweep / "results.md").read_text()
    assert "`mappo` is the paper reading trained by MAPPO" in text and "| ippo | paper |" in text
    # the cells' history is the manifest's interim looks, told as they were
    assert (
        "topped up because a p fell between 0.01 and 0.2 (optional stopping, so their p values are optimistic): "
        "respawn x case1." in text
    )
    assert "topped up whatever the p: iddpg x case1." in text and "(1 + 1 cells had a look between parts)" in text


def test_another_studys_runs_join_as_columns_and_each_family_is_read_against_the_others(tmp_path: Path) -> None:
    """A study of its own (`also`: its runs and its interim looks) brings MASAC and ISAC columns, whose family wins
    the three case-3 claims every other family's columns lose; the others agree on the four claims left."""
    sweep, paper = _sweeps(tmp_path)
    other = tmp_path / "max_entropy"
    for seed, n in enumerate((0, 40, -30, 10)):
        for setting in ("case1", "case2", "case3", "noncom"):
            synthetic_run(sweep, setting, seed, 2000 + n, 0.2, algo="mappo")
            synthetic_run(sweep, setting, seed, 1500 + n, 0.2, algo="ippo")
            for algo in ("masac", "isac"):
                synthetic_run(other / "runs", setting, seed, (3000 if setting == "case3" else 1000) + n, 0.2, algo=algo)
    look = {"cells": ["masac x case2"], "what": "read at 2 seeds, then 2 more", "by_p": False}
    (other / "manifest.yaml").write_text(yaml.safe_dump({"name": "max_entropy", "interim_looks": [look]}))
    (sweep / "manifest.yaml").write_text(yaml.safe_dump({**MANIFEST, "also": ["max_entropy"]}))
    out = sensitivity_report(sweep, paper, root=tmp_path)  # `also` is relative to the root
    m = out["matrix"]
    assert list(m)[-5:] == ["iddpg", "mappo", "ippo", "isac", "masac"]
    assert m["masac"]["table"]["case3"]["seeds"] == [0, 1, 2, 3]
    assert m["masac"]["claims"][2]["holds_matrix"] and m["isac"]["claims"][2]["effect"] == 2000
    text = (sweep / "results.md").read_text()
    assert "| claim | maddpg/iddpg | mappo/ippo | masac/isac |" in text
    assert (
        "| case3 captures more than case1 | paper: no, iddpg: n/a | mappo: no, ippo: no | isac: yes, masac: yes |"
        in text
    )
    case3 = "case3 captures more than non-COM; case3 captures more than case1; case3 captures more than case2"
    assert (
        "- masac/isac: of the 7 claims its columns test on which every other family's columns agree, its columns "
        f"side with them on 4, are split on 0 and go against them on 3 ({case3})." in text
    )
    assert "- maddpg/iddpg: of the 4 claims its columns test on which every other family's columns agree, its " \
        "columns side with them on 4, are split on 0 and go against them on 0." in text  # fmt: skip
    assert "topped up whatever the p: iddpg x case1, masac x case2." in text  # the other study's look with its cells
    (sweep / "manifest.yaml").write_text(yaml.safe_dump({**MANIFEST, "also": ["nowhere"]}))
    with pytest.raises(FileNotFoundError, match=r"manifest\.yaml: also: no study dir .*nowhere"):
        sensitivity_report(sweep, paper, root=tmp_path)
    (sweep / "manifest.yaml").write_text(yaml.safe_dump({**MANIFEST, "also": "max_entropy"}))
    with pytest.raises(ValueError, match=r"manifest\.yaml: also: a list of study dirs, not 'max_entropy'"):
        sensitivity_report(sweep, paper, root=tmp_path)
    (sweep / "manifest.yaml").write_text(yaml.safe_dump({**MANIFEST, "also": [sweep.name]}))
    with pytest.raises(ValueError, match=r"manifest\.yaml: also: .* is this study's own"):
        sensitivity_report(sweep, paper, root=tmp_path)


def test_without_a_manifest_the_report_is_plain_and_a_bad_manifest_is_named(tmp_path: Path) -> None:
    sweep, paper = _sweeps(tmp_path)
    (sweep / "manifest.yaml").unlink()
    out = sensitivity_report(sweep, paper)
    assert list(out["matrix"]) == ["paper", "narrow_view", "prose_case3", "respawn", "respawn_narrow", "iddpg"]
    text = (sweep / "results.md").read_text()
    assert "No interim look at any cell's results is recorded in the study's manifest." in text
    assert out["against_base"]["respawn_narrow"]["base"] == "respawn"  # from the readings' own keys, not a list
    (sweep / "manifest.yaml").write_text("columns: [paper]\ninterim_looks: [{cells: [a x b], when: later}]\n")
    with pytest.raises(ValueError, match=r"manifest\.yaml: .*when"):
        sensitivity_report(sweep, paper)


def test_borrowed_tests_are_repeats_outside_the_family_and_not_counted(tmp_path: Path) -> None:
    """prose_case3 has only its own case 3: the four claims that read case 1, case 2 and non-COM alone are
    the paper column's tests again; its Holm family is its three case-3 claims."""
    sweep, paper = _sweeps(tmp_path)
    out = sensitivity_report(sweep, paper)
    prose = out["matrix"]["prose_case3"]["claims"]
    assert [c["repeat"] for c in prose] == [True, True, False, True, True, False, False]
    assert all(math.isnan(c["p_holm"]) and not c["holds_holm"] for c in prose if c["repeat"])
    own = [c["p"] for c in prose if not c["repeat"]]
    assert [c["p_holm"] for c in prose if not c["repeat"]] == pytest.approx(holm(own))  # a family of 3
    assert own_tests(out["matrix"]["prose_case3"]) == (3, 3)
    assert not any(c["repeat"] for c in out["matrix"]["paper"]["claims"])
    text = (sweep / "results.md").read_text()
    assert "repeat (the paper column's)" in text
    assert "| own claims that hold / own tests (Holm within the column) |" in text and "| 3 / 3 |" in text
    assert "| **own claims that hold, matrix-wide Holm** |" in text


def test_a_column_trained_on_two_footings_is_named_mixed(tmp_path: Path) -> None:
    sweep, paper = _sweeps(tmp_path)
    for summary in sweep.glob("*/*/summary.json"):
        done = json.loads(summary.read_text())
        other = summary.parent.parent.name == "narrow_view" and "seed0" in summary.parent.name
        done["provenance"] = {"footing": "n1 bf16 AVX512 (bf16 emulated)" if other else "n1 bf16 AVX512+AMX"}
        summary.write_text(json.dumps(done))
    out = sensitivity_report(sweep, paper)
    assert out["matrix"]["respawn"]["footing"] == {"n1 bf16 AVX512+AMX": [f"{s}_maddpg_seed{n}" for s in
        ("case1", "case2", "case3", "noncom") for n in range(4)]}  # fmt: skip
    assert len(out["matrix"]["narrow_view"]["footing"]["n1 bf16 AVX512 (bf16 emulated)"]) == 3
    text = (sweep / "results.md").read_text()
    assert "| narrow_view | **mixed**: n1 bf16 AVX512 (bf16 emulated): 3; n1 bf16 AVX512+AMX: 9 |" in text
    assert "| respawn | n1 bf16 AVX512+AMX: 16 |" in text
    assert "| paper | unrecorded: 16 |" in text  # runs from before provenance, never backfilled


def test_the_grid_against_itself_when_the_sweep_retrains_the_paper_column(tmp_path: Path) -> None:
    sweep, paper = _sweeps(tmp_path)
    assert sensitivity_report(sweep, paper)["grid_against_itself"] is None  # the paper column is the grid's
    for seed, n in enumerate((0, 40, -30, 10)):
        for setting in ("case1", "case2", "case3", "noncom"):  # retrained: 100 more in case 1, the rest equal
            synthetic_run(sweep / "paper", setting, seed, 1000 + n + (100 if setting == "case1" else 0), 0.05)
    out = sensitivity_report(sweep, paper)
    assert all(paper not in r.parents for r in (Path(n) for n in out["problems"]))
    rows = {r["setting"]: r for r in out["grid_against_itself"]["rows"]}
    assert rows["case1"]["diff"] == 100 and rows["case1"]["n"] == (4, 4) and rows["case2"]["diff"] == 0
    assert out["matrix"]["paper"]["table"]["case1"]["captures_per_100k"] == [1100, 1140, 1070, 1110]
    text = (sweep / "results.md").read_text()
    assert "## The grid against itself" in text and "| case1 | 4 vs 4 | 1,105 | 1,005 | +100 ± " in text


def test_lf_report_picks_the_matrix_for_a_sweep_of_readings(tmp_path: Path, capsys) -> None:
    sweep, paper = _sweeps(tmp_path)
    main([f"sweep={sweep}", f"paper={paper}"])
    err = capsys.readouterr().err
    assert "case1 captures more than non-COM" in err and "respawn" in err
    assert (sweep / "results.md").is_file()


def test_hydras_own_config_files_are_not_runs(tmp_path: Path, capsys) -> None:
    """`<run>/.hydra/config.yaml` (Hydra writes one per job) is neither a run nor a reading folder."""
    from test_report import SWEEP

    flat = tmp_path / "flat"
    for (setting, seed), (per_100k, leader) in SWEEP.items():
        run = synthetic_run(flat, setting, seed, per_100k, leader)
        (run / ".hydra").mkdir()
        (run / ".hydra" / "config.yaml").write_text((run / "config.yaml").read_text())
    main([f"sweep={flat}"])  # the paper's report, not the readings matrix
    assert (flat / "fig4_captures.png").is_file() and not (flat / "fig_readings.png").exists()
    assert ".hydra" not in (flat / "results.md").read_text()
    sweep, paper = _sweeps(tmp_path / "nested")
    hidden = sweep / "respawn" / "case1_maddpg_seed0" / ".hydra"
    hidden.mkdir()
    (hidden / "config.yaml").write_text((hidden.parent / "config.yaml").read_text())
    out = sensitivity_report(sweep, paper)
    assert not any(".hydra" in name for name in out["problems"])
    assert out["matrix"]["respawn"]["table"]["case1"]["seeds"] == [0, 1, 2, 3]
