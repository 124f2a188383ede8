"""What every benchmark shares: progress lines, timed windows alternated between cases, the bmm rate (the
limit an update is measured against), and the machine the figures were measured on."""

from __future__ import annotations

import argparse
import contextlib
import os
import platform
import signal
import statistics
import sys
import time
from collections.abc import Callable

import torch

from lf_torchrl.algorithms.networks import JointLayout


def log(msg: str) -> None:
    print(f"[lf-bench] {msg}", file=sys.stderr, flush=True)


def rate(run: Callable[[int], None], steps: int, windows: int) -> float:
    """Median over `windows` timed windows of `steps` calls: calls per second."""
    rates = []
    for _ in range(windows):
        start = time.perf_counter()
        run(steps)
        rates.append(steps / (time.perf_counter() - start))
    return statistics.median(rates)


def build_cases(make: Callable, doing: str, args: argparse.Namespace) -> tuple[dict, dict]:
    """The three cases (one seed in fp32, S seeds in fp32 and in bf16: name -> (seeds, precision)), each built
    by `make` from the overrides it implies."""
    S = args.seeds
    cases = {"1_fp32": (1, "fp32"), f"{S}_fp32": (S, "fp32"), f"{S}_bf16": (S, "bf16")}
    built = {}
    for name, (seeds, precision) in cases.items():
        log(f"{name}: {doing}")
        built[name] = make([f"experiment.seeds={seeds}", f"algo.precision={precision}", *args.overrides], args)
    return cases, built


def layout_of(cfg) -> JointLayout:
    """The joint layout (agents, observation and action sizes) of the game a config describes."""
    from lf_torchrl.config import make_env

    return JointLayout.of(make_env(cfg, num_envs=1))


def alternating(built: dict, timer: str, windows: int, scale: float, unit: str) -> dict[str, list[float]]:
    """Each case's `timer` closure timed in alternating windows, so a drift of the host's speed hits all alike."""
    times = {name: [] for name in built}
    for w in range(windows):
        for name, case in built.items():
            times[name].append(case[timer]())
        log(f"window {w + 1}/{windows}: " + ", ".join(f"{n} {v[-1] * scale:.2f} {unit}" for n, v in times.items()))
    return times


class BusyCore:
    """One competing process that keeps a core busy (a Python spin loop), held stopped (SIGSTOP) except while
    `busy()` is entered, so that windows alone and beside it can alternate in one run."""

    def __enter__(self) -> BusyCore:
        import subprocess

        self.proc = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        os.kill(self.proc.pid, signal.SIGSTOP)
        return self

    def __exit__(self, *exc: object) -> None:
        self.proc.kill()
        self.proc.wait()

    @contextlib.contextmanager
    def busy(self):
        os.kill(self.proc.pid, signal.SIGCONT)
        try:
            time.sleep(0.1)  # running before the window starts
            yield
        finally:
            os.kill(self.proc.pid, signal.SIGSTOP)


def beside_busy(built: dict, timer: str, windows: int, threads: int) -> dict:
    """Each case's `timer` closure (seconds of one window) alone and beside one busy process, windows
    alternated: per case the median seconds of each, their ratio and the threads of every window."""
    times = alone_and_beside_busy(built, timer, windows, threads)
    out: dict = {
        "threads": "the free cores, read before each window (the cap of lf-train threads=follow)"
        if threads == 0
        else threads
    }
    for name, t in times.items():
        alone, beside = statistics.median(t["alone"]), statistics.median(t["beside"])
        out[name] = {
            "s_alone": alone,
            "s_beside_busy": beside,
            "beside_over_alone": round(beside / alone, 2),
            "threads_alone": t["threads_alone"],
            "threads_beside": t["threads_beside"],
        }
    return out


