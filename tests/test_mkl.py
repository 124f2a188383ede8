"""MKL's own kernels on an AMD CPU (lf_torchrl/runtime/mkl.py): the library it builds, the kernels MKL then runs,
and the footing that names them."""

import ctypes
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from lf_torchrl.runtime import mkl
from lf_torchrl.training.loop import run
from runs import tiny_cfg

# In a new process: what MKL runs, the footing's matmul kind, and a product checked against float64.
PROBE = """
import json, torch
from lf_torchrl.runtime import mkl
from lf_torchrl.training.provenance import matmul_kind
g = torch.Generator().manual_seed(0)
a, b = torch.randn(4, 300, 200, generator=g), torch.randn(4, 200, 100, generator=g)
err = ((a @ b).double() - a.double() @ b.double()).abs().max().item()
status, lib = mkl.use_mkl_kernels(), mkl.library() and str(mkl.library())
print(json.dumps({"branch": mkl.mkl_branch(), "kind": matmul_kind(), "status": status, "err": err, "lib": lib}))
"""


PREPARED = "from lf_torchrl.runtime import prepare_process\nprepare_process([], 'probe')"  # as an lf-* command


def probe(first: str, **env: str) -> dict:
    code = f"{first}\n" + PROBE  # what runs before torch loads, then the probe
    # without the suite's own LD_PRELOAD (its process was prepared as a command's), unless the probe asks for one
    base = {k: v for k, v in os.environ.items() if k != "LD_PRELOAD"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env={**base, **env})
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None, reason="needs a C compiler")
def test_the_vendor_library_builds_once_and_answers_yes(tmp_path: Path, monkeypatch) -> None:
    lib = mkl.build(tmp_path)
    assert lib is not None and lib.parent == tmp_path
    assert ctypes.CDLL(str(lib)).mkl_serv_intel_cpu_true() == 1
    built = lib.stat().st_mtime_ns
    assert mkl.build(tmp_path) == lib and lib.stat().st_mtime_ns == built  # cached, not rebuilt
    assert [p.name for p in tmp_path.iterdir()] == [lib.name]  # no temp files left
    monkeypatch.setattr(mkl.shutil, "which", lambda name: None)  # no compiler: nothing built, no error
    (elsewhere := tmp_path / "elsewhere").mkdir()
    assert mkl.build(elsewhere) is None and not any(elsewhere.iterdir())


def test_mkl_runs_its_own_kernels_on_an_amd_cpu_and_the_footing_names_them() -> None:
    fast, generic = probe(PREPARED), probe(PREPARED, LF_TORCHRL_MKL_AMD="generic")
    late = probe(f"import torch\n{PREPARED}")  # torch before the command's step: MKL has chosen its kernels already
    plain = probe("import lf_torchrl")  # a library user: importing the package loads nothing
    for got in (fast, generic, late):
        assert got["err"] < 1e-3  # fp32 products of 200 terms, against float64
    amd, compiler = mkl.cpu_vendor() == "AuthenticAMD", bool(shutil.which("cc") or shutil.which("gcc"))
    assert fast["status"] == ("loaded" if amd and compiler else "no C compiler" if amd else "not AMD")
    if fast["status"] != "loaded" or fast["branch"] is None:  # Intel's CPU, no compiler, or no MKL: nothing changes
        assert fast["kind"] == generic["kind"] == late["kind"] and "MKL path" not in fast["kind"]
        return
    assert fast["branch"] > 0
    assert fast["kind"].endswith(f" MKL path {fast['branch']}")
    assert generic["status"].startswith("kept generic") and generic["branch"] == 0
    assert late["branch"] == 0 and generic["kind"] == late["kind"] == fast["kind"].rsplit(" MKL path", 1)[0]
    assert plain["branch"] == 0 and plain["kind"] == generic["kind"]
    # preloaded, the library gives MKL's own kernels to torch imported first (older code: scripts/same_digits.py)
    assert Path(fast["lib"]).is_file() and generic["lib"] is None
    preloaded = probe("import torch", LD_PRELOAD=fast["lib"])
    assert preloaded["branch"] == fast["branch"]


def test_mkls_generic_code_on_an_amd_cpu_is_said_in_one_line(tmp_path: Path, monkeypatch, capsys) -> None:
    from lf_torchrl.training import experiment

    monkeypatch.setattr(experiment.mkl, "cpu_vendor", lambda: "AuthenticAMD")
    for branch, said in ((0, True), (7, False)):
        monkeypatch.setattr(experiment.mkl, "mkl_branch", lambda branch=branch: branch)
        run(tiny_cfg("experiment.episodes=4"), tmp_path / str(branch))
        lines = [ln for ln in capsys.readouterr().err.splitlines() if "generic fp32 code" in ln]
        assert len(lines) == (1 if said else 0)
        assert not said or lines[0].startswith("[lf-train] MKL runs its generic fp32 code on this AMD CPU")
