"""An output layer's matmuls at its own width against padded to `models.NARROW` columns (issue 25), one thread:
the forward (baddbmm), the weights' gradient (x^T dy) and the input's (dy w^T), at MADDPG's and MAPPO's shapes,
one seed and ten; a one-column layer also as a dot product (`models.dot_output`, MADDPG's critics in fp32).

    python benchmarks/narrow_matmul.py [--threads 1] [--repeats 200]

Prints one JSON line a shape: microseconds a call, plain and padded, and their ratio.
"""

from __future__ import annotations

from lf_torchrl.runtime import prepare_process

prepare_process([], "narrow_matmul")  # before torch, as the lf-* commands: on an AMD CPU, MKL's own kernels

# isort: split
import argparse
import json
import statistics
import time

import torch
import torch.nn.functional as F

from lf_torchrl.algorithms.networks import NARROW, dot_output
from lf_torchrl.bench.common import machine

# (what, slots, rows, hidden, out): a seed's 4 actors and 4 critics (MADDPG, batch 1,024), its 4 actors and 2
# value slots (MAPPO, minibatches of 2,500 frames)
SHAPES = [
    ("maddpg actor", 4, 1024, 64, 7),
    ("maddpg critic", 4, 1024, 64, 1),
    ("mappo actor", 4, 2500, 64, 9),
    ("mappo value", 2, 2500, 64, 1),
]


def timed(fn, repeats: int) -> float:
    """Median over 5 windows of `repeats` calls: microseconds a call."""
    for _ in range(10):
        fn()
    windows = []
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(repeats):
            fn()
        windows.append((time.perf_counter() - start) / repeats * 1e6)
    return statistics.median(windows)


def calls(x: torch.Tensor, w: torch.Tensor, b: torch.Tensor, dy: torch.Tensor, pad: int) -> dict:
    """The products timed: the forward, the weights' gradient and the input's, at the layer's width and padded; a
    one-column layer also as the critics' dot product (`models.dot_output`) and the elementwise passes of its
    backward."""
    wt = w.transpose(1, 2)
    out = {
        "forward": lambda: torch.baddbmm(b, x, w),
        "forward_padded": lambda: torch.baddbmm(F.pad(b, (0, pad)), x, F.pad(w, (0, pad))),
        "weight_grad": lambda: torch.bmm(x.transpose(1, 2), dy),
        "weight_grad_padded": lambda: torch.bmm(x.transpose(1, 2), F.pad(dy, (0, pad))),
        "input_grad": lambda: torch.bmm(dy, wt),
        "input_grad_padded": lambda: torch.bmm(F.pad(dy, (0, pad)), F.pad(w, (0, pad)).transpose(1, 2)),
    }
    if w.shape[-1] == 1:
        out |= {
            "forward_dot": lambda: dot_output(x, w, b),
            "weight_grad_dot": lambda: (dy * x).sum(1, keepdim=True),
            "input_grad_dot": lambda: dy * wt,
        }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=200)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    for what, slots, rows, hidden, out in SHAPES:
        for seeds in (1, 10):
            B, pad = slots * seeds, NARROW - out
            x, dy = torch.randn(B, rows, hidden), torch.randn(B, rows, out)
            w, b = torch.randn(B, hidden, out), torch.randn(B, 1, out)
            us = {name: timed(fn, args.repeats) for name, fn in calls(x, w, b, dy, pad).items()}
            line = {"what": what, "seeds": seeds, "shape": [B, rows, hidden, out], "padded_to": NARROW}
            line |= {k: round(v, 1) for k, v in us.items()}
            line["forward_speedup"] = round(us["forward"] / us["forward_padded"], 2)
            line["weight_grad_speedup"] = round(us["weight_grad"] / us["weight_grad_padded"], 2)
            line["input_grad_speedup"] = round(us["input_grad"] / us["input_grad_padded"], 2)
            if out == 1:  # the dot product against the padded product, all three passes
                parts = ("forward", "weight_grad", "input_grad")
                line["dot_speedup_vs_padded"] = round(
                    sum(us[f"{p}_padded"] for p in parts) / sum(us[f"{p}_dot"] for p in parts), 2
                )
            print(json.dumps(line), flush=True)
    print(json.dumps({"machine": machine() | {"torch_threads": args.threads}}))


if __name__ == "__main__":
    main()
