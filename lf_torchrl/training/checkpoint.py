"""Checkpoints: written atomically, one per seed, refused with a message naming the file when missing,
corrupt or foreign; `save_checkpoints` / `restore` move a run's whole state in and out of them."""

from __future__ import annotations

import copy
import hashlib
import os
import random
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf
from tensordict import TensorDictBase
from torch.torch_version import TorchVersion

from lf_torchrl.config import seed_config
from lf_torchrl.training.replay import packed_state

if TYPE_CHECKING:
    from lf_torchrl.training.build import Parts


@dataclass
class Progress:
    frames: int = 0  # per seed
    updates: int = 0  # updates run
    skipped_updates: int = 0  # updates due while a resumed run refilled an unsaved buffer
    batches: int = 0
    wall_s: float = 0.0


CHECKPOINT = "checkpoint.pt"
FORMAT = 1
# What a checkpoint holds besides the algorithm's state, which sits under "algorithm" (a checkpoint written before
# that key spread the algorithm's keys beside these: `load` gathers them under it).
RUN_KEYS = ("format", "config", "progress", "env", "rng", "metrics", "provenance", "buffer")
# A resumed run must match the checkpoint in these sections ...
SHAPING_SECTIONS = ("env", "reward", "curriculum", "algo", "experiment", "reading", "seed")
PER_PROCESS = ("experiment.stop_after_batches", "experiment.seeds")  # ... except these, which belong to one process


class CheckpointError(RuntimeError):
    """A checkpoint that cannot be used: missing, unreadable, or from another game or algorithm."""


def save(path: Path, payload: dict[str, Any]) -> None:
    """Write `payload` to `path` via a temporary file and a rename, so a crash never leaves half a file."""
    save_all([(path, payload)])


def save_all(items: list[tuple[Path, dict[str, Any]]]) -> None:
    """Write every file to a temporary first and rename them all after: a kill while writing (seconds)
    leaves every seed at the previous checkpoint, not some seeds ahead of others."""
    tmps = []
    for path, payload in items:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp")
        torch.save({"format": FORMAT, **payload}, tmp)
        tmps.append((tmp, path))
    for tmp, path in tmps:
        os.replace(tmp, path)


# What a checkpoint holds besides tensors and plain containers: NumPy's generator state and the torch version string.
# Loading allows these and nothing else (`weights_only`), so resuming a run dir someone shared runs no code from it.
SAFE_GLOBALS = [np._core.multiarray._reconstruct, np.ndarray, np.dtype, type(np.dtype(np.uint32)), TorchVersion]


def load(path: Path) -> dict[str, Any]:
    """Read a checkpoint written by `save`; CheckpointError names the file and what is wrong with it."""
    if not path.is_file():
        raise CheckpointError(f"{path}: no checkpoint there")
    try:
        with torch.serialization.safe_globals(SAFE_GLOBALS):
            payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # torch raises several types for a truncated or foreign file
        raise CheckpointError(f"{path}: not a readable checkpoint ({type(err).__name__}: {err})") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise CheckpointError(f"{path}: not an lf-torchrl checkpoint (format {FORMAT} expected)")
    if "algorithm" not in payload:  # written before the algorithm's state had its own key
        payload = {k: v for k, v in payload.items() if k in RUN_KEYS} | {
            "algorithm": {k: v for k, v in payload.items() if k not in RUN_KEYS}
        }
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


# ---------------------------------------------------------------- a run's state


def rng_state() -> dict[str, Any]:
    state = {"torch": torch.get_rng_state(), "numpy": np.random.get_state(), "python": random.getstate()}
    if torch.cuda.is_available():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def set_rng_state(state: dict[str, Any]) -> None:
    torch.set_rng_state(state["torch"])
    np.random.set_state(state["numpy"])
    random.setstate(state["python"])
    if "cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])


