"""Draws from ten seeds' replay buffers: TorchRL's `TensorDictReplayBuffer` (one tensor a key), packed rows drawn
by `buffer.sample` a seed and stacked (as `replay.sample_updates` drew them before issue 25's gather), and
`sample_updates` (one `index_select` a seed into one block); the same transitions, windows alternated in one
process.

    python benchmarks/replay_draws.py --stored 100000 --updates 10     # the figures in benchmarks/journal.md
    python benchmarks/replay_draws.py --stored 1000000 --updates 10
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import torch
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from lf_torchrl.config import make_env
from lf_torchrl.training.build import transitions
from lf_torchrl.training.replay import make_buffers, sample_updates
from runs import tiny_cfg


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--stored", type=int, default=100_000, help="transitions in each buffer (of 1 M)")
    parser.add_argument("--updates", type=int, default=10, help="batches of 1,024 a draw, as the loop draws them")
    parser.add_argument("--windows", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(1)
    env = make_env(tiny_cfg(), num_envs=1000)
    layout = transitions(env)
    flat = env.rollout(50, break_when_any_done=False).select(*layout.keys).reshape(-1)  # 50,000 transitions
    per_key = [
        TensorDictReplayBuffer(storage=LazyTensorStorage(1_000_000), generator=torch.Generator().manual_seed(s))
        for s in range(args.seeds)
    ]
    packed = make_buffers(1_000_000, torch.device("cpu"), [torch.Generator().manual_seed(s) for s in range(args.seeds)])
    for _ in range(args.stored // len(flat)):
        for b in per_key:
            b.extend(flat)
        for b in packed:
            b.extend(layout.pack(flat))
    n = args.updates * 1024
    draws = {
        "per_key": lambda: torch.stack([b.sample(n).reshape(args.updates, 1024) for b in per_key], 1),
        "packed_stacked": lambda: layout.unpack(
            torch.stack([b.sample(n).unflatten(0, (args.updates, 1024)) for b in packed], 1)
        ),
        "packed": lambda: sample_updates(packed, layout, args.updates, 1024),
    }
    times = {name: [] for name in draws}
    for _ in range(args.windows):
        for name, draw in draws.items():
            draw()
            start = time.perf_counter()
            for _ in range(4):
                draw()
            times[name].append((time.perf_counter() - start) / 4 * 1e3)
    old, stacked, new = (statistics.median(times[k]) for k in ("per_key", "packed_stacked", "packed"))
    print(
        f"{args.seeds} seeds, {len(per_key[0]):,} stored, draws of {args.updates} x 1,024: per-key {old:.1f} ms, "
        f"packed and stacked {stacked:.1f} ms, packed into one block {new:.1f} ms ({old / new:.2f}x per-key, "
        f"{stacked / new:.2f}x stacked)"
    )


if __name__ == "__main__":
    main()
