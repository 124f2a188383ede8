"""studies/lib.sh, what the studies' run scripts share: each seed's missing steps in order, and a cell collected
only when every seed is finished, without its checkpoint."""

import subprocess
from pathlib import Path

import pytest

LIB = Path(__file__).resolve().parents[1] / "studies" / "lib.sh"


def bash(script: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        ["bash", "-c", f"set -euo pipefail; . {LIB}; {script}"], cwd=cwd, capture_output=True, text=True
    )


def test_finish_seeds_runs_each_seeds_missing_steps_in_order(tmp_path: Path) -> None:
    for s in (0, 1):
        (tmp_path / f"cell_seed{s}").mkdir()
    (tmp_path / "cell_seed1" / "eval.json").write_text("{}")  # seed 1 was evaluated before a stop
    stub = 'threads=1; tool() { echo "$@" >> calls; }'
    done = bash(f"{stub}; finish_seeds cell_seed 0 2 eval policy card", tmp_path)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "calls").read_text().splitlines() == [
        "evaluate run=cell_seed0 threads=1",
        "evaluate run=cell_seed0 export=cell_seed0/policy.pt threads=1",
        "analyze run=cell_seed0/policy.pt card=only threads=1",
        "evaluate run=cell_seed1 export=cell_seed1/policy.pt threads=1",
        "analyze run=cell_seed1/policy.pt card=only threads=1",
    ]
    refused = bash(f"{stub}; finish_seeds cell_seed 0 1 evaluate", tmp_path)
    assert refused.returncode == 2 and "no step 'evaluate'" in refused.stderr


def test_collect_copies_finished_seeds_without_their_checkpoints_and_names_what_an_unfinished_one_lacks(
    tmp_path: Path,
) -> None:
    root = tmp_path / "root"
    done_files = ["config.yaml", "checkpoint.pt", "policy.pt", "policy.channel_card.json"]
    made = {  # cell -> the files of each of its seeds in root
        "case2_masac": [done_files, done_files, done_files],
        "case1_masac": [done_files[:3], done_files[:3], done_files[:3]],  # stopped before its cards
        "noncom_masac": [done_files[:3], done_files[:3], done_files[:3]],  # no command: no card to wait for
        "case3_isac": [done_files, None, ["config.yaml", "checkpoint.pt"]],  # trained in parts: one part still going
    }
    for cell, seeds in made.items():
        for s, files in enumerate(seeds):
            if files is None:
                continue
            d = root / f"{cell}_seed{s}"
            d.mkdir(parents=True)
            for f in files:
                (d / f).write_text(f)
    done = bash("collect root runs 0 3 config.yaml policy.pt policy.channel_card.json", tmp_path)
    assert done.returncode == 0, done.stderr
    said = done.stderr.splitlines()
    assert "collect: case1_masac_seed0 not finished (no policy.channel_card.json)" in said
    assert "collect: case3_isac_seed2 not finished (no policy.pt)" in said
    assert "collect: case3_isac: 1 of 3 seeds in runs" in said and "collect: case2_masac: 3 of 3 seeds in runs" in said
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == [
        "case2_masac_seed0",
        "case2_masac_seed1",
        "case2_masac_seed2",
        "case3_isac_seed0",
        "noncom_masac_seed0",
        "noncom_masac_seed1",
        "noncom_masac_seed2",
    ]
    assert sorted(p.name for p in (tmp_path / "runs" / "case2_masac_seed1").iterdir()) == [
        "config.yaml",
        "policy.channel_card.json",
        "policy.pt",
    ]
    (root / "case3_isac_seed2" / "policy.pt").write_text("policy.pt")  # the other part finishes: collect again
    (root / "case3_isac_seed2" / "policy.channel_card.json").write_text("card")
    again = bash("collect root runs 0 3 config.yaml policy.pt policy.channel_card.json", tmp_path)
    assert "collect: case3_isac: 2 of 3 seeds in runs" in again.stderr.splitlines()


@pytest.mark.parametrize(("first", "count", "said"), [("8", "5", "8..12"), ("-1", "5", "-1..3")])
def test_the_max_entropy_script_refuses_seeds_outside_the_fixed_ten(first, count, said, tmp_path: Path) -> None:
    script = LIB.parent / "max_entropy" / "run.sh"
    refused = subprocess.run(
        ["bash", str(script), "a25393e", str(tmp_path / "out"), "masac", "1", "case2", first, count],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert refused.returncode == 2
    assert refused.stderr.strip() == f"run.sh: seeds {said} are not within 0-9"
    assert not (tmp_path / "out").exists()
