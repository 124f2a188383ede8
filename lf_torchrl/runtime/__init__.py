"""Process tuning, opt-in and applied by the command line only: importing the package or calling it from Python
changes nothing in the process.

`prepare_process` is the first thing each `lf-*` command does, before torch loads:
- `runtime.mkl_kernels` (default true): on an AMD CPU, MKL's own fp32 kernels instead of its generic path
  (`mkl.py`; it moves digits, and the footing names the path);
- `runtime.keep_freed_memory` (default true): glibc keeps the memory an update frees for the next one
  (`allocator.py`; moves no digit).
Both are read from the command line's `runtime.<key>=false` before any config is composed, since one must come
before torch loads. `runtime.huge_pages` (the replay rows on 2 MiB pages, `training/replay.py`) and `threads`
(fixed for a run, `threads.py`) are the run's own settings. What was applied is recorded in each run's provenance
(`applied()`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

_applied: dict[str, object] = {}


@dataclass
class RuntimeConfig:
    """How an `lf-*` command tunes its process (never applied by importing the package or from Python)."""

    mkl_kernels: bool = True  # AMD CPUs: MKL's own fp32 kernels (the footing names the path)
    keep_freed_memory: bool = True  # glibc keeps freed heap for the next update (moves no digit)
    huge_pages: bool = True  # replay rows on 2 MiB pages where the kernel offers them (moves no digit)


def _switch(argv: list[str], key: str) -> bool:
    """The value of `runtime.<key>=...` on the command line (the last one given), true where it is not given."""
    value = True
    for arg in argv:
        name, _, given = arg.lstrip("+~").partition("=")
        if name == f"runtime.{key}" and given:
            value = given.strip().lower() not in ("false", "0", "no", "off")
    return value


def prepare_process(argv: list[str], tool: str) -> dict[str, object]:
    """Apply the command line's process tuning (see the module); call before torch is imported. Returns what it
    did, also kept for `applied()`. A step that cannot run is said in one line, and the command goes on."""
    import sys

    from lf_torchrl.runtime import allocator, mkl

    if _switch(argv, "mkl_kernels"):
        status = mkl.use_mkl_kernels()
        _applied["mkl_kernels"] = status
        if status.startswith("not loaded"):
            print(f"[{tool}] MKL's own kernels not used: {status[len('not loaded (') : -1]}", file=sys.stderr)
        library = mkl.library()
        if library is not None:  # a launcher's worker processes (joblib, submitit) run the same kernels
            os.environ["LD_PRELOAD"] = " ".join(filter(None, [str(library), os.environ.get("LD_PRELOAD")]))
    else:
        _applied["mkl_kernels"] = "off (runtime.mkl_kernels=false)"
    _applied["keep_freed_memory"] = allocator.keep_freed_memory() if _switch(argv, "keep_freed_memory") else False
    return dict(_applied)


def apply(cfg: RuntimeConfig) -> dict[str, object]:
    """A composed config's process tuning in a process that `prepare_process` did not start (a launcher's worker):
    the heap setting; MKL's kernels come with the preloaded library, or not at all once torch is loaded."""
    from lf_torchrl.runtime import allocator

    if "mkl_kernels" not in _applied:
        preloaded = any(Path(p).name.startswith("mkl_vendor_") for p in os.environ.get("LD_PRELOAD", "").split())
        _applied["mkl_kernels"] = (
            "preloaded" if preloaded and cfg.mkl_kernels else "not loaded: torch was imported before this worker's step"
        )
    if "keep_freed_memory" not in _applied:
        _applied["keep_freed_memory"] = allocator.keep_freed_memory() if cfg.keep_freed_memory else False
    return dict(_applied)


def applied() -> dict[str, object]:
    """What `prepare_process` did in this process ({} where no command line prepared it: plain PyTorch)."""
    return dict(_applied)
