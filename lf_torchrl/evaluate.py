"""Evaluation: captures by capturer under a policy, deterministic and batched."""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from lf_torchrl.env.leader_follower import LeaderFollowerEnv


class RandomPolicy(TensorDictModuleBase):
    """Uniform random forces and commands: the baseline predators of the same game."""

    def __init__(self, env: LeaderFollowerEnv) -> None:
        super().__init__()
        self.env = env
        self.in_keys, self.out_keys = [], list(env.action_keys)

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        return self.env.rand_action(td)


@torch.no_grad()
def capture_stats(policy: TensorDictModuleBase, env: LeaderFollowerEnv, seed: int, episodes: int = 1) -> dict:
    """Run `episodes` full episodes of every game greedily from a fixed seed; captures by capturer.

    Returns totals and per-episode means: `captures_per_episode`, `leader_captures_per_episode`,
    `follower_captures_per_episode`, `follower_sees_prey` (share of follower-steps that see the prey).
    """
    env.set_seed(seed)
    td = env.reset()
    leader = followers = seen = 0.0
    steps = episodes * env.cfg.max_steps
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        for _ in range(steps):
            td = env.step(policy(td))["next"]
            leader += td["leader", "captured"].sum().item()
            followers += td["followers", "captured"].sum().item()
            seen += td["followers", "sees_prey"].float().mean().item()
            if td["done"].any():
                td = env.reset()
    n_episodes = episodes * env.batch_size[0]
    return {
        "episodes": n_episodes,
        "captures_per_episode": (leader + followers) / n_episodes,
        "leader_captures_per_episode": leader / n_episodes,
        "follower_captures_per_episode": followers / n_episodes,
        "follower_sees_prey": seen / steps,
    }
