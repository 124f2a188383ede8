"""Seeds trained together stack every network's weights member-major along dim 0; each seed's state is
its own slice, exactly as a run of that seed alone holds it. These move states between the two."""

from __future__ import annotations

from typing import Any

import torch


def member(state: dict[str, Any], m: int, members: int) -> dict[str, Any]:
    """Member `m`'s slice of a stacked state dict (every tensor [members * k, ...])."""
    out = {}
    for key, t in state.items():
        k = t.shape[0] // members
        out[key] = t[m * k : (m + 1) * k].clone()
    return out


def stack_members(states: list[dict[str, Any]]) -> dict[str, Any]:
    """The stacked state dict of members' slices, in order: inverse of `member`."""
    return {key: torch.cat([s[key] for s in states]) for key in states[0]}


def member_optimizer(state: dict[str, Any], m: int, members: int) -> dict[str, Any]:
    """Member `m`'s slice of a stacked optimizer state (Adam moments sliced; step counts are shared)."""
    return {
        "state": {
            i: {k: v if v.dim() == 0 else member({k: v}, m, members)[k] for k, v in s.items()}
            for i, s in state["state"].items()
        },
        "param_groups": state["param_groups"],
    }


def stack_optimizers(states: list[dict[str, Any]]) -> dict[str, Any]:
    """The stacked optimizer state of members' slices: inverse of `member_optimizer`."""
    first = states[0]["state"]
    return {
        "state": {
            i: {k: v if v.dim() == 0 else torch.cat([st["state"][i][k] for st in states]) for k, v in s.items()}
            for i, s in first.items()
        },
        "param_groups": states[0]["param_groups"],
    }
