"""What an algorithm provides to a run, what the base class does for it, and the registry `algo.name` picks from.

An algorithm is built for S seeds stacked (a population): every network holds all S seeds' weights, seed-major
along dim 0, and each seed has its own generators, so seed m gets the numbers it would get alone. The base class
does what every algorithm would otherwise repeat: the per-seed generators, each seed's slice of every network and
optimizer state (`state`, `load_states`), the actors alone for policy files (`team`, `actor_weights`), the
precision (`autocast`), one gradient step with per-agent clipping (`optimizer_step`), and refusing at start a
config it cannot serve (`check`, from its capability flags). An algorithm declares its networks, its optimizers
and its losses. The run (env, collector, replay buffers, metrics, evaluation, checkpoints) is the experiment's;
an algorithm knows nothing of Hydra, files or loggers.

Two typed contracts: an `OffPolicy` algorithm's config extends `OffPolicyConfig` (its buffer and sampling) and it
says what a transition keeps (`stored_keys`); an `OnPolicy` one's extends `OnPolicyConfig` (its batch handling).
"""

from __future__ import annotations

import contextlib
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, ClassVar

import torch
from omegaconf import DictConfig
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import nn

from lf_torchrl.algorithms.networks import clip_grad_norm_per_agent
from lf_torchrl.algorithms.stacking import seed_optimizer, seed_slice, stack_optimizers, stack_seeds
from lf_torchrl.env.leader_follower import LeaderFollowerEnv

ALGORITHMS: dict[str, type[Algorithm]] = {}
PRECISIONS = ("fp32", "bf16")  # fp32, or bf16 autocast of an update's matmuls (weights, optimizer, losses fp32)


class LearningError(RuntimeError):
    """Learning cannot go on (a non-finite loss, a collapsed policy): the run stops after a checkpoint."""


@dataclass
class AlgorithmConfig:
    """The keys every algorithm has (its conf/algo/<name>.yaml extends its own subclass of this)."""

    name: str = "?"
    centralised: bool = True  # the critic (or value) sees every predator's observation and action
    hidden: list[int] = field(default_factory=lambda: [64, 64])
    gamma: float = 0.95
    share_follower_params: bool = False  # the followers share one network of each kind
    precision: str = "fp32"  # fp32 | bf16: autocast of the update's matmuls (weights, optimizer, losses stay fp32)


@dataclass
class OffPolicyConfig(AlgorithmConfig):
    """An off-policy algorithm's buffer and sampling: what the training loop reads."""

    buffer_size: int = 1_000_000  # transitions a seed's replay buffer keeps
    batch_size: int = 1024  # transitions an update draws from it
    frames_per_update: int = 100  # one update of every agent per this many collected transitions
    learning_starts: int | None = None  # transitions before the first update; None: batch_size * 50


@dataclass
class OnPolicyConfig(AlgorithmConfig):
    """An on-policy algorithm's batch handling: each collected batch is learned from, then dropped."""

    epochs: int = 10  # passes over each collected batch
    minibatches: int = 4  # gradient steps per epoch, each on that share of the batch's frames (of one seed)


@dataclass(frozen=True)
class LearningCheck:
    """The contract suite's "it learns": on this small budget (lf-train overrides, reward case 1, one seed) the
    trained team's greedy captures are at least `over_random` times the random predators' (tests/test_contract.py,
    marked slow: `pytest -m slow`)."""

    overrides: tuple[str, ...]
    over_random: float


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
    """Class decorator: `algo.name=<cls.name>` builds `cls`. Its typed contract is checked here, at import."""
    contract = OffPolicyConfig if cls.off_policy else OnPolicyConfig
    if not issubclass(cls.schema, contract):
        raise TypeError(f"{cls.__name__}.schema must extend {contract.__name__} (off_policy={cls.off_policy})")
    ALGORITHMS[cls.name] = cls
    return cls


def refuse_unless(cfg: DictConfig, rules: dict[str, bool]) -> None:
    """Refuse the first `algo.<key>` whose rule is false, naming it: an algorithm's own `check` of its keys."""
    for key, ok in rules.items():
        if not ok:
            raise ValueError(f"algo.{key}={cfg[key]!r} is not allowed (algo={cfg.name})")


def weight_generators(seeds: list[int]) -> list[torch.Generator]:
    """One CPU generator a seed, seeded with it: a seed's first draws are its networks' weights."""
    return [torch.Generator().manual_seed(s) for s in seeds]


