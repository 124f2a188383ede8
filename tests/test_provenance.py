"""Provenance: what trained a run, written into its summary.json, read back by the report, kept across resumes."""

import importlib.util
import json
import subprocess
from pathlib import Path

import torch

from lf_torchrl.algorithms import ALGORITHMS
from lf_torchrl.reporting.results import load_runs
from lf_torchrl.training import checkpoint
from lf_torchrl.training.loop import run
from lf_torchrl.training.provenance import footing, git_state, matmul_kind, native_bf16
from runs import tiny_cfg

REPO = Path(__file__).resolve().parent.parent


def test_a_run_records_what_trained_it_and_the_report_reads_it(tmp_path: Path) -> None:
    run(tiny_cfg("experiment.episodes=8", "experiment.seeds=2", "algo.precision=bf16"), tmp_path / "case1_maddpg_seed0")
    for seed in (0, 1):
        done = json.loads((tmp_path / f"case1_maddpg_seed{seed}" / "summary.json").read_text())
        prov = done["provenance"]
        numerics = ALGORITHMS["maddpg"].numerics
        assert prov["footing"] == footing(numerics, "bf16") == f"n{numerics} bf16 {matmul_kind()}"
        assert prov["numerics"] == numerics
        assert prov["precision"] == "bf16" and prov["seeds_trained_together"] == [0, 1]
        assert prov["torch"] == torch.__version__ and prov["native_bf16"] == native_bf16()
        assert prov["from_episode"] == 0 and "stretches" not in prov
        head = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True, text=True)
        assert prov["commit"] == (head.stdout.strip() if head.returncode == 0 else None)
    (tmp_path / "case1_maddpg_seed0" / "eval.json").write_text(json.dumps({"trained_episodes": 8}))
    (read,) = [r for r in load_runs(tmp_path) if r.seed == 0]
    assert read.provenance == json.loads((tmp_path / "case1_maddpg_seed0" / "summary.json").read_text())["provenance"]


def test_a_resumed_run_lists_its_stretches_and_a_footing_change_is_called_mixed(tmp_path: Path, capsys) -> None:
    def said() -> list[str]:
        return [ln for ln in capsys.readouterr().err.splitlines() if "its footing will be mixed" in ln]

    cut, same = tmp_path / "cut", tmp_path / "same"
    for d in (cut, same):
        assert run(tiny_cfg("experiment.stop_after_batches=3"), d) is None
    assert run(tiny_cfg("resume=auto"), same)["provenance"]["footing"] == footing(ALGORITHMS["maddpg"].numerics, "fp32")
    assert said() == []  # the same footing: nothing to say
    payload = checkpoint.load(cut / checkpoint.CHECKPOINT)
    assert [s["from_episode"] for s in payload["provenance"]] == [0]
    payload["provenance"][0]["footing"] = "n1 fp32 AVX2"  # as if its first stretch ran on another machine
    checkpoint.save(cut / checkpoint.CHECKPOINT, payload)
    prov = run(tiny_cfg("resume=auto"), cut)["provenance"]
    assert [s["from_episode"] for s in prov["stretches"]] == [0, 6]  # 3 batches of 2 episodes
    assert prov["footing"] == f"mixed: n1 fp32 AVX2 + {footing(ALGORITHMS['maddpg'].numerics, 'fp32')}"
    (line,) = said()
    assert line.startswith("[lf-train] resuming a run trained on footing 'n1 fp32 AVX2' on 'n")


def test_a_code_change_makes_the_tree_dirty(tmp_path: Path) -> None:
    """Only the code paths count: a run written under outputs/ leaves the tree clean."""
    git = ["git", "-C", str(tmp_path), "-c", "user.name=t", "-c", "user.email=t@t"]
    (tmp_path / "lf_torchrl").mkdir()
    (tmp_path / "lf_torchrl" / "a.py").write_text("x = 1\n")
    subprocess.run([*git, "init", "-q"], check=True)
    subprocess.run([*git, "add", "."], check=True)
    subprocess.run([*git, "commit", "-qm", "a"], check=True)
    commit, dirty = git_state(tmp_path)
    assert len(commit) == 40 and dirty is False
    (tmp_path / "outputs").mkdir()
    (tmp_path / "outputs" / "summary.json").write_text("{}")
    assert git_state(tmp_path) == (commit, False)
    (tmp_path / "lf_torchrl" / "a.py").write_text("x = 2\n")
    assert git_state(tmp_path) == (commit, True)
    assert git_state(tmp_path / "nowhere") == (None, None)


