"""What an algorithm provides to a run, and the registry that `algo.name` picks from.

An algorithm is built for S seeds stacked (a population): every network holds all S seeds' weights, and
each seed has its own generator for everything random in learning, so seed m gets the numbers it would
get alone. The run (the env, collector, replay buffers, metrics, evaluation, checkpoints) is the
experiment's; an algorithm knows nothing of Hydra, files or loggers.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar

import torch
from omegaconf import DictConfig
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import nn

from lf_torchrl.env.leader_follower import LeaderFollowerEnv

ALGORITHMS: dict[str, type[Algorithm]] = {}


class LearningError(RuntimeError):
    """Learning cannot go on (a non-finite loss, a collapsed policy): the run stops after a checkpoint."""


@dataclass
class Team:
    """An algorithm's agents without their learning parts (critics, targets, optimizers, buffers): what
    evaluation, analysis and videos play. `actors` holds the weights, keyed in a policy file as
    `prefix` + its state-dict key (`Algorithm.actor_weights`)."""

    policy: TensorDictModuleBase  # greedy under TorchRL's DETERMINISTIC exploration type
    actors: nn.Module
    prefix: str = ""

    def state(self) -> dict[str, torch.Tensor]:
        """The actors' weights, keyed as `Algorithm.actor_weights` keys them."""
        return {self.prefix + k: v for k, v in self.actors.state_dict().items()}

    def load(self, weights: dict[str, torch.Tensor]) -> None:
        """Load `Algorithm.actor_weights`' output (a whole team of this game's shape)."""
        self.actors.load_state_dict({k.removeprefix(self.prefix): v for k, v in weights.items()})


def register(cls: type[Algorithm]) -> type[Algorithm]:
    """Class decorator: `algo.name=<cls.name>` builds `cls`."""
    ALGORITHMS[cls.name] = cls
    return cls


class Algorithm(ABC):
    """A learning algorithm for S seeds stacked.

    Provides: `policy`, the exploring policy the collector runs (greedy under TorchRL's DETERMINISTIC
    exploration type); `generators`, one per seed; for an off-policy algorithm (`off_policy`), what a
    transition keeps (`stored_keys`), its buffer's size and the batches an update draws; `update`, one
    update of every seed from a batch [S, batch]; `scalars`, the per-seed numbers of an update for the
    metrics; each seed's learning state (`state`, `load_states`), as a run of that seed alone holds it; and
    its actors alone (`team`, `actor_weights`): what a policy file holds and evaluation plays.
    """

    name: ClassVar[str]
    off_policy: ClassVar[bool]
    schema: ClassVar[type]  # the dataclass that types `algo.*` (its conf/algo/<name>.yaml extends it)
    # The version of this algorithm's training numerics, part of a run's footing: bumped exactly when a change
    # moves its training's digits (tests/test_footing.py holds them), so runs before and after are told apart.
    numerics: ClassVar[int] = 1
    compiled: bool = False  # the loss runs through torch.compile: other digits than eager, so part of the footing

    def __init__(self, cfg: DictConfig, env: LeaderFollowerEnv, seeds: list[int]) -> None:
        self.cfg, self.seeds = cfg, seeds

    policy: TensorDictModuleBase
    generators: list[torch.Generator]

    @abstractmethod
    def update(self, batch: TensorDictBase) -> TensorDictBase | None:
        """Learn from `batch`; the losses. Off-policy: one update of every seed from a sample [S, batch] of
        its buffer; on-policy: the whole update from the batch just collected, [S * games, steps]."""

    @abstractmethod
    def scalars(self, losses: TensorDictBase) -> dict[str, list[float]]:
        """Metric name -> one value per seed, from an update's losses."""

    @abstractmethod
    def state(self, m: int) -> dict[str, Any]:
        """Seed m's learning state (weights, optimizer moments), as a run of seed m alone holds it."""

    @abstractmethod
    def load_states(self, states: list[dict[str, Any]]) -> None:
        """Load every seed's state (`state`'s output, one per seed, in order)."""

    # What a policy file holds and evaluation plays: the actors alone.
    @classmethod
    @abstractmethod
    def actor_weights(cls, state: dict[str, Any]) -> dict[str, torch.Tensor]:
        """The actors' weights within a seed's state (`state(m)`, as a checkpoint holds it)."""

    @classmethod
    @abstractmethod
    def team(cls, cfg: DictConfig, env: LeaderFollowerEnv, seeds: list[int]) -> Team:
        """The actors of `seeds` alone, with the weights a run of them starts from (what the algorithm's
        own constructor draws first), and their policy."""


def make_algorithm(cfg: DictConfig, env: LeaderFollowerEnv, seeds: list[int]) -> Algorithm:
    """The algorithm `cfg.name` names, built for `seeds` over `env`; an unknown name is refused naming the key."""
    if cfg.name not in ALGORITHMS:
        raise ValueError(f"algo.name={cfg.name!r} is not allowed: one of {tuple(ALGORITHMS)}")
    return ALGORITHMS[cfg.name](cfg, env, seeds)
