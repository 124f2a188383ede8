"""What a run is built from: the env, the algorithm (`algo.name`: its stacked networks of every seed, its
policy, loss and optimizers; `lf_torchrl/algorithms/`) and the replay buffers (`build`).

`experiment.seeds` = S builds seeds seed .. seed + S - 1 together (a population): one env of S blocks
of games, S replay buffers, every network stacked over the seeds, and one generator per seed for
everything random in learning, so each seed gets the numbers it would get alone.
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig
from torchrl.data import ReplayBuffer

from lf_torchrl.algorithms import Algorithm, OffPolicy, algorithm_class, make_algorithm
from lf_torchrl.config import make_env
from lf_torchrl.env.leader_follower import LeaderFollowerEnv
from lf_torchrl.training.replay import DrawBlock, Transitions, make_buffers

TRAIN_EVAL_SEED = 1_000_003  # the in-training evaluation replays the same games every time


@dataclass
class Parts:
    """Everything a run is built from; `build` makes it from a config. Lists are per seed."""

    env: LeaderFollowerEnv
    eval_env: LeaderFollowerEnv
    algorithm: Algorithm  # its networks, policy, loss and optimizers, for every seed stacked
    buffers: list[ReplayBuffer]  # one per seed (off-policy), of packed transitions; none on-policy
    transitions: Transitions  # what a transition keeps, and its packed layout
    seeds: list[int] = field(default_factory=lambda: [0])
    draws: DrawBlock = field(default_factory=DrawBlock)  # the block each batch's draws are gathered into


def seed_everything(seed: int) -> None:
    """Python, NumPy and torch generators (the env and the learner have their own, seeded from the config too)."""
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def population(cfg: DictConfig) -> list[int]:
    """The seeds this process trains: seed .. seed + experiment.seeds - 1."""
    S = cfg.experiment.seeds
    if not isinstance(S, int) or S < 1:
        raise ValueError(f"experiment.seeds={S!r} is not allowed: an integer >= 1 (seeds trained in one process)")
    return list(range(cfg.seed, cfg.seed + S))


def build(cfg: DictConfig, seeds: list[int] | None = None) -> Parts:
    """Env, models, loss, optimizers, target updater and replay buffers for `seeds` (default: `population(cfg)`)."""
    seeds = population(cfg) if seeds is None else seeds
    seed_everything(seeds[0])
    env = make_env(cfg, seed=seeds)
    eval_env = LeaderFollowerEnv(
        cfg.env,
        cfg.reward,
        0,
        num_envs=cfg.experiment.eval_games,
        device=cfg.device,
        seed=[TRAIN_EVAL_SEED] * len(seeds),
    )
    algorithm = make_algorithm(cfg.algo, env, seeds)
    # an on-policy algorithm learns from the batch just collected: no buffer
    buffers = (
        make_buffers(cfg.algo.buffer_size, env.device, algorithm.generators, cfg.runtime.huge_pages)
        if algorithm.off_policy
        else []
    )
    keys = type(algorithm).stored_keys(env) if algorithm.off_policy else None
    return Parts(env, eval_env, algorithm, buffers, transitions(env, keys), seeds)


def transitions(env: LeaderFollowerEnv, keys: list | None = None) -> Transitions:
    """The packed layout of `env`'s transitions (`keys`, by default `OffPolicy.stored_keys`), from its specs (no
    step: the env's state and generators are untouched)."""
    keys = OffPolicy.stored_keys(env) if keys is None else keys
    return Transitions(env.fake_tensordict().select(*keys).reshape(-1))


def check_memory(cfg: DictConfig) -> int:
    """Bytes the population's replay buffers will take; refuses, before any work, a population that cannot fit."""
    algorithm = algorithm_class(cfg.algo.name)
    if not algorithm.off_policy:  # no replay buffer
        return 0
    env = make_env(cfg, num_envs=1)
    per_seed = transitions(env, algorithm.stored_keys(env)).bytes * cfg.algo.buffer_size
    need = per_seed * cfg.experiment.seeds
    free = _free_memory(env.device)
    if free is not None and need > 0.9 * free:
        raise MemoryError(
            f"experiment.seeds={cfg.experiment.seeds}: the replay buffers need {need / 2**30:.1f} GiB "
            f"({per_seed / 2**30:.2f} GiB a seed at algo.buffer_size={cfg.algo.buffer_size}) and {env.device} "
            f"has {free / 2**30:.1f} GiB free: lower experiment.seeds or algo.buffer_size"
        )
    return need


def _free_memory(device: torch.device) -> int | None:
    """Bytes free on `device` (the CPU: MemAvailable of /proc/meminfo), or None where it cannot be told."""
    if device.type == "cuda":
        return torch.cuda.mem_get_info(device)[0]
    meminfo = Path("/proc/meminfo")
    for line in meminfo.read_text().splitlines() if meminfo.is_file() else []:
        if line.startswith("MemAvailable:"):
            return int(line.split()[1]) * 1024
    return None
