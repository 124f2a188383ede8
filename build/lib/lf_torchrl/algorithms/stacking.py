"""Seeds trained together stack every network's weights seed-major along dim 0; each seed's state is
its own slice, exactly as a run of that seed alone holds it. These move states between the two."""

from __future__ import annotations

from typing import Any

import torch


def seed_slice(state: dict[str, Any], m: int, n_seeds: int) -> dict[str, Any]:
    """Seed `m`'s slice of a stacked state dict (every tensor [n_seeds * k, ...])."""
    out = {}
    for key, t in state.items():
        k = t.shape[0] // n_seeds
        out[key] = t[m * k : (m + 1) * k].clone()
    return out


def stack_seeds(states: list[dict[str, Any]]) -> dict[str, Any]:
    """The stacked state dict of seeds' slices, in order: inverse of `seed_slice`."""
    return {key: torch.cat([s[key] for s in states]) for key in states[0]}


def seed_optimizer(state: dict[str, Any], m: int, n_seeds: int) -> dict[str, Any]:
    """Seed `m`'s slice of a stacked optimizer state (Adam moments sliced; step counts are shared)."""
    return {
        "state": {
            i: {k: v if v.dim() == 0 else seed_slice({k: v}, m, n_seeds)[k] for k, v in s.items()}
            for i, s in state["state"].items()
        },
        "param_groups": state["param_groups"],
    }


def stack_optimizers(states: list[dict[str, Any]]) -> dict[str, Any]:
    """The stacked optimizer state of seeds' slices: inverse of `seed_optimizer`."""
    first = states[0]["state"]
    return {
        "state": {
            i: {k: v if v.dim() == 0 else torch.cat([st["state"][i][k] for st in states]) for k, v in s.items()}
            for i, s in first.items()
        },
        "param_groups": states[0]["param_groups"],
    }
