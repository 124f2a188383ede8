"""A user's mistake, for every command: one line naming the key or file, exit status 2, no traceback."""

import subprocess
import sys
from pathlib import Path

import pytest

from lf_torchrl.bench import command as bench
from lf_torchrl.evaluation import analysis as analyze
from lf_torchrl.reporting import report


def _one_line(err: str, tool: str, message: str) -> None:
    lines = [line for line in err.strip().splitlines() if not line.startswith("\x1b")]  # torchrl's INFO lines
    assert lines[-1].startswith(f"{tool}: error: ") and message in lines[-1], err[-1500:]
    assert "Traceback" not in err


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["env.view_radius=-1"], "env.view_radius=-1.0 is not allowed"),
        (["experiment.seeds=0"], "experiment.seeds=0 is not allowed"),
        (["device=cuda"], "device=cuda: CUDA is not available here"),
        (["resume=/nowhere/run"], "/nowhere/run/checkpoint.pt: no checkpoint there"),
        # Hydra's own composition errors: an unknown key, an unknown option, a value of the wrong type
        (["bogus=1"], "Could not override 'bogus'. To append to your config use +bogus=1"),
        (["reward=case9"], "Could not find 'reward/case9' Available options in 'reward': case1 case2 case3 noncom"),
        (["seed=abc"], "Error merging override seed=abc (Value 'abc' of type 'str' could not be converted to Integer)"),
    ],
)
def test_lf_train_user_errors(tmp_path: Path, args: list[str], message: str, monkeypatch, capsys) -> None:
    """The console script's own entry point in this process (one Python start for all; the real command's
    start and exit status are `test_lf_train_exits_2_on_a_user_error`)."""
    if "device=cuda" in args:
        import torch

        if torch.cuda.is_available():
            pytest.skip("this machine has CUDA: the refusal is for machines without it")
    from lf_torchrl.cli.train_app import cli

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "argv", ["lf-train", "experiment=smoke", f"hydra.run.dir={tmp_path}/run", *args])
    with pytest.raises(SystemExit) as exit_:
        cli()
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    _one_line(err, "lf-train", message)
    assert "schema" not in err  # the typed schemas live apart from the options a user picks from
    assert not (tmp_path / "run" / "config.yaml").exists()


def test_lf_train_exits_2_on_a_user_error(tmp_path: Path) -> None:
    cmd = [
        sys.executable,
        "-m",
        "lf_torchrl.cli",
        "train",
        "experiment=smoke",
        f"hydra.run.dir={tmp_path}/run",
        "seed=abc",
    ]
    out = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert out.returncode == 2
    _one_line(out.stderr, "lf-train", "Error merging override seed=abc")


@pytest.mark.parametrize(
    ("main", "argv", "tool", "message"),
    [
        (analyze.main, ["run=/nowhere"], "lf-analyze", "/nowhere/checkpoint.pt: no checkpoint there"),
        (analyze.main, ["games=3"], "lf-analyze", "usage: lf-analyze"),
        (report.main, ["sweep=/nowhere"], "lf-report", "sweep=/nowhere: no run dir"),
        (
            report.main,
            ["sweep=x", "bogus=1"],
            "lf-report",
            "Could not override 'bogus' (Key 'bogus' not in 'ReportArgs')",
        ),
        (analyze.main, ["run=x", "games=many"], "lf-analyze", "Value 'many' of type 'str' could not be converted"),
        (bench.main, ["train", "algo.precision=fp8"], "lf-bench", "algo.precision='fp8' is not allowed"),
        (bench.main, ["train", "bogus=1"], "lf-bench", "Could not override 'bogus'"),
    ],
)
def test_other_commands_user_errors(main, argv: list[str], tool: str, message: str, capsys) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    _one_line(capsys.readouterr().err, tool, message)


def test_a_refused_job_does_not_end_the_sweep(tmp_path: Path) -> None:
    """prose_case3 reads case 3 only: its case1 job is refused in one line, the case3 job still runs."""
    from runs import TINY

    sweep = tmp_path / "sweep"
    args = ["-m", *TINY, "experiment.episodes=8", "reading=prose_case3", "reward=case1,case3"]
    args.append(f"hydra.sweep.dir={sweep}")
    out = subprocess.run(
        [sys.executable, "-m", "lf_torchrl.cli", "train", *args],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 2
    assert "lf-train: error: job " in out.stderr and "reading=prose_case3 reads reward=case3 only" in out.stderr
    assert (sweep / "prose_case3" / "case3_maddpg_seed0" / "summary.json").is_file()
    assert "1 job(s) refused" in out.stderr and "Traceback" not in out.stderr
    done = "sweep/prose_case3/case3_maddpg_seed0"  # the finished job says where it is and what to run next
    assert f"[lf-train] done: {done}; next: lf-evaluate run={done}, lf-analyze run={done}" in out.stderr
    assert out.stderr.count("[lf-train] done:") == 1  # the refused job says no such thing


def test_lf_report_starts_without_torch() -> None:
    """lf-report reads JSON and draws figures: importing it must not pull in torch (seconds before a typo is told)."""
    code = "import sys, lf_torchrl.reporting.report; assert 'torch' not in sys.modules, 'torch imported'"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-1000:]


@pytest.mark.parametrize(
    ("tool", "schema"),
    [
        ("lf-report", "lf_torchrl.reporting.report:ReportArgs"),
        ("lf-evaluate", "lf_torchrl.evaluation.evaluate:EvaluateArgs"),
        ("lf-analyze", "lf_torchrl.evaluation.analysis:AnalyzeArgs"),
    ],
)
def test_help_lists_every_key_with_its_default_and_what_it_does(tool: str, schema: str) -> None:
    import dataclasses
    import importlib

    module, name = schema.split(":")
    fields = dataclasses.fields(getattr(importlib.import_module(module), name))
    done = subprocess.run(
        [sys.executable, "-m", "lf_torchrl.cli", tool.removeprefix("lf-"), "--help"], capture_output=True, text=True
    )
    assert done.returncode == 0 and done.stdout.startswith(f"usage: {tool} key=value")
    lines = done.stdout.splitlines()
    for f in fields:
        line = next((x for x in lines if x.startswith(f"  {f.name}=")), None)
        assert line is not None and len(line.split()) > 1, f"{tool} --help: {f.name} undocumented"
