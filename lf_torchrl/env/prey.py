"""The scripted prey (docs/spec.md#the-prey): escape over nine waypoints, or seek predators under the curriculum.

Layout as in `physics`: prey [2, B], predators [2, P, B], points [2, K].
"""

from __future__ import annotations

import torch

from lf_torchrl.env.physics import norm, unit


def waypoints(offset: float, device: torch.device | str = "cpu") -> torch.Tensor:
    """The nine candidate points {-d, 0, d}^2, row-major from (-d, -d): [2, 9]."""
    axis = torch.tensor([-offset, 0.0, offset], device=device)
    return torch.cartesian_prod(axis, axis).T.contiguous()


def escape_target(predators: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """The point whose summed distance to all predators is largest (first on ties): [2, B]."""
    spread = norm(predators.unsqueeze(-1) - points[:, None, None, :]).sum(0)  # [B, K]: argmax over a contiguous axis
    return points[:, spread.argmax(-1)]


def nearest(prey: torch.Tensor, predators: torch.Tensor) -> torch.Tensor:
    """Position of the predator nearest to the prey: [2, B]."""
    idx = norm(predators - prey.unsqueeze(1)).argmin(0, keepdim=True)  # [1, B]
    return predators.gather(1, idx.expand(2, 1, -1)).squeeze(1)


def push_toward(
    prey: torch.Tensor, target: torch.Tensor, accel: float, arrive_radius: torch.Tensor | float
) -> torch.Tensor:
    """Full force toward `target`, zero within `arrive_radius` of it: [2, B]."""
    delta = target - prey
    return unit(delta) * (accel * (norm(delta) > arrive_radius))
