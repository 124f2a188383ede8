"""Rewards of paper eq. 8-11 for a reward case of Table III (docs/spec.md#captures-and-rewards)."""

from __future__ import annotations

import torch

from lf_torchrl.env.config import RewardConfig


def boundary_penalty(pos: torch.Tensor, bound: float, weight: float) -> torch.Tensor:
    """P(x, y) = w * (max(0, |x| - b) + max(0, |y| - b)) per agent: pos [2, ...] -> [...]."""
    over = (pos.abs() - bound).clamp_min(0.0)
    return weight * (over[0] + over[1])


def capture_rewards(
    leader_caught: torch.Tensor, followers_caught: torch.Tensor, case: RewardConfig
) -> tuple[torch.Tensor, torch.Tensor]:
    """Capture payments: leader [1, B] and followers [n, B] from 0/1 floats of the same shapes.

    R_L = r(self) C_L + r(follower) sum_i C_Fi;
    R_Fj = r(self) C_Fj + r(other) sum_{i != j} C_Fi + r(leader) C_L.
    """
    followers_total = followers_caught.sum(0, keepdim=True)  # [1, B]
    leader = case.leader_self * leader_caught + case.leader_follower * followers_total
    followers = (
        case.follower_self * followers_caught
        + case.follower_other * (followers_total - followers_caught)
        + case.follower_leader * leader_caught
    )
    return leader, followers
