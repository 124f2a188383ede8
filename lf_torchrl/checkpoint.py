"""Checkpoints: written atomically, refused with a message naming the file when missing, corrupt or foreign."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import torch

CHECKPOINT = "checkpoint.pt"
FORMAT = 1


class CheckpointError(RuntimeError):
    """A checkpoint that cannot be used: missing, unreadable, or from another game or algorithm."""


def save(path: Path, payload: dict[str, Any]) -> None:
    """Write `payload` to `path` via a temporary file and a rename, so a crash never leaves half a file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    torch.save({"format": FORMAT, **payload}, tmp)
    os.replace(tmp, path)


def load(path: Path) -> dict[str, Any]:
    """Read a checkpoint written by `save`; CheckpointError names the file and what is wrong with it."""
    if not path.is_file():
        raise CheckpointError(f"{path}: no checkpoint there")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as err:  # torch raises several types for a truncated or foreign file
        raise CheckpointError(f"{path}: not a readable checkpoint ({type(err).__name__}: {err})") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise CheckpointError(f"{path}: not an lf-torchrl checkpoint (format {FORMAT} expected)")
    return payload


def check_compatible(
    path: Path, saved: dict[str, Any], current: dict[str, Any], sections: tuple[str, ...], ignore: tuple[str, ...] = ()
) -> None:
    """Refuse to resume when the checkpoint's config differs from the run's in a section that shapes it.

    `ignore` lists "section.key" entries that may differ (settings of this process, not of the run).
    """
    for section in sections:
        old, new = saved.get(section), current.get(section)
        if not isinstance(old, dict) or not isinstance(new, dict):  # a top-level value such as the seed
            if old != new:
                raise CheckpointError(
                    f"{path}: checkpoint is from another {section} ({section}: checkpoint {old!r} vs run {new!r})"
                )
            continue
        keys = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k) and f"{section}.{k}" not in ignore)
        if keys:
            detail = ", ".join(f"{section}.{k}: checkpoint {old.get(k)!r} vs run {new.get(k)!r}" for k in keys)
            raise CheckpointError(f"{path}: checkpoint is from another {section} ({detail})")


# Seeds trained together (`experiment.seeds`) stack every network's weights member-major along dim 0;
# each seed's checkpoint holds its own slice, exactly as a run of that seed alone writes it.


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
