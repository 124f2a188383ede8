"""The process is the user's: importing lf_torchrl changes nothing in it, MKL's vendor library is loaded only from a
private directory and only by the command line, and a run's thread count is fixed for its whole life, so the same
command gives the same digits whatever else the machine runs."""

import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from lf_torchrl.runtime import mkl
from lf_torchrl.runtime.threads import run_threads
from lf_torchrl.training import checkpoint
from lf_torchrl.training.loop import run
from runs import metric_rows, tiny_cfg

# In a fresh process: import every lf_torchrl module (the third-party libraries they use first, so that what those
# cache is theirs), and report what the package's imports did to the process.
IMPORT_ALL = r"""
import ctypes, json, os, pkgutil, signal, subprocess, sys, importlib, traceback
import torch, torchrl, tensordict, hydra, omegaconf, matplotlib, pettingzoo, scipy, tqdm  # noqa: F401
import lf_torchrl
seen = {"popen": [], "cdll": []}
popen_init, cdll_init = subprocess.Popen.__init__, ctypes.CDLL.__init__
def popen(self, *a, **k):
    seen["popen"].append(str(a[0] if a else k.get("args")))
    return popen_init(self, *a, **k)
def cdll(self, name, *a, **k):
    caller = traceback.extract_stack()[-2].filename  # the package's own call, not a library it imports
    if "/lf_torchrl/" in caller:
        seen["cdll"].append(str(name))
    return cdll_init(self, name, *a, **k)
subprocess.Popen.__init__, ctypes.CDLL.__init__ = popen, cdll
before = {"threads": torch.get_num_threads(), "env": dict(os.environ), "sigterm": signal.getsignal(signal.SIGTERM)}
names = [m.name for m in pkgutil.walk_packages(lf_torchrl.__path__, "lf_torchrl.") if not m.name.endswith("__main__")]
for name in names:
    importlib.import_module(name)
maps = open("/proc/self/maps").read() if os.path.exists("/proc/self/maps") else ""
print(json.dumps({
    "modules": len(names),
    "popen": seen["popen"], "cdll": seen["cdll"],
    "threads": [before["threads"], torch.get_num_threads()],
    "env_changed": sorted(k for k in set(before["env"]) | set(os.environ) if before["env"].get(k) != os.environ.get(k)),
    "sigterm_same": signal.getsignal(signal.SIGTERM) == before["sigterm"],
    "vendor_library_mapped": "mkl_vendor_" in maps,
}))
"""


def files_under(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def fresh_env(tmp_path: Path) -> dict[str, str]:
    """A process environment with its own empty home, caches and temp dir."""
    home, tmp = tmp_path / "home", tmp_path / "tmp"
    home.mkdir()
    tmp.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "XDG_CACHE_HOME")}
    return {**env, "HOME": str(home), "TMPDIR": str(tmp), "XDG_CACHE_HOME": str(home / ".cache")}


