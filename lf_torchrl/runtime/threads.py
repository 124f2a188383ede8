"""A run's thread count: fixed before its first update (`threads: auto` or a count) and recorded, or, opt-in,
followed as the run goes (`threads: follow`).

Where the thread count moves the update's digits (MKL's sums on an AMD CPU split by thread), a count switched
mid-run would make a run's numbers depend on the machine's load, so `auto` and a count fix it for the whole run,
and a resumed run continues with the count it recorded (`run_threads`). `auto` is the cores this process may run
on, whatever else runs: the same command gives the same digits beside a busy process (slower: two threads wait
on each other for a core there, so `lf-train` says to pass threads=1 when it sees the cores taken).

`threads: follow` trades that for speed on a busy host:

Measured on a 2-core Xeon (lf-train, 1,600 episodes): alone, 2 threads take 13.5 s of training loop and 1
thread 16.2 s; beside one busy single-thread process, 2 threads take 111 s (OpenMP threads wait on each
other for a core) and 1 thread 15.4 s; a passive OpenMP wait policy gives 17.1 s there but 16.3 s alone.
So `FreeCores` caps the count at the cores the other processes leave free. A busy neighbour outside this
machine does the same and no process shows it: on a 2-core AMD EPYC VM whose host took 25-50% of its cycles
(steal time), MADDPG's one-seed round ran 34 ms at one thread and 100 ms at two, while the second core looked
free whenever one thread ran. So below the cap `Threads` lets the loop's own batch times choose the count.
The thread count does not change the training's digits (tests/test_footing.py; checked at 1 and 2).
"""

from __future__ import annotations

import os
import statistics
from collections import deque
from collections.abc import Callable
from pathlib import Path

FOLLOW = ("follow", 0)  # 0: the name this setting had before `follow`


def run_threads(setting: object, recorded: int | None = None) -> int | None:
    """The thread count a run trains with: `setting` a count, `auto` (the count `recorded` by the run being
    resumed, or this process's cores), or `follow` (None: `Threads` chooses batch by batch)."""
    if setting in FOLLOW:
        return None
    if setting == "auto":
        return recorded if isinstance(recorded, int) and recorded > 0 else len(os.sched_getaffinity(0))
    if isinstance(setting, int) and not isinstance(setting, bool) and setting > 0:
        return setting
    raise ValueError(f"threads={setting!r} is not allowed: auto, follow, or a count >= 1")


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


class Threads:
    """The thread count for the next batch: the fastest measured here, at most `FreeCores`' count.

    Each batch reports its seconds (its update and the next collection, which ran at one count) and its kind (the
    updates it ran: a batch before learning starts costs far less than one after, and is compared only with its
    like). Every candidate count is tried once a kind; then the fastest (median of its last three batches) is
    kept, and every `interval` batches one batch runs at the count tried longest ago. A probe that loses doubles
    the interval (up to `longest`); one that wins (by `MARGIN`) is kept and the interval starts again at
    `shortest`, so a change of the host is followed within a few batches and a steady host costs a probe every
    `longest` batches (a paper run has 450).
    """

    MARGIN = 0.9  # a probe wins below this share of the best other count's time: a host's noise is not a change

    def __init__(self, free: FreeCores | None = None, shortest: int = 8, longest: int = 64) -> None:
        self.free = free or FreeCores()
        self.candidates = sorted({self.free.cores, *(2**i for i in range(self.free.cores.bit_length()))})  # 1, 2, 4..
        self.shortest, self.longest, self.interval = shortest, longest, shortest
        self.seconds: dict[tuple[int, int], deque] = {}  # (kind, count) -> its last batches' seconds
        self.when: dict[tuple[int, int], int] = {}  # (kind, count) -> the batch it last ran
        self.current, self.batch, self.since_probe, self.probing = self.free.cores, 0, 0, False

    def threads(self, spent: float | None = None, kind: int = 0) -> int:
        """The count for the next batch, given the seconds and kind of the batch just run at the current count
        (None: nothing comparable, e.g. the first, which started the collector)."""
        self.batch += 1
        if spent is not None:
            self.record(spent, kind)
        cap = self.free.threads()
        counts = [n for n in self.candidates if n <= cap] or [1]
        measured = {n: statistics.median(self.seconds[kind, n]) for n in counts if (kind, n) in self.seconds}
        untried = [n for n in counts if n not in measured]
        if untried:
            choice, self.since_probe = max(untried), 0
        elif self.since_probe >= self.interval and len(counts) > 1:
            best = min(measured, key=measured.get)
            choice = min((n for n in counts if n != best), key=lambda n: self.when.get((kind, n), 0))
            self.probing, self.since_probe = True, 0
        else:
            choice = min(measured, key=measured.get)
        self.since_probe += 1
        self.current = choice
        return choice

    def record(self, spent: float, kind: int) -> None:
        """The batch just run at the current count; a probe that beats every other count's median replaces its
        count's record (what it costs now, not what it cost before) and shortens the interval, one that loses
        doubles it."""
        key = (kind, self.current)
        if self.probing:
            rivals = [statistics.median(v) for (k, n), v in self.seconds.items() if k == kind and n != self.current]
            won = bool(rivals) and spent < self.MARGIN * min(rivals)
            if won:
                self.seconds.pop(key, None)
            self.interval = self.shortest if won else min(2 * self.interval, self.longest)
            self.probing = False
        self.seconds.setdefault(key, deque(maxlen=3)).append(spent)
        self.when[key] = self.batch
