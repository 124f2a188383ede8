"""Sweeps beyond one process: submitit's executor, and a job preempted (SIGTERM, SIGKILL) then rerun."""

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
import torch

from lf_torchrl.training import checkpoint
from lf_torchrl.training.loop import run
from runs import TINY, tiny_cfg

LONG = ["experiment.episodes=200"]  # 100 batches: time to be interrupted


def _start(run_dir: Path, cwd: Path) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "lf_torchrl.cli", "train", *TINY, *LONG, "threads=1", f"hydra.run.dir={run_dir}"]
    return subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def _wait_for(path: Path, proc: subprocess.Popen, rows: int = 0) -> None:
    deadline = time.time() + 240
    while time.time() < deadline and proc.poll() is None:
        if path.is_file() and (not rows or len(path.read_text().splitlines()) > rows):
            return
        time.sleep(0.05)
    raise AssertionError(f"{path} did not appear (process returned {proc.poll()})")


def _same_params(a: Path, b: Path) -> None:
    pa, pb = (checkpoint.load(p / "checkpoint.pt")["algorithm"]["loss"] for p in (a, b))
    assert all(torch.equal(pa[k], pb[k]) for k in pa)


def test_the_suite_and_its_subprocesses_run_from_an_empty_home() -> None:
    """tests/conftest.py: HOME is a new dir of the suite's own, not the user's, in every process it starts."""
    import pwd

    real = Path(pwd.getpwuid(os.getuid()).pw_dir)
    seen = subprocess.run([sys.executable, "-c", "import pathlib; print(pathlib.Path.home())"], capture_output=True)
    home = Path(seen.stdout.decode().strip())
    assert home == Path.home() != real and home.name.startswith("lf-home-")


@pytest.fixture(scope="module")
def straight(tmp_path_factory) -> Path:
    """The LONG run trained straight through, once for every preemption below."""
    run_dir = tmp_path_factory.mktemp("straight") / "run"
    run(tiny_cfg(*LONG, "threads=1"), run_dir)
    return run_dir


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_a_preempted_job_rerun_with_resume_auto_ends_as_if_never_stopped(
    tmp_path: Path, sig: int, straight: Path
) -> None:
    cut = tmp_path / "cut"
    proc = _start(cut, tmp_path)
    _wait_for(cut / "checkpoint.pt", proc)
    _wait_for(cut / "metrics.csv", proc, rows=12)  # past the first checkpoints, updates running
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert not (cut / "summary.json").exists()
    if sig == signal.SIGTERM:  # a last checkpoint at the end of the batch, then exit 128 + 15
        assert proc.returncode == 143 and "SIGTERM: checkpointed at episode" in err
        assert err.rstrip().endswith(f"finish it with: lf-train resume={cut}")  # a lone run: resume=<its dir>
        at = checkpoint.load(cut / "checkpoint.pt")["progress"]["batches"]
        assert at == len((cut / "metrics.csv").read_text().splitlines()) - 1  # nothing after it was lost
    else:
        assert proc.returncode == -signal.SIGKILL
    summary = run(tiny_cfg(*LONG, "threads=1", "resume=auto"), cut)
    assert summary["episodes"] == 200
    _same_params(straight, cut)  # experiment.save_buffer=true: the rerun is bit-identical


def test_submitit_local_sweep_and_its_rerun(tmp_path: Path) -> None:
    """submitit's local executor: the same job pickling and result collection as SLURM."""
    sweep = tmp_path / "sweep"
    args = ["-m", *TINY, "experiment.episodes=8", "hydra/launcher=submitit_local", "hydra.launcher.timeout_min=10"]
    args += ["threads=1", "seed=0,1", "resume=auto", f"hydra.sweep.dir={sweep}"]
    cmd = [sys.executable, "-m", "lf_torchrl.cli", "train", *args]
    first = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert first.returncode == 0, first.stderr[-2000:]
    summaries = sorted(sweep.glob("*/summary.json"))
    assert [p.parent.name for p in summaries] == ["case1_maddpg_seed0", "case1_maddpg_seed1"]
    stamps = [p.stat().st_mtime_ns for p in summaries]
    again = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr[-2000:]
    assert [p.stat().st_mtime_ns for p in summaries] == stamps  # both skipped, not retrained
    logs = "".join(p.read_text() for p in (sweep / ".submitit").rglob("*_log.err"))
    assert logs.count("is finished; skipping") == 2


