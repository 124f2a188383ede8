"""What every command does with a user's mistake: one line naming the key or file, exit status 2.

A bad key or value, a missing or corrupt file, no finished run, CUDA asked for where there is none:
`<tool>: error: <what and what is allowed>` on stderr and exit 2. Tracebacks are for bugs, or for
whoever sets `HYDRA_FULL_ERROR=1` (Hydra's own switch) or `LF_DEBUG=1`.
"""

from __future__ import annotations

import functools
import os
import sys
from collections.abc import Callable
from typing import Any

USER_ERRORS = (ValueError, FileNotFoundError, NotADirectoryError, MemoryError, ImportError)
FAILED_JOBS: list[str] = []  # user errors of this process's sweep jobs, which must not end the sweep


def _is_user_error(err: BaseException) -> bool:
    # checkpoint.CheckpointError too, without importing torch into commands that never load one (lf-report),
    # and Hydra's composition errors of a command that composes a config itself (lf-bench train bogus=1)
    ckpt, hydra_errors = sys.modules.get("lf_torchrl.training.checkpoint"), sys.modules.get("hydra.errors")
    learning = sys.modules.get("lf_torchrl.algorithms.base")  # a non-finite loss: said in one line, after a checkpoint
    return (
        isinstance(err, USER_ERRORS)
        or (ckpt is not None and isinstance(err, ckpt.CheckpointError))
        or (learning is not None and isinstance(err, learning.LearningError))
        or (hydra_errors is not None and isinstance(err, hydra_errors.CompactHydraException))
    )


def user_errors(tool: str) -> Callable:
    """Decorate a command's main: a user error becomes one line and exit status 2."""

    def wrap(fn: Callable) -> Callable:
        @functools.wraps(fn)
        def inner(*args: Any, **kwargs: Any) -> Any:
            try:
                return fn(*args, **kwargs)
            except Exception as err:
                debug = os.environ.get("HYDRA_FULL_ERROR") == "1" or os.environ.get("LF_DEBUG") == "1"
                if debug or not _is_user_error(err):
                    raise
                job = _sweep_job()
                if job is not None:  # one refused job of a sweep: said, counted, and the sweep goes on
                    print(f"{tool}: error: job {job}: {' '.join(str(err).split())}", file=sys.stderr)
                    FAILED_JOBS.append(job)
                    return None
                print(f"{tool}: error: {' '.join(str(err).split())}", file=sys.stderr)  # one line, always
                raise SystemExit(2) from None

        return inner

    return wrap


def _sweep_job() -> str | None:
    """The overrides of the running Hydra multirun job, or None outside one."""
    if "hydra" not in sys.modules:
        return None
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    if not HydraConfig.initialized() or HydraConfig.get().mode != RunMode.MULTIRUN:
        return None
    return " ".join(HydraConfig.get().overrides.task)


def exit_2_if_a_job_failed(main: Callable[[], None], tool: str = "lf-train") -> Callable[[], None]:
    """A console entry point for a Hydra app: Hydra's own composition errors (an unknown key or option,
    a value of the wrong type) in one line with exit 2, and exit 2 after a sweep in which a job was refused."""

    @functools.wraps(main)
    def cli() -> None:
        import hydra._internal.utils as hydra_utils

        # Hydra reports a composition error itself (several lines, exit 1) and has no hook before composing;
        # hydra.main calls its reporter by module name, so wrapping it is the one place to make it one line.
        report = hydra_utils.run_and_report
        hydra_utils.run_and_report = lambda func: report(lambda: _compact_hydra_errors(func, tool))
        try:
            main()
        finally:
            hydra_utils.run_and_report = report
        if FAILED_JOBS:
            print(f"{len(FAILED_JOBS)} job(s) refused: {'; '.join(FAILED_JOBS)}", file=sys.stderr)
            raise SystemExit(2)

    return cli


def _compact_hydra_errors(func: Callable[[], Any], tool: str) -> Any:
    from hydra.errors import CompactHydraException

    try:
        return func()
    except CompactHydraException as err:
        if os.environ.get("HYDRA_FULL_ERROR") == "1" or os.environ.get("LF_DEBUG") == "1":
            raise
        cause = (str(err.__cause__).splitlines() or [""])[0] if err.__cause__ is not None else ""
        what = " ".join(str(err).split("Config search path")[0].split())  # the options, not where they were sought
        print(f"{tool}: error: {what}{f' ({cause})' if cause else ''}", file=sys.stderr)
        raise SystemExit(2) from None


def set_threads(threads: int, tool: str) -> None:
    """A command's `threads=N`: torch's intra-op threads (0: torch's default, every core)."""
    import torch

    if threads < 0:
        raise ValueError(f"threads={threads} is not allowed: 0 (every core) or a positive count ({tool})")
    if threads:
        torch.set_num_threads(threads)


def require_device(device: str) -> None:
    """Refuse a CUDA device where torch sees none, before any work."""
    import torch

    if str(device).startswith("cuda") and not torch.cuda.is_available():
        raise ValueError(f"device={device}: CUDA is not available here (torch {torch.__version__}); use device=cpu")


def usage(schema: type, tool: str, free: tuple[str, ...] = ()) -> str:
    """`tool --help`: its keys as `schema` (a dataclass) declares them, each with its default and the comment
    beside it in the source (the keys' documentation lives there, once)."""
    import dataclasses
    import inspect
    import re

    comments = {}
    try:
        for line in inspect.getsource(schema).splitlines():
            found = re.match(r"\s+(\w+):[^#]*#\s*(.*)", line)
            if found:
                comments[found.group(1)] = found.group(2)
    except (OSError, TypeError):  # no source (a frozen install): the keys and defaults alone
        pass
    lines = [f"usage: {tool} key=value ...", "", (schema.__doc__ or "").strip(), ""]
    for f in dataclasses.fields(schema):
        default = "" if f.default in (dataclasses.MISSING, None) else f.default
        lines.append(f"  {f'{f.name}={default}':<24} {comments.get(f.name, '')}".rstrip())
    lines += [f"  {prefix}<key>=<value>  the game's keys (lf-train --help)" for prefix in free]
    return "\n".join(lines)


def parse_args(argv: list[str] | None, schema: type, tool: str, free: tuple[str, ...] = ()) -> tuple[Any, dict]:
    """A command's `key=value` arguments in lf-train's grammar (Hydra's override parser) and with its errors:
    `schema` (a dataclass) types and bounds the keys, so an unknown key or a value of the wrong type is refused
    as Hydra refuses it. Keys under a `free` prefix (`env.`) are returned apart, as given, for the command to
    check. Returns (the typed arguments, {free key: value string})."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    argv = sys.argv[1:] if argv is None else argv
    if any(a in ("--help", "-h", "help") for a in argv):
        print(usage(schema, tool, free))
        raise SystemExit(0)
    parser, typed, apart = OverridesParser.create(), OmegaConf.structured(schema), {}
    for arg in argv:
        try:
            override = parser.parse_override(arg)
        except HydraException as err:
            raise ValueError(f"Error parsing override '{arg}': {' '.join(str(err).split())}") from None
        key = override.key_or_group
        if override.is_delete() or override.is_add() or override.is_force_add() or override.is_sweep_override():
            raise ValueError(f"{arg}: {tool} takes plain key=value arguments")
        if key.startswith(free):
            apart[key] = arg.split("=", 1)[1]
            continue
        try:
            OmegaConf.update(typed, key, override.value(), merge=False)
        except OmegaConfBaseException as err:
            raise ValueError(f"Could not override '{key}' ({' '.join(str(err).splitlines()[0].split())})") from None
    return typed, apart