def save_checkpoints(
    paths: list[Path],
    cfg: DictConfig,
    parts: Parts,
    progress: Progress,
    rows: list[list[dict]],
    provenance: list[dict] | None = None,
) -> None:
    """One checkpoint per seed, each exactly what a run of that seed alone would write; `provenance`: what
    trained each stretch of the run so far (`lf_torchrl.training.provenance`)."""
    items = []
    for m, (path, seed) in enumerate(zip(paths, parts.seeds, strict=True)):
        payload = {
            "config": OmegaConf.to_container(seed_config(cfg, seed), resolve=True),
            "progress": vars(progress),
            "algorithm": parts.algorithm.state(m),
            "env": parts.env.game_state(m),
            "rng": {**rng_state(), "learner": parts.algorithm.generators[m].get_state()},
            "metrics": rows[m],
            "provenance": provenance or [],
        }
        if cfg.experiment.save_buffer and parts.buffers:  # off-policy only: on-policy keeps no buffer
            payload["buffer"] = parts.buffers[m].state_dict()
        items.append((path, payload))
    save_all(items)


def restore(
    paths: list[Path], payloads: list[dict], cfg: DictConfig, parts: Parts
) -> tuple[Progress, list[list[dict]]]:
    """Load each seed's checkpoint into freshly built parts; refuse one from another game or algorithm."""
    for path, payload, seed in zip(paths, payloads, parts.seeds, strict=True):
        current = OmegaConf.to_container(seed_config(cfg, seed), resolve=True)
        check_compatible(path, payload["config"], current, SHAPING_SECTIONS, PER_PROCESS)
        if "learner" not in payload["rng"]:
            raise CheckpointError(f"{path}: written by an older lf-torchrl (no learner generator); start afresh")
    try:
        parts.algorithm.load_states([p["algorithm"] for p in payloads])
    except (RuntimeError, KeyError, ValueError) as err:
        raise CheckpointError(f"{paths[0]}: weights do not fit this run's models ({err})") from None
    for path, payload, buffer, gen in zip(
        paths, payloads, parts.buffers or [None] * len(paths), parts.algorithm.generators, strict=True
    ):
        if buffer is None:  # on-policy: nothing kept between batches
            continue
        if "buffer" in payload:
            # Without its generator state: that is the seed's learner generator, restored by the caller (a
            # CUDA generator's state would not even load on a machine without CUDA).
            state = {k: v for k, v in payload["buffer"].items() if k != "_rng"}
            buffer.load_state_dict(to_device(packed_state(state, parts.transitions), parts.env.device))
        else:
            print(
                f"[lf-train] {path} has no replay buffer (experiment.save_buffer=false): refilling "
                f"{cfg.algo.learning_starts} transitions before updates resume; the run will not be bit-identical",
                file=sys.stderr,
            )
        buffer.set_rng(gen)  # loading a buffer installs a generator of its own; the seed's learner one is shared
    return Progress(**payloads[0]["progress"]), [list(p["metrics"]) for p in payloads]


def set_generator_state(gen: torch.Generator, state: torch.Tensor, what: str) -> bool:
    """Restore `gen`; a state from another kind of device (CUDA's Philox vs the CPU's Mersenne twister)
    cannot be, so `gen` is seeded from it instead (deterministic, not the same stream). True if exact."""
    try:
        gen.set_state(state)
        return True
    except RuntimeError:
        digest = hashlib.sha256(state.cpu().numpy().tobytes()).digest()
        gen.manual_seed(int.from_bytes(digest[:8], "little") >> 1)
        print(f"[lf-torchrl] {what}: a generator state of another device type; reseeded from it", file=sys.stderr)
        return False


def to_device(state: Any, device: torch.device) -> Any:
    """A nested state dict with every tensor moved to `device` (checkpoints load on the CPU)."""
    if isinstance(state, torch.Tensor | TensorDictBase):
        return state.to(device)
    if isinstance(state, dict):  # a shallow copy keeps the type and what TensorDict notes on it (batch size)
        out = copy.copy(state)
        for k, v in state.items():
            out[k] = to_device(v, device)
        return out
    if isinstance(state, list | tuple):
        return type(state)(to_device(v, device) for v in state)
    return state
