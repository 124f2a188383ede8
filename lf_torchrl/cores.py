"""Threads from the cores other processes leave free (`threads: 0`), re-read as a run goes.

Measured on a 2-core Xeon (lf-train, 1,600 episodes): alone, 2 threads take 13.5 s of training loop and 1
thread 16.2 s; beside one busy single-thread process, 2 threads take 111 s (OpenMP threads wait on each
other for a core) and 1 thread 15.4 s; a passive OpenMP wait policy gives 17.1 s there but 16.3 s alone.
So `threads: 0` uses every core while the others are idle and steps down when another process takes one.
The thread count does not change the training's digits (tests/test_footing.py; checked at 1 and 2).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path


def _proc_times() -> tuple[int, int, int]:
    """(busy ticks of all CPUs, total ticks of all CPUs, this process's ticks) from /proc."""
    fields = [int(x) for x in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0)  # idle + iowait
    total = sum(fields[:8])  # user nice system idle iowait irq softirq steal (guest is inside user)
    own = Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()
    return total - idle, total, int(own[11]) + int(own[12])  # utime + stime


class FreeCores:
    """How many threads to run: the cores not busy with other processes since the last call (at least 1)."""

    def __init__(self, cores: int | None = None, read: Callable[[], tuple[int, int, int]] = _proc_times) -> None:
        self.cores = cores or len(os.sched_getaffinity(0))  # the cores this process may run on
        self.machine = cores or os.cpu_count() or self.cores  # /proc/stat counts every core's ticks
        self._read = read
        try:
            self._last = read()
        except (OSError, ValueError, IndexError):  # no /proc (not Linux): every core
            self._last = None

    def threads(self) -> int:
        if self._last is None:
            return self.cores
        now = self._read()
        busy, total, own = (b - a for a, b in zip(self._last, now, strict=True))
        self._last = now
        if total <= 0:
            return self.cores
        others = max(busy - own, 0) * self.machine / total  # cores' worth of other processes' work
        return max(1, min(self.cores, self.cores - round(others)))