def alone_and_beside_busy(built: dict, timer: str, windows: int, threads: int) -> dict[str, dict[str, list]]:
    """Each case's `timer` closure alone and beside one busy process, windows alternated; `threads` 0 picks
    the thread count as `lf-train threads=follow` does (the cores other processes leave free, read before each
    window), else that fixed count. Per case: seconds and threads of each window, alone and beside."""
    from lf_torchrl.runtime.threads import FreeCores

    cores = FreeCores() if threads == 0 else None
    out = {name: {"alone": [], "beside": [], "threads_alone": [], "threads_beside": []} for name in built}

    def window(name: str, where: str) -> None:
        n = threads
        if cores is not None:  # a fresh look: the last 0.2 s of what the other processes use
            cores.threads()
            time.sleep(0.2)
            n = cores.threads()
        torch.set_num_threads(n)
        out[name][where].append(built[name][timer]())
        out[name][f"threads_{where}"].append(n)

    with BusyCore() as other:
        for w in range(windows):
            for name in built:
                window(name, "alone")
                with other.busy():
                    window(name, "beside")
            log(
                f"beside a busy process, window {w + 1}/{windows}: "
                + ", ".join(f"{n} {v['alone'][-1] * 1e3:.1f} / {v['beside'][-1] * 1e3:.1f} ms" for n, v in out.items())
            )
    return out


def sync(device: str) -> None:
    if device.startswith("cuda"):
        torch.cuda.synchronize()


def bmm_rate(shapes: list[tuple[int, ...]], dtype: torch.dtype, device: str, reps: int = 20) -> float:
    """GFLOP/s of plain `torch.bmm` over `shapes` and their backward transposes: the limit a round can reach."""
    return bmm_timer(shapes, dtype, device, reps)()


def bmm_timer(shapes: list[tuple[int, ...]], dtype: torch.dtype, device: str, reps: int = 20) -> Callable[[], float]:
    """A closure timing plain `torch.bmm` over `shapes` and their backward transposes (median of 5 windows
    of `reps` passes): GFLOP/s of those products' own FLOPs, to be called beside what it is the limit of.
    A product narrower than `models.NARROW` columns is timed the faster way, as it is or padded to them (as
    the networks run their output layers): the limit is what bmm can do, not its slow case."""
    calls = []
    for b, m, k, n in shapes:
        for x, y in (((b, m, k), (b, k, n)), ((b, m, n), (b, n, k)), ((b, k, m), (b, m, n))):  # fwd, dX, dW
            calls.append(
                fastest(torch.randn(x, device=device, dtype=dtype), torch.randn(y, device=device, dtype=dtype))
            )
    flops = sum(2 * x.shape[0] * x.shape[1] * x.shape[2] * width for x, y, width in calls)

    def run(n: int) -> None:
        for _ in range(n):
            for x, y, _width in calls:
                torch.bmm(x, y)
        if device.startswith("cuda"):
            torch.cuda.synchronize()

    run(3)
    return lambda: flops * rate(run, reps, 5) / 1e9


def fastest(x: torch.Tensor, y: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, int]:
    """(x, y, y's own width): y as it is, or zero-padded to `models.NARROW` columns where that bmm is faster."""
    from lf_torchrl.algorithms.networks import NARROW

    width = y.shape[2]
    if width >= NARROW:
        return x, y, width
    padded = torch.nn.functional.pad(y, (0, NARROW - width))

    def calls_per_s(z: torch.Tensor) -> float:
        def run(n: int) -> None:
            for _ in range(n):
                torch.bmm(x, z)
            sync(str(x.device))

        run(1)
        return rate(run, 5, 1)

    return (x, padded, width) if calls_per_s(padded) > calls_per_s(y) else (x, y, width)


def machine() -> dict:
    """What the figures were measured on: a speed is only this machine's scale (bf16 above all)."""
    from lf_torchrl.runtime import mkl
    from lf_torchrl.training.provenance import cpu_model, matmul_kind, native_bf16

    return {
        "cpu_count": os.cpu_count(),
        "torch_threads": torch.get_num_threads(),
        "torch": torch.__version__,
        "python": platform.python_version(),
        "processor": platform.processor() or platform.machine(),
        "cpu_model": cpu_model(),
        "native_bf16": native_bf16(),  # AMX or AVX512_BF16; None: bf16 matmuls are emulated here
        "matmul": matmul_kind(),
        "mkl": {"kernels": mkl.use_mkl_kernels(), "branch": mkl.mkl_branch()},  # branch 0: MKL's generic code
        "cuda": torch.cuda.get_device_name() if torch.cuda.is_available() else None,
    }
