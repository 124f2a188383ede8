"""One writer a run dir: a lock held for the life of the process that trains it.

`<run dir>/.lock` is locked with `flock` (exclusive, not waiting) and names the process that holds it. The kernel
drops the lock when that process ends however it ends, so the lock of a killed run is stale by construction and
the next run takes it over; a live one refuses the second writer (a requeued job beside a manual rerun) in one
line naming the process, instead of two runs taking turns at one checkpoint.
"""

from __future__ import annotations

import fcntl
import os
import socket
import sys
from pathlib import Path

LOCK = ".lock"


class RunDirBusyError(ValueError):
    """Another live process is training this run dir."""


class RunLocks:
    """The locks of a population's run dirs, taken together (all or none) and held until `release`."""

    def __init__(self, run_dirs: list[Path]) -> None:
        self.files = []
        try:
            for run_dir in run_dirs:
                self.files.append(_take(run_dir / LOCK))
        except RunDirBusyError:
            self.release()
            raise

    def release(self) -> None:
        for f in self.files:
            f.close()  # closing drops the flock
        self.files = []


def _take(path: Path):
    path.parent.mkdir(parents=True, exist_ok=True)
    f = path.open("a+")
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        f.seek(0)
        holder = f.read().strip() or "another process"
        f.close()
        raise RunDirBusyError(
            f"{path.parent} is being trained by {holder}: one process writes a run dir; wait for it to finish or "
            "stop it (it checkpoints on SIGTERM), or choose another hydra.run.dir"
        ) from None
    f.seek(0)
    f.truncate()
    f.write(f"process {os.getpid()} on {socket.gethostname()} ({' '.join(sys.argv)[:200]})\n")
    f.flush()
    return f