def test_slurm_preset_sizes_the_job_from_the_run() -> None:
    from hydra import compose, initialize_config_dir

    from lf_torchrl.config import CONF_DIR

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose(
            config_name="config",
            overrides=["hydra/launcher=slurm", "threads=4", "experiment.seeds=10", "hydra.launcher.partition=p"],
            return_hydra_config=True,
        )
        default = compose(config_name="config", overrides=["hydra/launcher=slurm"], return_hydra_config=True)
    launcher = cfg.hydra.launcher
    assert launcher._target_.endswith("SlurmLauncher") and launcher.partition == "p"
    assert launcher.cpus_per_task == 4 and launcher.mem_gb == 12 and launcher.timeout_min == 60
    assert default.hydra.launcher.cpus_per_task == 2 and default.hydra.launcher.mem_gb == 3


RAY_HEAD = ["--num-cpus=2", "--include-dashboard=false"]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for_ray(ray: Path, address: str, env: dict, head: subprocess.Popen) -> None:
    """Until the cluster at `address` answers (`ray status`), or fail with its head's error."""
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline:
        assert head.poll() is None, head.stderr.read().decode()[-2000:]
        if subprocess.run([str(ray), "status", f"--address={address}"], env=env, capture_output=True).returncode == 0:
            return
        time.sleep(2)
    raise AssertionError(f"no Ray cluster at {address} after 180 s")


def stop_group(head: subprocess.Popen) -> None:
    """SIGTERM to the head's process group (it stops its cluster's processes), SIGKILL if it lingers."""
    for sig, wait in ((signal.SIGTERM, 60), (signal.SIGKILL, 30)):
        try:
            os.killpg(head.pid, sig)
            head.wait(timeout=wait)
            return
        except ProcessLookupError:
            return
        except subprocess.TimeoutExpired:
            continue


def test_ray_launcher_on_a_local_cluster(tmp_path: Path) -> None:
    """A Ray head with 2 CPUs started here, the sweep's two runs sent to it, the cluster stopped after.

    From the suite's empty home (tests/conftest.py), as on a machine that never ran Ray: ray 2.61 turns token
    authentication on, so the token is made first, as the README tells a user (`ray get-auth-token --generate`
    writes ~/.ray/auth_token, where `ray start` and the launcher's `ray.init` find it)."""
    ray = Path(sys.executable).with_name("ray")
    assert not (Path.home() / ".ray").exists()
    short = tempfile.mkdtemp(prefix="ray")  # Ray's unix sockets live here: pytest's tmp_path is too long a path
    env = {**os.environ, "RAY_TMPDIR": short}
    token = subprocess.run([str(ray), "get-auth-token", "--generate"], env=env, capture_output=True, timeout=120)
    assert token.returncode == 0 and (Path.home() / ".ray" / "auth_token").is_file(), token.stderr[-2000:]
    port = free_port()
    # --block keeps `ray start` in the foreground with the cluster's processes in its own process group, so the
    # test stops that group and only it (`ray stop` would stop every Ray process of the user on this machine).
    head = subprocess.Popen(
        [str(ray), "start", "--head", "--block", "--node-ip-address=127.0.0.1", f"--port={port}", *RAY_HEAD],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    try:
        wait_for_ray(ray, f"127.0.0.1:{port}", env, head)
        sweep = tmp_path / "sweep"
        args = [
            "-m",
            *TINY,
            "experiment.episodes=8",
            "hydra/launcher=ray",
            f"+hydra.launcher.ray.init.address=127.0.0.1:{port}",
        ]
        # hydra-ray-launcher 1.2.2 sets object_store_memory unless given, and ray 2.61 refuses it for a cluster
        # that is already running: None is ray.init's own default.
        args.append("+hydra.launcher.ray.init.object_store_memory=null")
        args += ["threads=1", "seed=0,1", f"hydra.sweep.dir={sweep}"]
        out = subprocess.run(
            [sys.executable, "-m", "lf_torchrl.cli", "train", *args],
            cwd=tmp_path,
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert out.returncode == 0, out.stderr[-3000:]
        summaries = sorted(sweep.glob("*/summary.json"))
        assert [p.parent.name for p in summaries] == ["case1_maddpg_seed0", "case1_maddpg_seed1"]
        assert "case1_maddpg_seed1: episode 8/8" in out.stderr  # the workers' progress comes back
    finally:
        stop_group(head)
        shutil.rmtree(short, ignore_errors=True)
        shutil.rmtree(Path.home() / ".ray", ignore_errors=True)
