"""The replay buffers keep each transition as one float32 row (lf_torchrl/training/replay.py): a draw holds the same
transitions, bit for bit, as TorchRL's TensorDictReplayBuffer of the same generator, and a checkpoint written
with the per-key layout loads packed; the rows are advised onto huge pages."""

import subprocess
import sys
from pathlib import Path

import pytest
import torch
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from lf_torchrl.algorithms import OffPolicy
from lf_torchrl.config import make_env
from lf_torchrl.training import replay
from lf_torchrl.training.build import transitions
from lf_torchrl.training.replay import DrawBlock, extend, make_buffers, packed_state, sample_updates
from runs import tiny_cfg


def _transitions(games: int = 6, steps: int = 20):
    env = make_env(tiny_cfg(), num_envs=games)
    return env, env.rollout(steps, break_when_any_done=False)  # [games, steps], random actions


def test_a_draw_is_the_same_transitions_as_torchrls_tensordict_buffer() -> None:
    env, batch = _transitions()
    layout = transitions(env)
    assert set(layout.keys) == set(OffPolicy.stored_keys(env)) and layout.bytes == 4 * layout.width
    flat = batch.select(*layout.keys).reshape(-1)
    reference = TensorDictReplayBuffer(storage=LazyTensorStorage(500), generator=torch.Generator().manual_seed(7))
    reference.extend(flat)
    (packed,) = make_buffers(500, torch.device("cpu"), [torch.Generator().manual_seed(7)])
    extend([packed], layout, batch)
    got = sample_updates([packed], layout, 3, 16)  # [updates, seeds, batch]
    want = reference.sample(3 * 16).reshape(3, 16)
    assert got.shape == torch.Size([3, 1, 16])
    for key in layout.keys:
        assert got.get(key).dtype == want.get(key).dtype and torch.equal(got.get(key)[:, 0], want.get(key)), key


def test_two_seeds_draw_each_from_its_own_buffer() -> None:
    env, batch = _transitions(games=4)
    layout = transitions(env)
    buffers = make_buffers(200, torch.device("cpu"), [torch.Generator().manual_seed(s) for s in (1, 2)])
    extend(buffers, layout, batch)  # games 0-1 are seed 0's, games 2-3 seed 1's
    drawn = sample_updates(buffers, layout, 2, 8)
    for m in range(2):
        own = batch[2 * m : 2 * m + 2].reshape(-1).get(("followers", "observation"))
        for row in drawn[:, m].reshape(-1).get(("followers", "observation")):
            assert (own == row).flatten(1).all(1).any()


def test_a_checkpoint_of_the_per_key_layout_loads_packed() -> None:
    env, batch = _transitions()
    layout = transitions(env)
    old = TensorDictReplayBuffer(storage=LazyTensorStorage(300), generator=torch.Generator().manual_seed(3))
    old.extend(batch.select(*layout.keys).reshape(-1))
    state = {k: v for k, v in old.state_dict().items() if k != "_rng"}
    (new,) = make_buffers(300, torch.device("cpu"), [torch.Generator().manual_seed(3)])
    new.load_state_dict(packed_state(state, layout))
    assert len(new) == len(old) == 120
    rows = layout.unpack(new.storage[torch.arange(120)])
    for key in layout.keys:
        assert torch.equal(rows.get(key), old.storage[torch.arange(120)].get(key)), key


def _vm_flags(t: torch.Tensor) -> set[str]:
    """The kernel's flags of the mapping that holds `t`'s last whole 2 MiB page (/proc/self/smaps)."""
    huge = 1 << 21
    addr = ((t.data_ptr() + t.numel() * t.element_size()) & ~(huge - 1)) - huge
    inside = False
    for line in Path("/proc/self/smaps").read_text().splitlines():
        head = line.split()[0]
        if "-" in head and not head.endswith(":"):
            lo, hi = (int(x, 16) for x in head.split("-"))
            inside = lo <= addr < hi
        elif inside and head == "VmFlags:":
            return set(line.split()[1:])
    raise AssertionError(f"no mapping holds {addr:#x}")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc/self/smaps and madvise are Linux's")