class Algorithm(ABC):
    """A learning algorithm for S seeds stacked.

    A subclass sets, in its `__init__` (after `super().__init__`): its networks, drawn from `self.init` (one
    weight generator a seed); then `self.generators = self.learning_generators()`; its `policy` (the exploring
    policy the collector runs, greedy under TorchRL's DETERMINISTIC exploration type), losses and optimizers; and
    `self.networks` / `self.optimizers` (name -> stacked module / optimizer: a seed's state is each one's slice).
    It provides `update` (learn from a batch) and `scalars` (the per-seed numbers of an update for the metrics),
    and its actors as classmethods (`actors`, `play`), from which the base class makes `team`.
    """

    name: ClassVar[str]
    off_policy: ClassVar[bool]
    schema: ClassVar[type[AlgorithmConfig]]  # the dataclass that types `algo.*`
    # The version of this algorithm's training numerics, part of a run's footing: bumped exactly when a change
    # moves its training's digits (tests/test_footing.py holds them), so runs before and after are told apart.
    numerics: ClassVar[int] = 1
    # Capabilities: a config asking for one it lacks is refused at start, naming the key (`check`).
    centralised: ClassVar[bool] = True  # its critics see every predator (algo.centralised must agree)
    commands: ClassVar[bool] = True  # its leader can send the discrete command (a COM reward needs it)
    precisions: ClassVar[tuple[str, ...]] = PRECISIONS
    compiles: ClassVar[bool] = False  # algo.compile=true is served
    # Where the actors sit in a seed's state: `state[actor_state]`, keys starting with `actor_prefix`.
    actor_state: ClassVar[str]
    actor_prefix: ClassVar[str] = ""
    counters: ClassVar[tuple[str, ...]] = ()  # plain attributes a seed's state also keeps (one for all seeds)
    learns: ClassVar[LearningCheck | None] = None  # its own small budget on which it must beat random play
    compiled: bool = False  # the loss runs through torch.compile: other digits than eager, so part of the footing

    policy: TensorDictModuleBase
    generators: list[torch.Generator]
    networks: dict[str, nn.Module]
    optimizers: dict[str, torch.optim.Optimizer]

    def __init__(self, cfg: DictConfig, env: LeaderFollowerEnv, seeds: list[int]) -> None:
        self.check(cfg, env.commands)
        self.cfg, self.seeds, self.device = cfg, seeds, env.device
        self.bf16 = cfg.precision == "bf16"  # a plain flag: `autocast` may run inside a compiled graph
        self.init = weight_generators(seeds)

    # ------------------------------------------------------------------ what an algorithm provides

    @abstractmethod
    def update(self, batch: TensorDictBase) -> TensorDictBase | None:
        """Learn from `batch`; the losses. Off-policy: one update of every seed from a sample [S, batch] of
        its buffer; on-policy: the whole update from the batch just collected, [S * games, steps]."""

    @abstractmethod
    def scalars(self, losses: TensorDictBase) -> dict[str, list[float]]:
        """Metric name -> one value per seed, from an update's losses."""

    @classmethod
    @abstractmethod
    def actors(cls, cfg: DictConfig, env: LeaderFollowerEnv, init: list[torch.Generator]) -> nn.Module:
        """Every seed's actors, drawn first from its weight generator (`init`: one a seed)."""

    @classmethod
    @abstractmethod
    def play(
        cls, actors: nn.Module, cfg: DictConfig, env: LeaderFollowerEnv, generators: list[torch.Generator]
    ) -> TensorDictModuleBase:
        """The policy of `actors`: exploring with `generators` (one a seed), greedy under DETERMINISTIC."""

    @classmethod
    def update_cost(cls, cfg: DictConfig, env: LeaderFollowerEnv, rows: int) -> dict[str, Any]:
        """What `lf-bench train` measures an update against, with `rows` transitions a seed in each matmul (an
        off-policy batch, an on-policy minibatch): its matmul FLOPs for one seed ("flops"; on-policy, the whole
        update's) and the (batch, m, k, n) of its forward matmuls for S seeds ("shapes": a function of S)."""
        return {}

    # ------------------------------------------------------------------ what the base class does

    @classmethod
    def check(cls, cfg: DictConfig, commands: bool) -> None:
        """Refuse, before any work, a config this algorithm cannot serve, naming the key."""
        if cfg.precision not in cls.precisions:
            raise ValueError(f"algo.precision={cfg.precision!r} is not allowed: one of {cls.precisions}")
        if cfg.centralised != cls.centralised:
            same = cfg.centralised
            twin = next((n for n, a in ALGORITHMS.items() if a.schema is cls.schema and a.centralised == same), None)
            raise ValueError(
                f"algo.centralised={cfg.centralised} contradicts algo.name={cls.name}"
                + (f": algo={twin} is that algorithm" if twin else "")
            )
        if cfg.get("compile", False) and not cls.compiles:
            raise ValueError(f"algo.compile=true is not served by algo={cls.name}")
        if commands and not cls.commands:
            raise ValueError(f"algo={cls.name} cannot send the leader's command: choose a non-COM reward")
        if len(cfg.hidden) < 1 or any(h < 1 for h in cfg.hidden):
            raise ValueError(f"algo.hidden={list(cfg.hidden)!r} is not allowed: one or more positive widths")

    def learning_generators(self) -> list[torch.Generator]:
        """Each seed's generator for everything random in learning, on the env's device, seeded from its weight
        generator once the networks are drawn: so a seed's numbers do not depend on its peers."""
        return [
            torch.Generator(device=self.device).manual_seed(int(torch.randint(2**62, (), generator=g)))
            for g in self.init
        ]

    def autocast(self) -> contextlib.AbstractContextManager:
        """bf16 autocast of the matmuls with `algo.precision=bf16`, on the env's device type; else nothing."""
        return torch.autocast(self.device.type, dtype=torch.bfloat16, enabled=self.bf16)

    def optimizer_step(self, loss: torch.Tensor, clip: list[tuple[list[torch.Tensor], float, bool]]) -> None:
        """One step of every optimizer from `loss` (a sum of separate terms, so each seed and network gets its own
        gradient): zeroed, one backward, each (params, max_norm, per_tensor) clipped per agent, stepped."""
        for opt in self.optimizers.values():
            opt.zero_grad(set_to_none=True)
        loss.backward()
        for params, max_norm, per_tensor in clip:
            clip_grad_norm_per_agent(params, max_norm, per_tensor)
        for opt in self.optimizers.values():
            opt.step()

    def state(self, m: int) -> dict[str, Any]:
        """Seed m's learning state (weights, optimizer moments, counters), as a run of seed m alone holds it."""
        M = len(self.seeds)
        out: dict[str, Any] = {k: seed_slice(net.state_dict(), m, M) for k, net in self.networks.items()}
        out.update({k: seed_optimizer(opt.state_dict(), m, M) for k, opt in self.optimizers.items()})
        out.update({k: getattr(self, k) for k in self.counters})
        return out

    def load_states(self, states: list[dict[str, Any]]) -> None:
        """Load every seed's state (`state`'s output, one per seed, in order)."""
        for k, net in self.networks.items():
            net.load_state_dict(stack_seeds([s[k] for s in states]))
        for k, opt in self.optimizers.items():
            opt.load_state_dict(stack_optimizers([s[k] for s in states]))
        for k in self.counters:
            setattr(self, k, states[0][k])

    @classmethod
    def actor_weights(cls, state: dict[str, Any]) -> dict[str, torch.Tensor]:
        """The actors' weights within a seed's state (`state(m)`, as a checkpoint holds it): a policy file's."""
        return {k: v for k, v in state[cls.actor_state].items() if k.startswith(cls.actor_prefix)}

    @classmethod
    def team(cls, cfg: DictConfig, env: LeaderFollowerEnv, seeds: list[int]) -> Team:
        """The actors of `seeds` alone, with the weights a run of them starts from, and their policy (its
        exploring noise from generators seeded with the seeds; greedy play draws none)."""
        actors = cls.actors(cfg, env, weight_generators(seeds))
        noise = [torch.Generator(device=env.device).manual_seed(s) for s in seeds]
        return Team(cls.play(actors, cfg, env, noise), actors, cls.actor_prefix)


