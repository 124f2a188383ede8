"""The README's numbers come from the runs: its results block, regenerated from the committed grid, is what the
README holds, and the README stays a page for users."""

import json
import re
import shutil
from pathlib import Path

import pytest

from lf_torchrl.reporting.readme import (
    CHANNEL_END,
    CHANNEL_START,
    END,
    REPLICATION_END,
    REPLICATION_START,
    START,
    TEAMS_END,
    TEAMS_START,
    channel_block,
    policies_block,
    replication_block,
    results_block,
    write_readme,
)

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def test_the_readme_results_block_is_what_the_committed_grid_gives(monkeypatch) -> None:
    monkeypatch.chdir(ROOT)  # the block names the grid as the README's command does
    text = README.read_text()
    block = text[text.index(START) : text.index(END) + len(END)]
    assert block == results_block(Path("studies/paper_grid"))


def test_the_readme_replication_block_is_what_the_committed_study_gives(monkeypatch) -> None:
    monkeypatch.chdir(ROOT)
    text = README.read_text()
    block = text[text.index(REPLICATION_START) : text.index(REPLICATION_END) + len(REPLICATION_END)]
    assert block == replication_block(Path("studies/replication"))


def test_write_readme_replaces_only_the_block(tmp_path: Path) -> None:
    readme = tmp_path / "README.md"
    readme.write_text(f"# title\n\nbefore\n\n{START}\nstale 12,345\n{END}\n\nafter\n")
    assert write_readme(readme, ROOT / "studies" / "paper_grid")
    text = readme.read_text()
    assert text.startswith("# title\n\nbefore\n\n") and text.endswith("\n\nafter\n") and "stale" not in text
    assert not write_readme(readme, ROOT / "studies" / "paper_grid")  # written once, unchanged after


def test_the_readme_is_for_users() -> None:
    text = README.read_text()
    assert len(text.splitlines()) <= 200
    # no issue numbers or commit hashes
    assert not re.search(r"\bissue \d+|\b[0-9a-f]{7,40}\b(?![0-9a-f])", text.replace(START, ""))
    assert "../shared" not in text


def test_the_readme_channel_block_is_what_the_committed_teams_give(monkeypatch) -> None:
    monkeypatch.chdir(ROOT)
    text = README.read_text()
    block = text[text.index(CHANNEL_START) : text.index(CHANNEL_END) + len(CHANNEL_END)]
    assert block == channel_block(Path("studies/replication/runs"))


def test_the_channel_block_counts_and_divides_what_it_is_given(tmp_path: Path) -> None:
    for seed, (bits, p) in enumerate([(0.2, 0.01), (0.1, 0.5)]):  # one team above its null, one not
        card = {"reward": "case2", "algo": "maddpg", "signalling_bearing": {"bits": bits, "p": p}, "influence": 0.3}
        (tmp_path / f"case2_maddpg_seed{seed}.channel_card.json").write_text(json.dumps(card))
    played = {"self_play_mean": 50.0, "cross_play_mean": 25.0, "relabelled_cross_play_mean": 40.0}
    (tmp_path / "crossplay_case2_maddpg.json").write_text(json.dumps(played))
    block = channel_block(tmp_path)
    assert "| maddpg | case2 | 2 | 0.150: 1 of 2 | 0.300 | 50.0 / 25.0 / 40.0 |" in block
    assert "above their permutation null in 1 of 2 teams" in block
    assert (
        "the teams capture 50% of what they capture in self-play, and 80% with the leader's commands relabelled"
        in block
    )


def test_the_shipped_teams_table_is_what_their_files_give(tmp_path: Path) -> None:
    folder = ROOT / "studies" / "paper_grid" / "policies"
    text = (folder / "README.md").read_text()
    block = text[text.index(TEAMS_START) : text.index(TEAMS_END) + len(TEAMS_END)]
    assert block == policies_block(folder)
    for f in ("case2.pt", "case2.eval.json"):  # a file without its evaluation is named
        shutil.copy(folder / f, tmp_path / f)
    assert "| `case2.pt` | maddpg | case2 | 0 | 45,000 | 108 KB |" in policies_block(tmp_path)
    (tmp_path / "case2.eval.json").unlink()
    with pytest.raises(FileNotFoundError, match=r"case2\.pt has no case2\.eval\.json"):
        policies_block(tmp_path)