def test_the_rows_are_advised_onto_huge_pages_also_after_a_checkpoint(monkeypatch: pytest.MonkeyPatch) -> None:
    env, batch = _transitions()
    layout = transitions(env)
    thp = Path("/sys/kernel/mm/transparent_hugepage/enabled").exists()  # the kernel has huge pages to lend
    # runtime.huge_pages (on in the commands' config): 16 MB of rows
    (buffer,) = make_buffers(20_000, torch.device("cpu"), [torch.Generator().manual_seed(3)], huge_pages=True)
    extend([buffer], layout, batch)
    rows = buffer.storage._storage
    assert ("hg" in _vm_flags(rows)) == thp  # hg: MADV_HUGEPAGE on this mapping
    # a library's default advises nothing (its flags are not checked: in a process that has trained, the heap may
    # hand it memory an earlier buffer had advised and freed)
    advised = []
    monkeypatch.setattr(replay, "advise_huge_pages", lambda t: advised.append(t) or True)
    (plain,) = make_buffers(20_000, torch.device("cpu"), [torch.Generator().manual_seed(3)])
    extend([plain], layout, batch)
    assert type(plain.storage) is LazyTensorStorage and advised == []
    monkeypatch.undo()
    (loaded,) = make_buffers(20_000, torch.device("cpu"), [torch.Generator().manual_seed(3)], huge_pages=True)
    loaded.load_state_dict(buffer.state_dict())
    n = len(buffer)  # the rows past it were never written (torch.empty): any bits, NaN among them
    assert len(loaded) == n and torch.equal(loaded.storage._storage[:n], rows[:n])
    assert ("hg" in _vm_flags(loaded.storage._storage)) == thp
    a, b = sample_updates([buffer], layout, 2, 8), sample_updates([loaded], layout, 2, 8)  # generators both fresh
    assert all(torch.equal(a.get(k), b.get(k)) for k in layout.keys)


def test_draws_into_a_kept_block_are_the_same_and_reuse_its_memory() -> None:
    env, batch = _transitions()
    layout = transitions(env)

    def buffers():
        return make_buffers(500, torch.device("cpu"), [torch.Generator().manual_seed(s) for s in (4, 5)])

    fresh, kept = buffers(), buffers()
    for each in (fresh, kept):
        extend(each, layout, batch)  # games 0-2 are seed 0's, games 3-5 seed 1's
    block, where = DrawBlock(), []
    for updates in (3, 2, 3, 5):  # fewer rows than it holds use its start; more grow it
        want = sample_updates(fresh, layout, updates, 16)
        got = sample_updates(kept, layout, updates, 16, block)
        assert got.shape == want.shape == torch.Size([updates, 2, 16])
        assert all(torch.equal(got.get(k), want.get(k)) for k in layout.keys)
        assert got.get(layout.keys[0]).untyped_storage().data_ptr() == block.rows.data_ptr()  # views of the block
        where.append(block.rows.data_ptr())
    assert where[0] == where[1] == where[2]  # the same block while it is large enough


FAULTS = """
import resource
import torch
from tensordict import TensorDict
from lf_torchrl.runtime.allocator import keep_freed_memory
from lf_torchrl.training.replay import DrawBlock, Transitions, make_buffers, sample_updates

keep_freed_memory()  # as `build` sets it for a run: smaller tensors (the indices) reuse the heap
layout = Transitions(TensorDict({"observation": torch.zeros(1, 200), "reward": torch.zeros(1, 4)}, [1]))
(buffer,) = make_buffers(1000, torch.device("cpu"), [torch.Generator().manual_seed(0)])
buffer.extend(torch.randn(1000, layout.width))

def faults(block):
    sample_updates([buffer], layout, 400, 1024, block)  # 400 updates of 1,024 rows of 816 bytes
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(3):
        sample_updates([buffer], layout, 400, 1024, block)
    return (resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before) / 3

print(faults(None), faults(DrawBlock()))
"""


def test_a_kept_block_faults_no_pages_where_a_fresh_one_faults_them_all() -> None:
    """A batch's draws as one 334 MB block (418 MB at ten seeds of the paper config): allocated anew each batch,
    it is mmap'd fresh and every page faults in again; the kept block is written in place. Counted in a fresh
    interpreter: page faults depend on the heap's history, which a test worker's earlier tests change."""
    done = subprocess.run([sys.executable, "-c", FAULTS], capture_output=True, text=True, check=True)
    fresh, kept = map(float, done.stdout.splitlines()[-1].split())  # after TorchRL's log lines
    assert fresh > 60_000  # its 81,600 pages (81,601-82,081 measured)
    assert kept < 1_000
