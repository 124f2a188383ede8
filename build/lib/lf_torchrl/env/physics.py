"""Batched MPE physics (`mpe2/_mpe_utils/core.py`), vectorised over games and entities.

Tensors are laid out [2, E, B]: coordinate (x, y), entity, game. The game axis is last and
contiguous, so every per-entity quantity is one dense row of B numbers: a norm is two multiplies
and an add, and picking entities (`index_select` on axis 1) copies whole rows. Pure functions keep
the step a short chain of tensor ops.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

_EPS = 1e-12  # guards 0/0 where two entities coincide (MPE would return NaN there)


def norm(vec: torch.Tensor) -> torch.Tensor:
    """Euclidean length over the leading (x, y) axis: [2, ...] -> [...]."""
    return (vec[0] * vec[0] + vec[1] * vec[1]).sqrt()


def unit(vec: torch.Tensor) -> torch.Tensor:
    """`vec / |vec|` over the leading (x, y) axis, zero where `vec` is zero."""
    return vec / norm(vec).clamp_min(_EPS)


def contact_pairs(n_movable: int, n_fixed: int, device: torch.device | str = "cpu") -> torch.Tensor:
    """Index pairs (a, b), a < b, of entities that can push each other: [2, n_pairs].

    Movable entities come first; two fixed ones (obstacles) never need a force.
    """
    n = n_movable + n_fixed
    pairs = [(a, b) for a in range(n_movable) for b in range(a + 1, n)]
    return torch.tensor(pairs, dtype=torch.long, device=device).reshape(-1, 2).T.contiguous()


def contact_forces(
    pos: torch.Tensor, size: torch.Tensor, pairs: torch.Tensor, contact_force: float, margin: float
) -> torch.Tensor:
    """Soft contact force on every entity: pos [2, E, B], size [E], pairs [2, n_pairs] -> [2, E, B].

    Pair (a, b) pushes a by `contact_force * (delta / dist) * k * softplus(-(dist - (size_a + size_b)) / k)`,
    with delta = pos_a - pos_b and k = margin, and pushes b by the opposite force.
    """
    a, b = pairs
    delta = pos.index_select(1, a) - pos.index_select(1, b)  # [2, n_pairs, B]
    dist = norm(delta)
    reach = (size[a] + size[b]).unsqueeze(-1)  # [n_pairs, 1]
    penetration = F.softplus(reach - dist, beta=1.0 / margin)  # k * softplus(x / k)
    push = delta * (contact_force * penetration / dist.clamp_min(_EPS))
    return torch.zeros_like(pos).index_add_(1, a, push).index_add_(1, b, push, alpha=-1)


def integrate(
    pos: torch.Tensor,
    vel: torch.Tensor,
    force: torch.Tensor,
    inv_mass: torch.Tensor,
    max_speed: torch.Tensor,
    damping: float,
    dt: float,
    position_first: bool,
) -> tuple[torch.Tensor, torch.Tensor]:
    """One Euler step of damped, speed-capped point masses: new (pos, vel), each [2, A, B].

    `position_first=False` is the original MPE (velocity, then position with the new velocity);
    `True` is PettingZoo's MPE2 (position with the old velocity, then velocity).
    `inv_mass` and `max_speed` are per entity, [A, 1].
    """
    new_vel = vel * (1.0 - damping) + force * (inv_mass * dt)
    new_vel = new_vel * (max_speed / norm(new_vel).clamp_min(_EPS)).clamp(max=1.0)
    new_pos = pos + (vel if position_first else new_vel) * dt
    return new_pos, new_vel
