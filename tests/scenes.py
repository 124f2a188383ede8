"""Built scenes for tests: a still world where a built state stays put for one step."""

import torch
from tensordict import TensorDict

from lf_torchrl import LeaderFollowerEnv

# No contacts and a prey that never pushes: a built state is still exactly there after one step.
STILL = {"physics": {"contact_force": 0.0}, "prey": {"arrive_radius": 100.0}}


def still_env(reward="case1", n_followers: int = 3, num_envs: int = 1, **env) -> LeaderFollowerEnv:
    cfg = {**STILL, "n_followers": n_followers, **env}
    return LeaderFollowerEnv(cfg, reward=reward, curriculum=0, num_envs=num_envs, seed=0)


def zero_actions(env: LeaderFollowerEnv, command: int = 0) -> TensorDict:
    B, n = env.batch_size[0], env.n_followers
    td = TensorDict(
        {("leader", "action"): torch.zeros(B, 1, 2), ("followers", "action"): torch.zeros(B, n, 2)}, batch_size=[B]
    )
    if env.commands:
        td["leader", "command"] = torch.nn.functional.one_hot(torch.full((B, 1), command), 7).float()
    return td


def place(env: LeaderFollowerEnv, leader, followers, prey, obstacles=()) -> None:
    """Put game 0 (and every other game) in a built state at rest."""
    pos = torch.tensor([leader, *followers, prey, *obstacles], dtype=torch.float32)
    env.set_entities(pos.expand(env.batch_size[0], -1, -1).clone())
