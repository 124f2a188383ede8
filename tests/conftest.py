"""The suite runs from a fresh, empty home, as on a new user's machine."""

import os
import shutil
import tempfile
from pathlib import Path

import pytest

# What a developer's environment may hold that a new user's does not: logins, tokens, cluster addresses.
LEAKY_PREFIXES = ("WANDB_", "RAY_", "SLURM_", "SUBMITIT_")
SUITE_CORES = "LF_SUITE_CORES"  # the cores the suite was started on, before a worker took its share


def pytest_configure(config) -> None:
    """Point HOME and the XDG dirs at a new empty dir before any test runs, so nothing an earlier command
    left in a home (a Ray token, a wandb login, a cache, a config) can make a test pass here and fail for a
    user; subprocesses the tests start inherit it. (pip keeps the real home: on this project's machines
    ~/.config/pip names where the CPU build of torch lies.)"""
    home = Path(tempfile.mkdtemp(prefix="lf-home-"))
    config._lf_home = home
    os.environ["HOME"] = str(home)
    for var, sub in (("XDG_CACHE_HOME", ".cache"), ("XDG_CONFIG_HOME", ".config"), ("XDG_DATA_HOME", ".local/share")):
        os.environ[var] = str(home / sub)
    for var in [v for v in os.environ if v.startswith(LEAKY_PREFIXES)]:
        del os.environ[var]
    share_the_cores()
    # The commands' process tuning before torch loads (importing the package does none): on an AMD CPU MKL's own
    # kernels (lf_torchrl/runtime/mkl.py), so the tests train on the matmuls the commands they start do.
    from lf_torchrl.runtime import prepare_process

    prepare_process([], "pytest")


def share_the_cores() -> None:
    """Under xdist, each worker on its own share of the cores (its subprocesses inherit it): `threads: auto` and
    torch's default then use that share, where two workers that each wanted every core slowed each other far
    more than twice."""
    worker, count = os.environ.get("PYTEST_XDIST_WORKER"), int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    cores = sorted(os.sched_getaffinity(0))
    os.environ.setdefault(SUITE_CORES, ",".join(map(str, cores)))  # the controller's: every worker inherits it
    if worker is not None and 1 < count <= len(cores):
        os.sched_setaffinity(0, cores[int(worker.removeprefix("gw")) % count :: count])


def pytest_unconfigure(config) -> None:
    home = getattr(config, "_lf_home", None)
    if home is not None:
        shutil.rmtree(home, ignore_errors=True)


@pytest.fixture
def every_core():
    """The test on every core the suite was started on (an xdist worker has its share only), for what
    `threads: auto` does with more than one; yields their count, and gives the worker its share back after."""
    import torch

    own, threads = os.sched_getaffinity(0), torch.get_num_threads()
    cores = {int(c) for c in os.environ[SUITE_CORES].split(",")}
    os.sched_setaffinity(0, cores)
    yield len(cores)
    os.sched_setaffinity(0, own)
    torch.set_num_threads(threads)


@pytest.fixture(scope="module")
def trained_run(request, tmp_path_factory) -> Path:
    """A finished tiny run (tests/runs.py), one per test module; a module's TRAINED_OVERRIDES train another
    setting."""
    from lf_torchrl.training.loop import run
    from runs import tiny_cfg

    run_dir = tmp_path_factory.mktemp("run")
    run(tiny_cfg(*getattr(request.module, "TRAINED_OVERRIDES", ())), run_dir)
    return run_dir
