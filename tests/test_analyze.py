"""Each cooperation metric on a case with a known answer."""

import math

import numpy as np
import pytest
import torch
from tensordict.nn import TensorDictModuleBase

from lf_torchrl.algorithms.networks import Actors, JointLayout, Policy
from lf_torchrl.env.leader_follower import LeaderFollowerEnv
from lf_torchrl.evaluation.analysis import (
    CommandIntervention,
    captures_per_episode,
    direction_bin,
    hull_area,
    mutual_information,
    occupied_area,
    rollout,
    speaker_listener,
)


class ScriptedLeader(TensorDictModuleBase):
    """Leader says "left/right/down/up" by where the prey is (or a random command); nobody pushes."""

    def __init__(self, env: LeaderFollowerEnv, informative: bool) -> None:
        super().__init__()
        self.env, self.informative = env, informative
        self.in_keys, self.out_keys = [], list(env.action_keys)
        self.gen = torch.Generator().manual_seed(0)
        self.slice = env.observation_layout("leader")["prey_rel_pos"]

    def forward(self, td):
        B, n = self.env.batch_size[0], self.env.n_followers
        rel = td["leader", "observation"][:, 0, self.slice]  # [B, 2]
        if self.informative:
            horizontal = rel[:, 0].abs() > rel[:, 1].abs()
            ids = torch.where(horizontal, torch.where(rel[:, 0] < 0, 1, 2), torch.where(rel[:, 1] < 0, 3, 4))
        else:
            ids = torch.randint(7, (B,), generator=self.gen)
        td["leader", "action"] = torch.zeros(B, 1, 2)
        td["followers", "action"] = torch.zeros(B, n, 2)
        td["leader", "command"] = torch.nn.functional.one_hot(ids, 7).float().view(B, 1, 7)
        return td


def test_mutual_information_known_values() -> None:
    x = np.repeat(np.arange(4), 250)
    assert mutual_information(x, x) == pytest.approx(2.0)
    assert mutual_information(x, x % 2) == pytest.approx(1.0)
    rng = np.random.default_rng(0)
    assert mutual_information(rng.integers(4, size=20000), rng.integers(4, size=20000)) < 0.005


def test_speaker_information_of_scripted_leaders() -> None:
    env = LeaderFollowerEnv(curriculum=0, num_envs=400, seed=0)
    informative = speaker_listener(rollout(ScriptedLeader(env, True), env, seed=1))
    assert informative["speaker_bits"] > 1.0 > 0.02 > informative["speaker_bits_shuffled"]
    noise = speaker_listener(rollout(ScriptedLeader(env, False), env, seed=1))
    assert noise["speaker_bits"] < 0.02 and abs(noise["speaker_bits"] - noise["speaker_bits_shuffled"]) < 0.02


def test_shuffling_commands_in_non_com_changes_nothing() -> None:
    torch.manual_seed(0)
    env = LeaderFollowerEnv(reward="noncom", curriculum=0, num_envs=64, seed=0)
    policy = Policy(Actors(JointLayout.of(env), (16, 16), False), env.commands, 0.1, 1.0)
    gen = torch.Generator().manual_seed(0)
    kept = rollout(policy, env, seed=3)
    for mode in ("shuffled", "random", "free"):
        changed = rollout(CommandIntervention(policy, mode, gen), env, seed=3)
        assert torch.equal(kept.prey, changed.prey) and captures_per_episode(kept) == captures_per_episode(changed)


def test_interventions_change_the_command_sent() -> None:
    env = LeaderFollowerEnv(curriculum=0, num_envs=256, seed=0)
    informative = ScriptedLeader(env, True)
    gen = torch.Generator().manual_seed(0)
    free = rollout(CommandIntervention(informative, "free", gen), env, seed=1)
    assert (free.sent == 0).all() and (free.heard[1:] == 0).all()
    shuffled = rollout(CommandIntervention(informative, "shuffled", gen), env, seed=1)
    kept = rollout(informative, env, seed=1)
    assert torch.equal(shuffled.sent[0].sort().values, kept.sent[0].sort().values)  # same commands, other games
    assert not torch.equal(shuffled.sent[0], kept.sent[0])


def test_occupied_and_hull_area_by_hand() -> None:
    path = np.array([(0.05, 0.05), (0.15, 0.05), (0.15, 0.15), (0.151, 0.149)])
    assert occupied_area(path, cells=26, extent=1.3) == pytest.approx(3 * 0.1**2)  # three 0.1 x 0.1 cells
    square = np.array([(0, 0), (1, 0), (1, 1), (0, 1), (0.5, 0.5)], dtype=float)
    assert hull_area(square) == pytest.approx(1.0) and hull_area(np.array([(0.0, 0.0), (1.0, 1.0)])) == 0.0


def test_direction_bins() -> None:
    vecs = np.array([(1.0, 0.01), (0.01, 1.0), (-1.0, 0.01), (0.0, -1.0), (0.0, 0.0)])
    bins = direction_bin(vecs)
    assert bins[-1] == 8 and len(set(bins[:4].tolist())) == 4
    assert bins[0] == math.floor((0.01 + math.pi) / (2 * math.pi) * 8)
