"""The replay buffers keep each transition as one float32 row (lf_torchrl/replay.py): a draw holds the same
transitions, bit for bit, as TorchRL's TensorDictReplayBuffer of the same generator, and a checkpoint written
with the per-key layout loads packed."""

import torch
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from lf_torchrl.config import make_env
from lf_torchrl.learner import stored_keys, transitions
from lf_torchrl.replay import extend, make_buffers, packed_state, sample_updates
from runs import tiny_cfg


def _transitions(games: int = 6, steps: int = 20):
    env = make_env(tiny_cfg(), num_envs=games)
    return env, env.rollout(steps, break_when_any_done=False)  # [games, steps], random actions


def test_a_draw_is_the_same_transitions_as_torchrls_tensordict_buffer() -> None:
    env, batch = _transitions()
    layout = transitions(env)
    assert set(layout.keys) == set(stored_keys(env)) and layout.bytes == 4 * layout.width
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