class OffPolicy(Algorithm):
    """Transitions go to one replay buffer a seed (`stored_keys` of each), and an update runs every
    `algo.frames_per_update` collected frames once `algo.learning_starts` are in."""

    off_policy: ClassVar[bool] = True
    schema: ClassVar[type[AlgorithmConfig]] = OffPolicyConfig

    @staticmethod
    def stored_keys(env: LeaderFollowerEnv) -> list:
        """What a transition keeps: observations, actions, next observations, rewards and `terminated`."""
        obs = [(g, "observation") for g in ("leader", "followers")]
        keys = [*obs, *env.action_keys, *(("next", *k) for k in obs), *(("next", *k) for k in env.reward_keys)]
        return [*keys, ("next", "terminated")]


class OnPolicy(Algorithm):
    """Each collected batch is learned from (`algo.epochs` passes in `algo.minibatches`), then dropped."""

    off_policy: ClassVar[bool] = False
    schema: ClassVar[type[AlgorithmConfig]] = OnPolicyConfig


def make_algorithm(cfg: DictConfig, env: LeaderFollowerEnv, seeds: list[int]) -> Algorithm:
    """The algorithm `cfg.name` names, built for `seeds` over `env`; an unknown name is refused naming the key."""
    return algorithm_class(cfg.name)(cfg, env, seeds)


def algorithm_class(name: str) -> type[Algorithm]:
    """The registered algorithm `name`; an unknown one is refused naming the key."""
    if name not in ALGORITHMS:
        raise ValueError(f"algo.name={name!r} is not allowed: one of {tuple(sorted(ALGORITHMS))}")
    return ALGORITHMS[name]
