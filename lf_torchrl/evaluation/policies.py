"""Trained teams that ship: a finished run's actors in one small file, usable without the run.

    lf-evaluate run=studies/paper_run/case1_maddpg_seed0 export=studies/paper_grid/policies/case1.pt
    lf-evaluate run=studies/paper_grid/policies/case1.pt            # -> case1.eval.json beside it
    lf-evaluate run=studies/paper_grid/policies/case1.pt video=2    # -> case1.episodes.gif
    lf-analyze run=studies/paper_grid/policies/case1.pt             # -> case1.analysis.json
    lf-evaluate run=studies/paper_grid/policies/case1.pt env.view_radius=0.25   # the same team in another game

A policy file holds the actors' weights (no critics, targets, optimizers or buffer: ~100 KB), the
config they were trained under, the run's progress and summary, and the run it came from. It is read
with `torch.load(weights_only=True)`, so opening a shared file runs no code. `env.*` overrides put a
team into another game; one whose observations or agents differ in shape is refused, naming the key.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import torch
import yaml
from omegaconf import DictConfig, OmegaConf

from lf_torchrl.algorithms import ALGORITHMS
from lf_torchrl.algorithms.base import Team
from lf_torchrl.config import make_env, runnable_here, saved_config
from lf_torchrl.training import checkpoint
from lf_torchrl.training.checkpoint import CheckpointError

KIND = "lf-torchrl policy"


def export(run_dir: Path, out: Path) -> Path:
    """Write the actors of the finished run `run_dir` to the policy file `out`; refuses an unfinished run."""
    summary = run_dir / "summary.json"
    if not summary.is_file():
        raise ValueError(f"{run_dir}: not a finished run (no summary.json); only a finished run is exported")
    payload = checkpoint.load(run_dir / checkpoint.CHECKPOINT)
    algorithm = ALGORITHMS[saved_config(payload["config"]).algo.name]
    eval_json = run_dir / "eval.json"
    stats = json.loads(eval_json.read_text())["trained"] if eval_json.is_file() else None
    policy = {
        "kind": KIND,
        "config": payload["config"],
        "actor": algorithm.actor_weights(payload["algorithm"]),
        "progress": payload["progress"],
        "summary": json.loads(summary.read_text()),
        "eval": {k: v for k, v in stats.items() if k != "trajectories"} if stats else None,
        "exported_from": str(run_dir),
    }
    checkpoint.save(out, policy)
    return out


def read(path: Path) -> dict[str, Any]:
    """A policy file's contents; an error names the file when it is missing, unreadable or not a policy."""
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no policy file there")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # truncated, foreign, or pickling more than tensors and plain data
        why = str(err).split("WeightsUnpickler error:")[-1].split("Check the documentation")[0]
        why = f"{type(err).__name__}: {' '.join(why.split())}"
        raise CheckpointError(f"{path}: not a readable policy file ({why})") from None
    if not isinstance(payload, dict) or payload.get("kind") != KIND:
        raise CheckpointError(f"{path}: not an lf-torchrl policy file (lf-evaluate run=<dir> export=<file> writes one)")
    return payload


def with_overrides(cfg: DictConfig, overrides: dict[str, str]) -> DictConfig:
    """`cfg` with `env.<key>=<value>` overrides (YAML values); any other or unknown key is refused."""
    for key, value in overrides.items():
        if not key.startswith("env.") or OmegaConf.select(cfg, key, default=KeyError) is KeyError:
            raise ValueError(f"{key}={value}: only existing env.* keys may be overridden (e.g. env.view_radius=0.25)")
        OmegaConf.update(cfg, key, yaml.safe_load(value), merge=False)
    return cfg


def load_trained(
    source: Path, tool: str = "lf-evaluate", overrides: dict[str, str] | None = None
) -> tuple[DictConfig, dict, Team]:
    """The config, payload and team (the trained actors alone: no critics, optimizers or buffers) of a run
    dir or a policy file."""
    policy = is_policy_file(source)
    payload = read(source) if policy else checkpoint.load(source / checkpoint.CHECKPOINT)
    trained_cfg = saved_config(payload["config"])
    cfg = with_overrides(runnable_here(trained_cfg.copy(), tool), overrides or {})
    algorithm = ALGORITHMS[cfg.algo.name]
    trained = untrained_team(cfg)
    state = trained.state()
    weights = payload["actor"] if policy else algorithm.actor_weights(payload["algorithm"])
    missing = sorted(set(state) - set(weights))
    if missing:  # a file without some actor would leave it at its random start
        raise CheckpointError(f"{source}: no weights for {', '.join(missing)}: not a whole team")
    if any(k not in state or state[k].shape != v.shape for k, v in weights.items()):
        diff = [
            f"{k}: trained with {OmegaConf.select(trained_cfg, k)!r}, asked for {value}"
            for k, value in (overrides or {}).items()
            if OmegaConf.select(trained_cfg, k) != OmegaConf.select(cfg, k)
        ]
        raise CheckpointError(f"{source}: its actors take another game shape ({'; '.join(diff) or 'weights differ'})")
    trained.load(weights)
    return cfg, payload, trained


def untrained_team(cfg: DictConfig) -> Team:
    """The actors a run of `cfg` starts from (its seed's first draws), alone."""
    return ALGORITHMS[cfg.algo.name].team(cfg.algo, make_env(cfg, num_envs=1), [cfg.seed])


def is_policy_file(source: Path) -> bool:
    """A policy file (an existing file, or any `.pt` path) rather than a run dir."""
    return source.is_file() or source.suffix == ".pt"


def output_path(source: Path, name: str, overrides: dict[str, str] | None = None) -> Path:
    """Where a result of `source` goes: `<run>/eval.json`, or `case1.eval.json` beside a policy file;
    overrides tag the name (`eval@view_radius=0.25.json`) so a game's own result is never overwritten."""
    values = {k.removeprefix("env."): str(yaml.safe_load(v)).replace("/", "_") for k, v in (overrides or {}).items()}
    tag = "".join(f"@{k}={v}" for k, v in sorted(values.items()))
    stem, dot, suffix = name.partition(".")
    if is_policy_file(source):
        return source.with_name(f"{source.stem}{tag}.{name}")
    return source / f"{stem}{tag}{dot}{suffix}"
