"""glibc keeps the memory a round frees: a round's pattern of large allocations faults far fewer pages."""

import platform
import subprocess
import sys

import pytest

# A round's shape: eight 10 MB activations, half freed, two larger ones, all freed; minor faults a round.
ROUNDS = """
import resource, sys, torch
from lf_torchrl.runtime.allocator import keep_freed_memory
if sys.argv[1] == "keep":
    assert keep_freed_memory()
def round_():
    live = [torch.ones(40 * 1024 * 64) for _ in range(8)]
    del live[::2]
    live += [torch.ones(40 * 1024 * 92) for _ in range(2)]
round_()
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(40):
    round_()
print((resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before) / 40)
"""


def faults_per_round(mode: str) -> float:
    out = subprocess.run([sys.executable, "-c", ROUNDS, mode], capture_output=True, text=True, check=True, timeout=120)
    return float(out.stdout)


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="not glibc: malloc's settings are the platform's own")
def test_a_kept_heap_faults_far_fewer_pages_than_glibcs_defaults() -> None:
    default, kept = faults_per_round("default"), faults_per_round("keep")
    assert default > 2_000  # 10 MB blocks handed back to the kernel and faulted in again (7,800-11,400 measured)
    assert kept < default / 5  # 128-512 measured, against 7,800-8,400 (over 10 rounds, up to 2,048: a startup cost)
