"""The replay buffers: one TorchRL `ReplayBuffer` a seed over a `LazyTensorStorage`, each transition kept as
one row of float32 (`Transitions`), so that sampling reads one contiguous row a transition.

Why packed: a TensorDict storage keeps each key in a tensor of its own, and a draw of 1,024 transitions
out of a million is then one random memory access per key and transition (ten keys here, and the index key
`TensorDictReplayBuffer` adds). Ten seeds' draws of 10 x 1,024 each: 75.5 ms per-key against 46.0 ms packed
with a million stored, 55.4 against 44.9 ms with 100,000 (`benchmarks/replay_draws.py`; 2-core Xeon, one
thread). Gathered into one block for all seeds (`sample_updates`) instead of sampled a seed and stacked:
118.4 against 165.4 ms with 100,000 stored (1.40x; per-key 178.2 ms; the same script, beside a benchmark
on the other core). The indices are TorchRL's `RandomSampler`'s (one `randint` from the seed's own
generator), so a batch holds the same transitions, bit for bit, as a `TensorDictReplayBuffer` would give.
The rows sit on 2 MiB pages (`HugePageStorage`): ten seeds' draws from full buffers of a million, 48.8 and 53.7
ms against 63.3 and 70.8 ms on 4 KiB pages (1.31x; `benchmarks/huge_pages.py`, a process each, alternated).
"""

from __future__ import annotations

import ctypes
import math
import sys

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import LazyTensorStorage, ReplayBuffer

EXACT = (torch.float32, torch.bool)  # dtypes a float32 row holds exactly


class Transitions:
    """The layout of a transition as one float32 row: each key's columns, shape and dtype, from an example."""

    def __init__(self, example: TensorDictBase) -> None:
        """`example`: one or more transitions ([N] batch) with exactly the keys to keep."""
        self.keys = list(example.keys(True, True))
        self.shapes, self.dtypes = [], []
        for key in self.keys:
            value = example.get(key)
            if value.dtype not in EXACT:
                raise ValueError(f"replay: {key} is {value.dtype}; a float32 row holds {EXACT} exactly")
            self.shapes.append(value.shape[example.batch_dims :])
            self.dtypes.append(value.dtype)
        self.widths = [math.prod(s) for s in self.shapes]
        self.width = sum(self.widths)

    @property
    def bytes(self) -> int:
        """Bytes a stored transition takes."""
        return 4 * self.width

    def pack(self, td: TensorDictBase) -> torch.Tensor:
        """Transitions [N] -> rows [N, width]."""
        return torch.cat([td.get(k).reshape(td.shape[0], -1).to(torch.float32) for k in self.keys], -1)

    def unpack(self, rows: torch.Tensor) -> TensorDict:
        """Rows [..., width] -> transitions [...] (float32 keys as views of the rows)."""
        batch = rows.shape[:-1]
        out = TensorDict(batch_size=batch, device=rows.device)
        for key, part, shape, dtype in zip(
            self.keys, rows.split(self.widths, -1), self.shapes, self.dtypes, strict=True
        ):
            out.set(key, part.reshape(*batch, *shape).to(dtype))
        return out


class HugePageStorage(LazyTensorStorage):
    """TorchRL's `LazyTensorStorage`, its rows on 2 MiB pages where the kernel lends them (Linux's transparent
    huge pages, asked for with `madvise`; this machine's kernel gives them only when asked). A draw reads rows
    at random from hundreds of MB a seed, and with 4 KiB pages nearly every row costs a TLB miss. Where the
    rows live moves no digit."""

    def _init(self, data: torch.Tensor) -> None:
        super()._init(data)  # allocates the rows (`torch.empty`: no page touched yet)
        if self._storage.device.type == "cpu":
            advise_huge_pages(self._storage)

    def load_state_dict(self, state_dict: dict) -> None:
        """A checkpoint's rows, copied into rows allocated and advised here (TorchRL would clone them)."""
        rows = state_dict["_storage"]
        if self._storage is None and isinstance(rows, torch.Tensor) and rows.device.type == "cpu":
            self._storage = torch.empty_like(rows)
            advise_huge_pages(self._storage)
        super().load_state_dict(state_dict)


