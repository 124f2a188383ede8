"""Greedy play and what it counts: captures by capturer, sight of the prey, loci. Used by training
(its in-training evaluation) and by `lf-evaluate` / `lf-analyze`, so it depends on the env only.

One rollout path: `greedy_rollout` plays every game with TorchRL's `env.rollout` into one TensorDict
[games, steps]; the statistics here, lf-analyze's and the videos' frames are reductions over it."""

from __future__ import annotations

import math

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
def capture_stats(
    policy: TensorDictModuleBase, env: LeaderFollowerEnv, seed: int, episodes: int = 1, record: int = 0
) -> dict:
    """`episodes` full episodes of every game, greedy, from a fixed seed: captures by capturer.

    Per-episode means (and their spread over episodes) of all captures, the leader's and the
    followers' (each follower's too), and the share of follower-steps that see the prey. With
    `record` > 0 the first `record` games' first episode is kept as trajectories for loci plots.
    """
    counts, seen, paths = _play(policy, env, seed, episodes, record)
    out = _summarize(counts, seen, env.cfg.max_steps)
    if record:
        out["trajectories"] = paths
    return out


@torch.no_grad()
def per_seed_capture_stats(
    policy: TensorDictModuleBase, env: LeaderFollowerEnv, seed: int, episodes: int = 1
) -> list[dict]:
    """`capture_stats` of each seed's games of a population's env (seed-major), in seed order."""
    return per_seed_stats(greedy_rollout(policy, env, seed, episodes), env, episodes)


def per_seed_stats(rollout: TensorDictBase, env: LeaderFollowerEnv, episodes: int = 1) -> list[dict]:
    """`per_seed_capture_stats` of a greedy rollout already played (`greedy_rollout`)."""
    counts, seen, _ = _counts(rollout, env, episodes, 0)
    G = env.games_per_seed
    return [
        _summarize(counts[:, m * G : (m + 1) * G], seen[m * G : (m + 1) * G], env.cfg.max_steps)
        for m in range(env.n_seeds)
    ]


@torch.no_grad()
def greedy_rollout(
    policy: TensorDictModuleBase, env: LeaderFollowerEnv, seed: int, episodes: int = 1
) -> TensorDictBase:
    """`episodes` greedy episodes of every game of `env` from a fixed seed, one after another: TorchRL's
    rollout, [games, episodes * env.cfg.max_steps]; root keys hold each step's state and actions, "next" what
    followed (captures, sight of the prey)."""
    env.set_seed(seed)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        return env.rollout(episodes * env.cfg.max_steps, policy, break_when_any_done=False)


def captured(td: TensorDictBase) -> torch.Tensor:
    """Captures after each step of a rollout, by capturer: [games, steps, 1 + n] (leader, followers)."""
    return torch.cat([td["next", "leader", "captured"], td["next", "followers", "captured"]], -2)[..., 0]


def _play(policy, env: LeaderFollowerEnv, seed: int, episodes: int, record: int):
    """Greedy episodes: captures [episodes, B, 1 + n] (leader, followers), steps seeing the prey [B, n], paths."""
    return _counts(greedy_rollout(policy, env, seed, episodes), env, episodes, record)


def _counts(td: TensorDictBase, env: LeaderFollowerEnv, episodes: int, record: int):
    T = env.cfg.max_steps
    per_episode = captured(td).float().unflatten(1, (episodes, T)).sum(2).transpose(0, 1)  # [episodes, B, 1 + n]
    seen = td["next", "followers", "sees_prey"][..., 0].float().sum(1)  # [B, n]
    paths = _paths(td[:record, :T]) if record else []
    return per_episode.contiguous().cpu(), seen.cpu(), paths


def _summarize(per_episode: torch.Tensor, seen: torch.Tensor, T: int) -> dict:
    counts = per_episode.flatten(0, 1)  # [episodes * B, 1 + n]
    total = counts.sum(-1)
    episodes = per_episode.shape[0]
    sees = seen.mean(0) / (episodes * T)  # [n]: share of steps each follower sees the prey
    spread = counts.shape[0] > 1
    return {
        "episodes": counts.shape[0],
        "steps": counts.shape[0] * T,
        "captures": int(total.sum()),
        "captures_per_episode": total.mean().item(),
        "captures_per_episode_std": total.std().item() if spread else 0.0,
        "captures_per_episode_ci95": 1.96 * total.std().item() / math.sqrt(counts.shape[0]) if spread else 0.0,
        "leader_captures_per_episode": counts[:, 0].mean().item(),
        "follower_captures_per_episode": counts[:, 1:].sum(-1).mean().item(),
        "each_follower_captures_per_episode": counts[:, 1:].mean(0).tolist(),
        "leader_share": (counts[:, 0].sum() / total.sum().clamp_min(1)).item(),
        "follower_sees_prey": sees.mean().item(),
        "each_follower_sees_prey": sees.tolist(),
    }


def _paths(td: TensorDictBase) -> list[dict]:
    """Per game of a rollout's first episode: lists over time of leader [T, 2], followers [T, n, 2], prey [T, 2],
    sees [T, n] (positions before each step, sight of the prey as the step began)."""
    return [
        {
            "leader": game["leader", "position"][:, 0].tolist(),
            "followers": game["followers", "position"].tolist(),
            "prey": game["prey_position"].tolist(),
            "sees": game["followers", "sees_prey"][..., 0].tolist(),
        }
        for game in td.unbind(0)
    ]
