"""A run dir is safe to share and to rerun into: one writer at a time, checkpoints that run no code when loaded, and
a report that names the file it cannot read."""

import os
import pickle
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from lf_torchrl.reporting.report import main as report
from lf_torchrl.training import checkpoint
from lf_torchrl.training.lock import LOCK, RunDirBusyError
from lf_torchrl.training.loop import run
from runs import metric_rows, tiny_cfg

HOLD = """
import sys, time
from pathlib import Path
from lf_torchrl.training.lock import RunLocks
locks = RunLocks([Path(sys.argv[1])])
print("held", flush=True)
time.sleep(600)
"""


def holder(run_dir: Path) -> subprocess.Popen:
    """A process that holds `run_dir`'s lock as a training does, until it is killed."""
    proc = subprocess.Popen([sys.executable, "-c", HOLD, str(run_dir)], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "held"
    return proc


def test_a_second_writer_is_refused_naming_the_first_and_a_dead_ones_lock_is_taken_over(tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    first = holder(run_dir)
    try:
        with pytest.raises(RunDirBusyError, match=f"being trained by process {first.pid} "):
            run(tiny_cfg(), run_dir)
        assert not (run_dir / "metrics.csv").exists() and not (run_dir / "config.yaml").exists()  # nothing written
    finally:
        first.send_signal(signal.SIGKILL)  # dies holding it: the lock file stays, the lock does not
        first.wait()
    assert (run_dir / LOCK).is_file()
    run(tiny_cfg(), run_dir)
    assert (run_dir / "summary.json").is_file()
    run(tiny_cfg(), tmp_path / "again")  # and a finished run's lock is free: the same run elsewhere, same digits
    assert metric_rows(run_dir) == metric_rows(tmp_path / "again")


def test_the_cli_refuses_a_busy_run_dir_in_one_line(tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    first = holder(run_dir)
    try:
        cmd = [sys.executable, "-m", "lf_torchrl.cli", "train", "experiment=smoke", f"hydra.run.dir={run_dir}"]
        out = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    finally:
        first.kill()
        first.wait()
    assert out.returncode == 2
    lines = [ln for ln in out.stderr.splitlines() if ln.startswith("lf-train: error:")]
    assert len(lines) == 1 and f"process {first.pid}" in lines[0], out.stderr


class Payload:
    """What a malicious checkpoint pickles: loading it the old way would run `os.system`."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return os.system, (f"touch {self.marker}",)


def test_a_checkpoint_that_would_run_code_is_refused_and_runs_none(tmp_path: Path) -> None:
    run_dir, marker = tmp_path / "run", tmp_path / "code-ran"
    run(tiny_cfg("experiment.stop_after_batches=4"), run_dir)
    path = run_dir / checkpoint.CHECKPOINT
    good = checkpoint.load(path)  # what the run wrote loads as it is
    assert good["format"] == checkpoint.FORMAT and "loss" in good["algorithm"]
    torch.save({**good, "metrics": Payload(marker)}, path, pickle_protocol=pickle.DEFAULT_PROTOCOL)
    with pytest.raises(checkpoint.CheckpointError, match=f"{path}: not a readable checkpoint"):
        checkpoint.load(path)
    time.sleep(0.1)
    assert not marker.exists()


def test_lf_report_names_a_foreign_config_in_one_line(tmp_path: Path, trained_run: Path, capsys) -> None:
    sweep = tmp_path / "sweep"
    sweep.mkdir()
    os.symlink(trained_run, sweep / "case1_maddpg_seed0")
    (sweep / "other_tool").mkdir()
    (sweep / "other_tool" / "config.yaml").write_text("model: resnet\nlr: 0.1\n")
    with pytest.raises(SystemExit) as exit_:
        report([f"sweep={sweep}"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        f"lf-report: error: {sweep}/other_tool/config.yaml: not an lf-train run's config (no key 'reward'); "
        f"move it out of {sweep}"
    ]


def test_a_checkpoint_from_before_the_algorithm_key_resumes_as_it_would_have(tmp_path: Path) -> None:
    """Checkpoints written before the algorithm's state had its own key spread it beside the run's keys; one of those
    resumes bit for bit as the run itself would have."""
    run(tiny_cfg("experiment.save_buffer=true"), tmp_path / "straight")
    run(tiny_cfg("experiment.save_buffer=true", "experiment.stop_after_batches=4"), tmp_path / "old")
    path = tmp_path / "old" / checkpoint.CHECKPOINT
    payload = torch.load(path, map_location="cpu", weights_only=False)
    flat = {k: v for k, v in payload.items() if k != "algorithm"} | payload["algorithm"]  # the old layout
    torch.save(flat, path)
    assert "loss" in torch.load(path, weights_only=False) and "algorithm" in checkpoint.load(path)
    run(tiny_cfg("experiment.save_buffer=true", "resume=auto"), tmp_path / "old")
    a, b = (
        checkpoint.load(d / checkpoint.CHECKPOINT)["algorithm"]["loss"]
        for d in (tmp_path / "straight", tmp_path / "old")
    )
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert metric_rows(tmp_path / "straight") == metric_rows(tmp_path / "old")