def test_importing_every_module_compiles_nothing_writes_nothing_and_changes_no_setting(tmp_path: Path) -> None:
    env = fresh_env(tmp_path)
    warm = subprocess.run([sys.executable, "-c", IMPORT_ALL], env=env, capture_output=True, text=True, timeout=600)
    assert warm.returncode == 0, warm.stderr
    assert not list(tmp_path.rglob("mkl_vendor_*"))  # nothing built, anywhere (a first import)
    before = files_under(tmp_path)
    out = subprocess.run([sys.executable, "-c", IMPORT_ALL], env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["modules"] >= 40  # every module of the package was imported
    assert got["popen"] == []  # no compiler, no git, no process of any kind
    assert got["cdll"] == []  # no library loaded by the package (libc for mallopt or madvise, MKL's vendor answer)
    assert got["threads"][0] == got["threads"][1]
    assert got["env_changed"] == []  # no LD_PRELOAD, no MKL or OpenMP variable
    assert got["sigterm_same"] and not got["vendor_library_mapped"]
    assert files_under(tmp_path) == before  # no file written: no cache, no library, no temp file


def vendor_library_that_tells(path: Path, marker: Path) -> None:
    """A library under the name `mkl.build` gives its own, whose constructor writes `marker` when it is loaded."""
    src = path.with_suffix(".c")
    src.write_text(
        "#include <stdio.h>\n"
        f'__attribute__((constructor)) static void planted(void) {{ FILE *f = fopen("{marker}", "w"); '
        'if (f) { fputs("loaded", f); fclose(f); } }\n'
        "int mkl_serv_intel_cpu_true(void) { return 1; }\n"
    )
    compiler = shutil.which("cc") or shutil.which("gcc")
    assert compiler is not None, "the planted-library test needs a C compiler (cc or gcc), as the MKL step does"
    subprocess.run([compiler, "-shared", "-fPIC", "-o", str(path), str(src)], check=True)
    src.unlink()


def planted_name() -> str:
    return f"mkl_vendor_{hashlib.sha256(mkl.SOURCE.encode()).hexdigest()[:12]}.so"


PREPARE = (
    "import json, lf_torchrl; from lf_torchrl.runtime import prepare_process, mkl; "
    "print(json.dumps(prepare_process([], 'test')))"
)


@pytest.mark.parametrize("where", ["temp dir, no cache dir", "a cache dir others can write"])
def test_a_library_planted_under_the_expected_name_is_never_loaded(tmp_path: Path, where: str) -> None:
    env, marker = fresh_env(tmp_path), tmp_path / "planted-library-ran"
    if where == "temp dir, no cache dir":  # the old fallback: the shared temp dir when the cache cannot be made
        (tmp_path / "not-a-dir").write_text("")
        env["XDG_CACHE_HOME"] = str(tmp_path / "not-a-dir" / "cache")
        vendor_library_that_tells(Path(env["TMPDIR"]) / planted_name(), marker)
    else:
        cache = Path(env["XDG_CACHE_HOME"]) / "lf-torchrl"
        cache.mkdir(parents=True)
        vendor_library_that_tells(cache / planted_name(), marker)
        cache.chmod(0o777)
    out = subprocess.run([sys.executable, "-c", PREPARE], env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert not marker.exists(), "a planted library ran inside the process"
    status = json.loads(out.stdout.strip().splitlines()[-1])["mkl_kernels"]
    if mkl.cpu_vendor() == "AuthenticAMD":  # where the step runs at all, it says why it loaded nothing
        assert status.startswith("not loaded")
        assert "MKL's own kernels not used" in out.stderr and len(out.stderr.strip().splitlines()) == 1


def test_the_cache_dir_must_be_this_users_and_private(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    made, why = mkl.private_dir()
    assert made == tmp_path / "lf-torchrl" and why == "" and (made.stat().st_mode & 0o777) == 0o700
    made.chmod(0o755)  # readable by others: made private again
    assert mkl.private_dir()[0] == made and (made.stat().st_mode & 0o777) == 0o700
    made.chmod(0o775)  # writable by the group: refused, and left as it is
    assert mkl.private_dir() == (None, f"{made} can be written by others (mode 775)")
    made.chmod(0o700)
    planted = made / planted_name()
    planted.write_bytes(b"\x7fELF")
    planted.chmod(0o666)  # a library in the private dir that others could have rewritten: not used
    assert mkl.build(made) is None
    planted.unlink()
    made.rmdir()
    (tmp_path / "elsewhere").mkdir()
    made.symlink_to(tmp_path / "elsewhere")  # a link to another dir is not the user's private dir
    assert mkl.private_dir()[0] is None


def test_the_run_thread_count_is_fixed_and_a_resume_keeps_the_recorded_one() -> None:
    cores = len(os.sched_getaffinity(0))
    assert run_threads("auto") == cores
    assert run_threads("auto", recorded=1) == 1  # resuming: the count the run trained with
    assert run_threads(3) == 3 and run_threads(3, recorded=1) == 3  # a count given is that count
    assert run_threads("follow") is None and run_threads(0) is None  # 0: the old name of follow
    for bad in ("many", -1, True, 1.5):
        with pytest.raises(ValueError, match="threads="):
            run_threads(bad)


def weights(run_dir: Path) -> dict:
    return checkpoint.load(run_dir / checkpoint.CHECKPOINT)["algorithm"]["loss"]


def busy_process() -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", "while True: pass"])


def test_the_default_config_gives_the_same_digits_beside_a_busy_process(tmp_path: Path, every_core) -> None:
    alone = tmp_path / "alone"
    run(tiny_cfg(), alone)
    neighbour = busy_process()
    try:
        run(tiny_cfg(), tmp_path / "beside")
    finally:
        neighbour.kill()
    assert metric_rows(alone) == metric_rows(tmp_path / "beside")
    a, b = weights(alone), weights(tmp_path / "beside")
    assert all(torch.equal(a[k], b[k]) for k in a)
    summary = json.loads((alone / "summary.json").read_text())
    assert summary["provenance"]["threads"] == every_core  # recorded in the run's provenance


def test_a_run_resumed_under_another_load_continues_the_same_digits(tmp_path: Path, every_core) -> None:
    whole = tmp_path / "whole"
    run(tiny_cfg("threads=1"), whole)
    part = tmp_path / "part"
    run(tiny_cfg("threads=1", "experiment.stop_after_batches=4", "experiment.save_buffer=true"), part)
    neighbour = busy_process()
    try:  # resumed with threads=auto: the recorded count (1), not this process's cores
        run(tiny_cfg("resume=auto", "experiment.save_buffer=true"), part)
    finally:
        neighbour.kill()
    assert metric_rows(whole) == metric_rows(part)
    a, b = weights(whole), weights(part)
    assert all(torch.equal(a[k], b[k]) for k in a)
    stretches = json.loads((part / "summary.json").read_text())["provenance"]["stretches"]
    assert [s["threads"] for s in stretches] == [1, 1]
