"""MKL's own kernels on an AMD CPU: fp32 matmuls at what the machine can do. A command-line step, never run on import.

torch's x86 CPU build does its fp32 matmuls in Intel's MKL, which asks `mkl_serv_intel_cpu_true()` whether the
CPU is Intel's and, where it is not, runs a generic code path instead of the AVX2 or AVX-512 kernels the CPU
has. On a 2-core AMD EPYC with AVX-512 (torch 2.13, MKL 2024.2, one thread; `benchmarks/mkl_amd.py`, processes
alternated) that path ran a 1024^3 sgemm at 55 GFLOP/s against 80 with MKL's own kernels, the hidden layers' bmm
1.5x slower, and MADDPG's update round 1.12x (one seed) and 1.21x (ten) slower.

`use_mkl_kernels()`, which the `lf-*` commands call first thing (`runtime.prepare_process`; `runtime.mkl_kernels`
turns it off), builds once, with the machine's C compiler, a library whose only function answers that question
yes, and loads it into the global symbol scope. It is built into and loaded from `$XDG_CACHE_HOME/lf-torchrl`
only, a directory that the user owns with mode 0700, checked before anything is loaded from it; where there is
no such directory nothing is loaded (never from a shared or world-writable one). It has to come before torch
loads: libtorch binds MKL's call to the first definition in that scope when it loads (loaded after `import
torch`, the library changes nothing; tests/test_mkl.py starts a process each way). `mkl_branch()` reads the code
path MKL picked, and `provenance.matmul_kind` names it, so a run's footing says which kernels made its digits.
bf16 matmuls are oneDNN's, which looks at the CPU's features, not its vendor. `LF_TORCHRL_MKL_AMD=generic` keeps
MKL's generic path. TorchRL and torch offer no switch for this (MKL's `MKL_CBWR=AVX2` did not speed up the round).
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import os
import platform
import shutil
import stat
import subprocess
import tempfile
from pathlib import Path

SOURCE = "int mkl_serv_intel_cpu_true(void) { return 1; }\n"
ENV = "LF_TORCHRL_MKL_AMD"  # "generic": leave MKL's vendor check as it is

_state: dict[str, str | Path] = {}  # what use_mkl_kernels did ("loaded", or why not) and the library it loaded


@functools.cache
def cpuinfo(*keys: str) -> str:
    """The value of the first /proc/cpuinfo line that starts with one of `keys` (Linux), empty where there is none.
    Here, not in `provenance`, because this module must not import torch."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return ""
    line = next((ln for ln in text.splitlines() if ln.startswith(keys)), "")
    return line.partition(":")[2].strip()


def cpu_vendor() -> str:
    """/proc/cpuinfo's vendor_id (`AuthenticAMD`, `GenuineIntel`), empty where there is none."""
    return cpuinfo("vendor_id")


def private_dir() -> tuple[Path | None, str]:
    """($XDG_CACHE_HOME or ~/.cache)/lf-torchrl, made with mode 0700 if it is not there, and the reason it is
    refused where it is not a directory that this user owns and no one else can write (None, why)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    path = Path(base) / "lf-torchrl"
    try:
        Path(base).mkdir(parents=True, exist_ok=True)
        path.mkdir(mode=0o700, exist_ok=True)
        st = path.lstat()
    except OSError as e:
        return None, f"no private cache dir ({e.__class__.__name__}: {e})"
    if not stat.S_ISDIR(st.st_mode) or st.st_uid != os.getuid():
        return None, f"{path} is not a directory of this user's"
    if st.st_mode & 0o022:  # someone else could have put a library there
        return None, f"{path} can be written by others (mode {stat.S_IMODE(st.st_mode):o})"
    if st.st_mode & 0o077:
        path.chmod(0o700)  # readable by others only: this user's own, made private
    return path, ""


def _private_file(path: Path) -> bool:
    """A regular file of this user's that no one else can write."""
    st = path.lstat()
    return stat.S_ISREG(st.st_mode) and st.st_uid == os.getuid() and not st.st_mode & 0o022


def build(directory: Path) -> Path | None:
    """The library, compiled into `directory` if it is not there yet (written to a temp name, then renamed: two
    processes may build it at once); None without a C compiler or when the compiler fails."""
    target = directory / f"mkl_vendor_{hashlib.sha256(SOURCE.encode()).hexdigest()[:12]}.so"
    if target.exists():
        return target if _private_file(target) else None
    compiler = shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")
    if compiler is None:
        return None
    with tempfile.TemporaryDirectory(dir=directory) as tmp:
        src, out = Path(tmp) / "vendor.c", Path(tmp) / "vendor.so"
        src.write_text(SOURCE)
        done = subprocess.run([compiler, "-shared", "-fPIC", "-O1", "-o", str(out), str(src)], capture_output=True)
        if done.returncode != 0 or not out.exists():
            return None
        os.replace(out, target)
    return target


def use_mkl_kernels() -> str:
    """On an x86-64 Linux AMD CPU, let MKL run its own kernels (see the module). Returns what it did: `loaded`,
    `not AMD`, `kept generic (LF_TORCHRL_MKL_AMD=generic)`, `no C compiler` or `not loaded (why)`. Once a
    process; the `lf-*` commands call it, importing the package does not."""
    if _state:
        return _state["status"]
    if platform.system() != "Linux" or platform.machine() != "x86_64" or cpu_vendor() != "AuthenticAMD":
        status = "not AMD"
    elif os.environ.get(ENV, "").lower() == "generic":
        status = f"kept generic ({ENV}=generic)"
    else:
        directory, why = private_dir()
        try:
            lib = None if directory is None else build(directory)
            if lib is None:
                status = f"not loaded ({why})" if directory is None else "no C compiler"
            else:
                ctypes.CDLL(str(lib), mode=ctypes.RTLD_GLOBAL)
                _state["library"] = lib
                status = "loaded"
        except OSError as e:  # a cache dir that cannot be written, a library that does not load
            status = f"not loaded ({e.__class__.__name__}: {e})"
    _state["status"] = status
    return status


def library() -> Path | None:
    """The library `use_mkl_kernels` loaded, or None: what a process of older code needs in LD_PRELOAD to run as
    this one (scripts/same_digits.py)."""
    return _state.get("library")


@functools.cache
def mkl_branch() -> int | None:
    """The code path MKL runs in this process (`mkl_serv_cpu_detect`: 0 its generic one; on the AVX-512 EPYC 7
    once its vendor check is answered), None where torch has no MKL. Reading it fixes the path: call it after
    `use_mkl_kernels`, as `provenance.matmul_kind` does."""
    import torch

    if not torch.backends.mkl.is_available():
        return None
    try:
        lib = ctypes.CDLL(str(Path(torch.__file__).parent / "lib" / "libtorch_cpu.so"))
        return int(lib.mkl_serv_cpu_detect())
    except (OSError, AttributeError):
        return None
