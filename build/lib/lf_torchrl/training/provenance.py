"""What trained a run: the code (commit, dirty tree), the library versions, the precision, the seeds trained
together, the machine's matmul kind, and the **footing** that sums them up.

Two runs share a footing when the same config gives them the same digits: the numerics version of the
algorithm's training code (`Algorithm.numerics`, bumped exactly when a change moves its digits;
`tests/test_footing.py` holds the digits of each recorded footing and fails until a change that moves them
bumps it), the precision, and the kind of matmul the machine runs. bf16 digits differ between a CPU with native bf16
matmuls (AMX, AVX512-BF16) and one that emulates them, so that is part of the footing too.
"""

from __future__ import annotations

import platform
import subprocess
from pathlib import Path

import torch

from lf_torchrl.runtime import mkl

CODE_PATHS = ("lf_torchrl", "pyproject.toml")  # what "dirty" looks at: the code and its config groups, not runs
NATIVE_BF16_FLAGS = {"amx_bf16": "AMX", "avx512_bf16": "AVX512_BF16"}  # /proc/cpuinfo flag -> name


def cpu_flags() -> frozenset[str]:
    """The CPU's feature flags (Linux), empty where /proc/cpuinfo is not there."""
    return frozenset(mkl.cpuinfo("flags", "Features").split())


def cpu_model() -> str:
    return mkl.cpuinfo("model name") or platform.processor() or platform.machine()


def native_bf16() -> str | None:
    """The CPU's native bf16 matmul instructions (AMX, then AVX512_BF16), or None where bf16 is emulated."""
    found = [name for flag, name in NATIVE_BF16_FLAGS.items() if flag in cpu_flags()]
    return found[0] if found else None


def matmul_kind(device: str = "cpu") -> str:
    """What runs the matmuls: the CUDA device's name, or the CPU's vector ISA and its native bf16 (if any)."""
    dev = torch.device(device)
    if dev.type == "cuda":
        return torch.cuda.get_device_name(dev)
    isa = torch.backends.cpu.get_cpu_capability()  # the kernels torch picked: AVX512, AVX2, ...
    bf16 = native_bf16()
    kind = f"{isa}+{bf16}" if bf16 else f"{isa} (bf16 emulated)"
    branch = mkl.mkl_branch() if mkl.cpu_vendor() == "AuthenticAMD" else None
    return f"{kind} MKL path {branch}" if branch else kind  # MKL's own kernels on an AMD CPU, not its generic path


def footing(numerics: int, precision: str, device: str = "cpu", compiled: bool = False) -> str:
    """The footing of a run trained here: its algorithm's numerics version, precision (with `compiled` where its
    loss ran through torch.compile), matmul kind (`n1 bf16 AVX512+AMX`, `n3 fp32 compiled AVX512+AMX`)."""
    return f"n{numerics} {precision}{' compiled' if compiled else ''} {matmul_kind(device)}"


def git_state(root: Path | None = None) -> tuple[str | None, bool | None]:
    """(commit, dirty) of the checkout the package runs from; (None, None) outside a git checkout.
    Dirty: a tracked or new file under the code paths differs from the commit."""
    root = root or Path(__file__).resolve().parent.parent

    def git(*args: str) -> str:
        return subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, check=True).stdout

    try:
        commit = git("rev-parse", "HEAD").strip()
        status = git("status", "--porcelain", "--", *CODE_PATHS)
    except (OSError, subprocess.CalledProcessError):
        return None, None
    return commit, bool(status.strip())


def provenance(numerics: int, precision: str, seeds: list[int], device: str = "cpu", compiled: bool = False) -> dict:
    """The provenance block of a run's summary.json, recorded when it is trained."""
    import tensordict
    import torchrl

    commit, dirty = git_state()
    return {
        "footing": footing(numerics, precision, device, compiled),
        "numerics": numerics,
        "precision": precision,
        "compiled": compiled,
        "seeds_trained_together": list(seeds),
        "commit": commit,
        "dirty": dirty,
        "torch": torch.__version__,
        "torchrl": torchrl.__version__,
        "tensordict": tensordict.__version__,
        "device": str(torch.device(device)),
        "cpu": cpu_model(),
        "native_bf16": native_bf16(),
        "matmul": matmul_kind(device),
        "recorded": "at training",
    }
