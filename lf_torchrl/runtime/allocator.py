"""Keep the memory a round frees in the process's heap (glibc's `mallopt`), instead of handing it back to the kernel.

An update allocates and frees the same activations every round (10 MB each at ten seeds). With glibc's
defaults, a freed block that large is unmapped or trimmed from the heap's top, so the next round's tensors
come back as fresh pages that the kernel faults in and zeroes: 9,142-10,714 minor page faults a 10-seed
MADDPG round here, 260-439 with the heap kept (`benchmarks/heap_faults.py`, 2-core Xeon). It is what
PyTorch's CPU tuning guides get by preloading jemalloc or tcmalloc, without a library to install. Where
tensors live moves no digit. The price: a process keeps its peak heap until it exits (a training's peak is
its steady state).
Elsewhere than glibc (macOS, musl) it does nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import platform

M_TRIM_THRESHOLD, M_TOP_PAD, M_MMAP_THRESHOLD = -1, -2, -3  # glibc's malloc.h
SETTINGS = {
    M_MMAP_THRESHOLD: 1 << 28,  # blocks up to 256 MiB come from the heap (a replay buffer's storage stays mmap'd)
    M_TRIM_THRESHOLD: 2**31 - 1,  # never give the heap's free top back
    M_TOP_PAD: 1 << 28,  # grow the heap 256 MiB at a time
}


def keep_freed_memory() -> bool:
    """Set glibc's malloc to keep freed blocks for reuse, for this process; whether it applied."""
    if platform.libc_ver()[0] != "glibc":
        return False
    libc = ctypes.CDLL(ctypes.util.find_library("c"))
    applied = [libc.mallopt(option, value) == 1 for option, value in SETTINGS.items()]  # each, even if one fails
    return all(applied)
