"""Typed configuration of the Leader-Follower game (docs/spec.md#the-game-4): every choice is a key here.

The dataclasses are Hydra structured-config schemas (registered in `lf_torchrl.config`); the
values a user picks live in `conf/env/`, `conf/reward/` and `conf/curriculum/` (`reward_case` reads a
reward setting's values from its YAML file: the one place they are written). Every check runs in
`__post_init__`, so a bad value raises when the config is built, naming the key and what is allowed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

CONF_DIR = Path(__file__).resolve().parents[1] / "conf"  # the config groups' YAML files (Hydra's config dir)
INTEGRATORS = ("mpe", "mpe2")
MAX_FOLLOWERS = 8


def _require(ok: bool, key: str, value: Any, allowed: str) -> None:
    if not ok:
        raise ValueError(f"{key}={value!r} is not allowed: {allowed}")


def _positive(key: str, value: float) -> None:
    _require(math.isfinite(value) and value > 0, key, value, "must be a finite number > 0")


def _non_negative(key: str, value: float) -> None:
    _require(math.isfinite(value) and value >= 0, key, value, "must be a finite number >= 0")


@dataclass
class BodyConfig:
    """One kind of disc: size (radius), accel (action sensitivity), max_speed, mass."""

    size: float = 0.075
    accel: float = 3.0
    max_speed: float = 1.0
    mass: float = 1.0

    def check(self, prefix: str) -> None:
        for name in ("size", "accel", "max_speed", "mass"):
            _positive(f"{prefix}.{name}", getattr(self, name))


@dataclass
class PreyConfig(BodyConfig):
    """The scripted prey (docs/spec.md#the-prey): faster than any predator, escapes over nine waypoints."""

    size: float = 0.05
    accel: float = 4.0
    max_speed: float = 1.3
    waypoint_offset: float = 0.5  # candidate points are {-d, 0, d}^2
    arrive_radius: float = 0.05  # no push within this distance of the chosen point

    def check(self, prefix: str) -> None:
        super().check(prefix)
        _non_negative(f"{prefix}.waypoint_offset", self.waypoint_offset)
        _non_negative(f"{prefix}.arrive_radius", self.arrive_radius)


@dataclass
class PhysicsConfig:
    """MPE `core.py` constants, with the paper's names."""

    dt: float = 0.1
    damping: float = 0.25
    contact_force: float = 100.0
    contact_margin: float = 0.001  # k of the softplus contact
    integrator: str = "mpe"  # "mpe": velocity first (original MPE); "mpe2": position first

    def check(self, prefix: str) -> None:
        _positive(f"{prefix}.dt", self.dt)
        _require(0 <= self.damping < 1, f"{prefix}.damping", self.damping, "must be in [0, 1)")
        _non_negative(f"{prefix}.contact_force", self.contact_force)
        _positive(f"{prefix}.contact_margin", self.contact_margin)
        _require(self.integrator in INTEGRATORS, f"{prefix}.integrator", self.integrator, f"one of {INTEGRATORS}")


@dataclass
class CaptureConfig:
    """What happens after a capture: MPE touch counting (default) or the prey jumps elsewhere."""

    respawn: bool = False


@dataclass
class EnvConfig:
    """The game: bodies, field, observation and command settings (docs/spec.md#the-game-3)."""

    n_followers: int = 3
    max_steps: int = 50  # episodes end by truncation only
    init_range: float = 1.0  # agents start uniform in [-init_range, init_range]^2
    view_radius: float = 0.5  # followers see the prey only within this distance (strict <)
    follower_sees_leader: bool = False  # Table I lists no leader position for followers
    comm_force: float = 0.3  # magnitude of the command's push on each follower
    num_obstacles: int = 0
    obstacle_size: float = 0.2
    predator: BodyConfig = field(default_factory=BodyConfig)
    prey: PreyConfig = field(default_factory=PreyConfig)
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    capture: CaptureConfig = field(default_factory=CaptureConfig)

    def __post_init__(self) -> None:
        self.check()

    def check(self, prefix: str = "env") -> None:
        _require(
            isinstance(self.n_followers, int)
            and not isinstance(self.n_followers, bool)
            and 1 <= self.n_followers <= MAX_FOLLOWERS,
            f"{prefix}.n_followers",
            self.n_followers,
            f"an integer from 1 to {MAX_FOLLOWERS}",
        )
        _require(
            isinstance(self.max_steps, int) and self.max_steps >= 1,
            f"{prefix}.max_steps",
            self.max_steps,
            "an integer >= 1",
        )
        _positive(f"{prefix}.init_range", self.init_range)
        _non_negative(f"{prefix}.view_radius", self.view_radius)
        _non_negative(f"{prefix}.comm_force", self.comm_force)
        _require(
            isinstance(self.num_obstacles, int) and self.num_obstacles >= 0,
            f"{prefix}.num_obstacles",
            self.num_obstacles,
            "an integer >= 0",
        )
        _positive(f"{prefix}.obstacle_size", self.obstacle_size)
        self.predator.check(f"{prefix}.predator")
        self.prey.check(f"{prefix}.prey")
        self.physics.check(f"{prefix}.physics")


@dataclass
class RewardConfig:
    """Capture payments r_a of paper Table III and the boundary penalty P(x, y) of eq. 11."""

    name: str = "case1"
    leader_self: float = 5.0  # leader, when the leader captures
    leader_follower: float = 5.0  # leader, for each follower that captures
    follower_self: float = 5.0  # follower, when it captures
    follower_leader: float = 5.0  # follower, when the leader captures
    follower_other: float = 5.0  # follower, for each other follower that captures
    commands: bool = True  # the leader sends commands (False: the non-COM setting)
    penalty_weight: float = 10.0  # w of P(x, y)
    penalty_bound: float = 0.9  # P is zero while |x|, |y| < bound

    def __post_init__(self) -> None:
        self.check()

    def check(self, prefix: str = "reward") -> None:
        for name in ("leader_self", "leader_follower", "follower_self", "follower_leader", "follower_other"):
            value = getattr(self, name)
            _require(math.isfinite(value), f"{prefix}.{name}", value, "must be a finite number")
        _non_negative(f"{prefix}.penalty_weight", self.penalty_weight)
        _positive(f"{prefix}.penalty_bound", self.penalty_bound)


def reward_case(name: str) -> RewardConfig:
    """The reward setting called `name` (case1, case2, case3, noncom: paper Table III), as its
    `conf/reward/<name>.yaml` gives it."""
    path = CONF_DIR / "reward" / f"{name}.yaml"
    if not path.parent.is_dir():  # the package was installed without its data files
        raise FileNotFoundError(
            f"{path.parent}: no reward settings there; reinstall lf-torchrl (pip install lf-torchrl)"
        )
    if not path.is_file():
        cases = sorted(p.stem for p in path.parent.glob("*.yaml"))
        raise ValueError(f"reward={name!r} is not a reward case: one of {cases}")
    values = OmegaConf.load(path)
    values.pop("defaults", None)  # the schema it extends: RewardConfig itself
    return to_config(RewardConfig, values, "reward")


@dataclass
class CurriculumConfig:
    """Paper V-B: for the first `episodes` episodes (counted over the batch) the prey seeks predators."""

    episodes: int = 5000  # 0 turns the curriculum off

    def __post_init__(self) -> None:
        self.check()

    def check(self, prefix: str = "curriculum") -> None:
        _require(
            isinstance(self.episodes, int) and not isinstance(self.episodes, bool) and self.episodes >= 0,
            f"{prefix}.episodes",
            self.episodes,
            "an integer >= 0",
        )


def to_config(cls: type, value: Any, key: str) -> Any:
    """Build a checked `cls` from an instance, a mapping (dict or OmegaConf node) or None.

    OmegaConf does the key and type checking; its errors are re-raised naming the full key.
    """
    if value is None:
        return cls()
    if isinstance(value, cls):
        value.check(key)
        return value
    if not isinstance(value, Mapping | DictConfig):
        raise ValueError(f"{key}={value!r} is not allowed: a {cls.__name__}, a mapping of its keys, or None")
    try:
        merged = OmegaConf.merge(OmegaConf.structured(cls), value)
    except OmegaConfBaseException as err:
        where = f"{key}.{err.full_key}" if getattr(err, "full_key", None) else key
        raise ValueError(f"{where}: {str(err.msg).splitlines()[0]}") from None
    return OmegaConf.to_object(merged)
