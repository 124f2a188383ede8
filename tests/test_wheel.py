"""The package as a user installs it: a wheel built from this tree, installed (not editable) into a new venv, used
from a directory that is not the checkout: the env from Python, lf-train, lf-evaluate on a shipped policy file
and lf-report on a committed sweep.

The new venv borrows the test environment's third-party libraries (a .pth line to its site-packages, whose own
.pth files, the editable install's among them, are not run), so that only lf-torchrl comes from the wheel."""

import json
import shutil
import site
import subprocess
import sys
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "studies" / "paper_grid" / "policies" / "case2.pt"
SWEEP = ROOT / "studies" / "paper_grid"


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """The bin dir of a new venv with the wheel installed."""
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"  # a copy: setuptools writes its build/ beside the sources, and the checkout stays as it is
    shutil.copytree(ROOT / "lf_torchrl", src / "lf_torchrl", ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    build = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-w", str(tmp / "dist"), str(src)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert build.returncode == 0, build.stderr[-3000:]
    (wheel,) = (tmp / "dist").glob("lf_torchrl-*.whl")
    env_dir = tmp / "venv"
    venv.create(env_dir, with_pip=True)
    py = env_dir / "bin" / "python"
    where = subprocess.run(
        [str(py), "-c", "import site; print(site.getsitepackages()[0])"], capture_output=True, text=True
    )
    Path(where.stdout.strip(), "borrowed.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    install = subprocess.run(
        [str(py), "-m", "pip", "install", "--no-deps", "--no-index", str(wheel)], capture_output=True, text=True
    )
    assert install.returncode == 0, install.stderr[-3000:]
    return env_dir / "bin"


def sh(bin_dir: Path, cwd: Path, *cmd: str) -> subprocess.CompletedProcess:
    out = subprocess.run([str(bin_dir / cmd[0]), *cmd[1:]], cwd=cwd, capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, f"{' '.join(cmd)}:\n{out.stderr[-3000:]}"
    return out


def test_the_wheel_holds_the_config_groups_and_builds_the_env_elsewhere(installed: Path, tmp_path: Path) -> None:
    code = (
        "import json, lf_torchrl; from lf_torchrl import LeaderFollowerEnv\n"
        "env = LeaderFollowerEnv(None, 'case2', num_envs=2, seed=0)\n"
        "td = env.rollout(5)\n"
        "print(json.dumps({'file': lf_torchrl.__file__, 'steps': td.batch_size[-1]}))"
    )
    got = json.loads(sh(installed, tmp_path, "python", "-c", code).stdout.strip().splitlines()[-1])
    assert Path(got["file"]).is_relative_to(installed.parent) and not Path(got["file"]).is_relative_to(ROOT)
    assert got["steps"] == 5


def test_the_commands_run_from_the_wheel(installed: Path, tmp_path: Path) -> None:
    sh(
        installed,
        tmp_path,
        "lf-train",
        "experiment=smoke",
        "experiment.episodes=40",
        "hydra.run.dir=run",
        "logger=none",
    )
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["episodes"] == 40 and summary["provenance"]["commit"] is None  # no checkout: no commit to name
    policy = tmp_path / "case2.pt"
    shutil.copy(SHIPPED, policy)
    sh(installed, tmp_path, "lf-evaluate", f"run={policy}", "episodes=20")
    assert json.loads((tmp_path / "case2.eval.json").read_text())["trained"]["episodes"] == 20
    sweep = tmp_path / "paper"
    shutil.copytree(SWEEP, sweep, ignore=shutil.ignore_patterns("*.png", "*.gif", "policies"))
    sh(installed, tmp_path, "lf-report", f"sweep={sweep}")
    assert (sweep / "fig4_captures.png").is_file() and (sweep / "results.md").is_file()