def test_bf16_on_a_cpu_that_emulates_it_is_said_in_one_line(tmp_path: Path, monkeypatch, capsys) -> None:
    from lf_torchrl.training import experiment

    for native, said in ((None, True), ("AMX", False)):
        monkeypatch.setattr(experiment, "native_bf16", lambda native=native: native)
        run(tiny_cfg("experiment.episodes=4", "algo.precision=bf16"), tmp_path / str(native))
        lines = [ln for ln in capsys.readouterr().err.splitlines() if "bf16 is emulated here" in ln]
        assert len(lines) == (1 if said else 0)
        assert not said or lines[0].startswith("[lf-train] algo.precision=bf16 on a CPU without native bf16")


def test_the_study_scripts_guard_refuses_a_commit_of_another_footing(tmp_path: Path) -> None:
    """scripts/footing_guard.py (run by the study scripts from the training worktree): passes an algorithm with no
    runs in the sweep or runs of this checkout's footing, refuses one whose runs were trained on another."""
    here = footing(ALGORITHMS["mappo"].numerics, "fp32")

    def cell(name: str, algo: str, footing_: str, precision: str = "fp32") -> None:
        (tmp_path / name).mkdir()
        summary = {"algo": algo, "precision": precision, "provenance": {"footing": footing_}}
        (tmp_path / name / "summary.json").write_text(json.dumps(summary))

    spec = importlib.util.spec_from_file_location("footing_guard", REPO / "scripts" / "footing_guard.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    cell("case2_mappo_seed0", "mappo", here)
    cell("case2_ippo_seed0", "ippo", "n0 fp32 another CPU")
    cell("case2_maddpg_seed0", "maddpg", "n0 bf16 another CPU", precision="bf16")  # another precision: not held
    assert module.refusal(tmp_path, "fp32", ["mappo"]) is None
    assert module.refusal(tmp_path, "fp32", ["maddpg"]) is None  # no fp32 runs of it
    why = module.refusal(tmp_path, "fp32", ["mappo", "ippo"])
    assert why is not None and "ippo" in why and "n0 fp32 another CPU (1 runs)" in why

    # a replay here that trained the other footing's digits (scripts/same_digits.py) lets its label pass
    records = tmp_path / "same_digits.jsonl"
    ippo_here = footing(ALGORITHMS["ippo"].numerics, "fp32")

    def record(there: str, same: bool, here_: str = ippo_here) -> None:
        with records.open("a") as f:
            f.write(json.dumps({"footing_there": there, "footing_here": here_, "same_digits": same}) + "\n")

    record("n0 fp32 another CPU", True, here_="n0 fp32 a third CPU")  # a replay on another machine: no say here
    assert module.refusal(tmp_path, "fp32", ["ippo"], records) is not None
    record("n0 fp32 another CPU", True)
    assert module.refusal(tmp_path, "fp32", ["mappo", "ippo"], records) is None
    record("n0 fp32 another CPU", False)  # and one that did not: the label is refused again
    assert module.refusal(tmp_path, "fp32", ["ippo"], records) is not None


def test_the_one_footing_study_refuses_an_unknown_cell_before_anything_runs(tmp_path: Path) -> None:
    """scripts/one_footing_study.sh takes the cells to run; a name that is no cell is refused in one line naming
    it and the cells there are, before the CPU check, a worktree or a training (none is made here)."""
    wt = tmp_path / "wt"
    done = subprocess.run(
        ["bash", str(REPO / "scripts" / "one_footing_study.sh"), "HEAD", "1", "paper/case1_maddpg", "paper/case9_x"],
        capture_output=True,
        text=True,
        cwd=REPO,
        env={"PATH": "/usr/bin:/bin", "STUDY_WORKTREE": str(wt)},
    )
    assert done.returncode == 2
    assert "no cell 'paper/case9_x'" in done.stderr and "paper/case1_maddpg paper/case2_maddpg" in done.stderr
    assert not wt.exists()
