"""Where MAPPO's update spends its time: its matmuls, timed inside the real update, against the bmm rate that
`lf-bench train` divides by, timed right after each update (issue 24: the update at >= 50% of that rate).

    python benchmarks/update_matmuls.py [--seeds 1 10] [--precision fp32] [--windows 3] [--out FILE.jsonl]

Each window runs one whole update (GAE, 10 epochs x 4 minibatches) of `lf-bench train algo=mappo`'s case (200 games
x 50 steps a seed, one thread; lf_torchrl/bench/on_policy.py builds it) with every `bmm` / `baddbmm` timed as
it runs (a TorchDispatchMode: one clock read around each, ~650 an update), then `lf-bench`'s bmm timer at the
update's shapes. A line a window: the update's seconds, the matmuls' part of them, their GFLOP/s (the FLOPs they
did, output padding and GAE's value passes included), the bmm rate, and the share `lf-bench` reports (its counted
FLOPs over the update's time over the bmm rate). The dispatch mode adds a few microseconds to every op, so the
update runs a little slower here than in `lf-bench`; the matmuls' own times are what it is for."""

from __future__ import annotations

from lf_torchrl.runtime import prepare_process

prepare_process([], "update_matmuls")  # before torch, as the lf-* commands: on an AMD CPU, MKL's own kernels

# isort: split
import argparse
import json
import sys
import time

import torch
from torch.utils._python_dispatch import TorchDispatchMode

from lf_torchrl.algorithms.ppo import update_flops
from lf_torchrl.bench import on_policy
from lf_torchrl.bench.common import layout_of
from lf_torchrl.training.provenance import cpu_model, matmul_kind

MATMULS = (torch.ops.aten.bmm.default, torch.ops.aten.baddbmm.default)


class MatmulClock(TorchDispatchMode):
    """The seconds and FLOPs of every bmm / baddbmm run under it."""

    def __init__(self) -> None:
        super().__init__()
        self.seconds, self.flops, self.calls = 0.0, 0, 0

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        if func not in MATMULS:
            return func(*args, **(kwargs or {}))
        start = time.perf_counter()
        out = func(*args, **(kwargs or {}))
        self.seconds += time.perf_counter() - start
        x, y = [a for a in args if isinstance(a, torch.Tensor)][-2:]  # baddbmm's first tensor is its bias
        self.flops += 2 * x.shape[0] * x.shape[1] * x.shape[2] * y.shape[2]
        self.calls += 1
        return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 10])
    p.add_argument("--precision", default="fp32", choices=["fp32", "bf16"])
    p.add_argument("--windows", type=int, default=3)
    p.add_argument("--out", help="append the lines here (JSONL) as well")
    args = p.parse_args()
    torch.set_num_threads(1)
    for S in args.seeds:
        case = on_policy._on_policy_case(  # collects one batch and runs one update on it (the warm-up)
            [
                "algo=mappo",
                f"experiment.seeds={S}",
                f"algo.precision={args.precision}",
                "experiment.num_envs=200",
                "experiment.episodes=20000",
            ],
            argparse.Namespace(device="cpu", batches=1),
        )
        cfg, algorithm, batch = case["cfg"], case["algorithm"], case["batch"]
        counted = update_flops(layout_of(cfg), cfg.algo, case["frames"] // cfg.algo.minibatches) * S
        for w in range(args.windows):
            clock = MatmulClock()
            start = time.perf_counter()
            with clock:
                algorithm.update(batch)
            seconds = time.perf_counter() - start
            rate = case["limit"]()  # lf-bench's bmm timer at the update's shapes, right after it
            line = {
                "seeds": S,
                "precision": args.precision,
                "window": w,
                "update_s": round(seconds, 3),
                "matmul_s": round(clock.seconds, 3),
                "matmul_part": round(clock.seconds / seconds, 3),
                "matmuls": clock.calls,
                "matmul_gflop": round(clock.flops / 1e9, 1),
                "counted_gflop": round(counted / 1e9, 1),
                "matmul_gflop_per_s": round(clock.flops / clock.seconds / 1e9, 1),
                "bmm_gflop_per_s": round(rate, 1),
                "share_of_bmm_rate": round(counted / seconds / 1e9 / rate, 3),
                "cpu": cpu_model(),
                "matmul_kind": matmul_kind(),
                "threads": torch.get_num_threads(),
            }
            print(json.dumps(line), flush=True)
            if args.out:
                with open(args.out, "a") as f:
                    f.write(json.dumps(line) + "\n")
    print("done", file=sys.stderr)


if __name__ == "__main__":
    main()