def advise_huge_pages(t: torch.Tensor) -> bool:
    """`madvise(MADV_HUGEPAGE)` over the whole 2 MiB pages of `t`'s memory; False where that is not on offer."""
    if not sys.platform.startswith("linux"):
        return False
    huge = 1 << 21
    start = (t.data_ptr() + huge - 1) & ~(huge - 1)
    end = (t.data_ptr() + t.numel() * t.element_size()) & ~(huge - 1)
    if end <= start:
        return False
    libc = ctypes.CDLL(None, use_errno=True)
    return libc.madvise(ctypes.c_void_p(start), ctypes.c_size_t(end - start), 14) == 0  # 14: MADV_HUGEPAGE


def make_buffers(
    size: int, device: torch.device, generators: list[torch.Generator], huge_pages: bool = False
) -> list[ReplayBuffer]:
    """One buffer of `size` packed transitions a seed, drawing from that seed's generator; its rows on 2 MiB pages
    with `huge_pages` (`runtime.huge_pages`; where it lands moves no digit)."""
    storage = HugePageStorage if huge_pages else LazyTensorStorage
    return [ReplayBuffer(storage=storage(size, device=device), generator=g) for g in generators]


def extend(buffers: list[ReplayBuffer], transitions: Transitions, batch: TensorDictBase) -> None:
    """A collected batch ([S * games, steps], seed-major) into each seed's buffer."""
    per_seed = batch.select(*transitions.keys).reshape(len(buffers), -1)  # row m is seed m's games
    for buffer, block in zip(buffers, per_seed.unbind(0), strict=True):
        buffer.extend(transitions.pack(block))


class DrawBlock:
    """The block a batch's draws are gathered into, kept from one batch to the next (`sample_updates(...,
    block=)`): 418 MB at ten seeds of the paper config, which malloc, asked for it anew each batch, does not
    reliably hand back from the freed one, so its pages were faulted in again. A call's draws are views of it:
    valid until the next call."""

    def __init__(self) -> None:
        self.rows: torch.Tensor | None = None

    def take(self, seeds: int, n: int, width: int, device: torch.device) -> torch.Tensor:
        """Rows [seeds, n, width] of the kept block, grown when `n` is more than it holds."""
        rows = self.rows
        if rows is None or rows.shape[0] != seeds or rows.shape[1] < n or rows.shape[2] != width:
            self.rows = rows = None  # the old block freed before its successor is allocated
            self.rows = rows = torch.empty(seeds, n, width, dtype=torch.float32, device=device)
        return rows[:, :n]


def sample_updates(
    buffers: list[ReplayBuffer], transitions: Transitions, updates: int, batch_size: int, block: DrawBlock | None = None
) -> TensorDictBase:
    """`updates` batches for every seed, each seed's from its own buffer: [updates, seeds, batch_size].

    Each buffer's sampler draws its indices (TorchRL's `RandomSampler`, from the seed's generator), and its rows
    are gathered straight into one block for all seeds: a draw is one `index_select` a seed and no stacking
    (`buffer.sample` reads into a new tensor a seed, which a stack then copies again: 1.40x slower here). What
    `buffer.sample` adds around its sampler is not needed here: `make_buffers`' buffers have no transform,
    no prefetch and one thread drawing. With `block`, the rows go into that kept block (see `DrawBlock`).
    """
    n = updates * batch_size
    device = buffers[0].storage.device
    if block is None:
        rows_of = torch.empty(len(buffers), n, transitions.width, dtype=torch.float32, device=device)
    else:
        rows_of = block.take(len(buffers), n, transitions.width, device)
    for rows, buffer in zip(rows_of, buffers, strict=True):
        index, _ = buffer.sampler.sample(buffer.storage, n)
        torch.index_select(buffer.storage._storage, 0, index, out=rows)  # the storage's [size, width] rows
    return transitions.unpack(rows_of.unflatten(1, (updates, batch_size)).transpose(0, 1))


def packed_state(state: dict, transitions: Transitions) -> dict:
    """A buffer's state dict with its storage as packed rows: a checkpoint written before the rows were packed
    (a `TensorDictReplayBuffer`, one tensor a key, "." joining nested keys) is packed on load."""
    storage = state["_storage"]["_storage"]
    if isinstance(storage, torch.Tensor):
        return state
    size = next(iter(storage.values())).shape[0]
    td = TensorDict(dict(storage), batch_size=[size]).unflatten_keys(".")
    return {**state, "_storage": {**state["_storage"], "_storage": transitions.pack(td)}}
