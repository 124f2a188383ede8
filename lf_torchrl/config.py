"""The run's typed config: Hydra ConfigStore schemas over the game's dataclasses.

`conf/` holds the values; the schemas here make Hydra itself refuse an unknown group option
(`reward=case9`), key (`env.view_radiu=0.3`) or type (`env.n_followers=many`) before anything runs.
Value checks (a negative radius, zero followers) run when the env is built from the config.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig

from lf_torchrl.env.config import CurriculumConfig, EnvConfig, RewardConfig
from lf_torchrl.env.leader_follower import LeaderFollowerEnv

CONF_DIR = Path(__file__).resolve().parent.parent / "conf"


@dataclass
class Config:
    """Top level of `conf/config.yaml`."""

    env: EnvConfig = MISSING
    reward: RewardConfig = MISSING
    curriculum: CurriculumConfig = MISSING
    seed: int = 0
    device: str = "cpu"  # any torch device: "cpu", "cuda", "cuda:1"
    num_envs: int = 64  # games stepped together in one tensor batch
    compile_env: bool = False  # torch.compile the env's step kernel


def register_configs() -> None:
    """Put the schemas in Hydra's ConfigStore; the YAML files in `conf/` extend them."""
    cs = ConfigStore.instance()
    cs.store(name="config_schema", node=Config)
    cs.store(group="env", name="env_schema", node=EnvConfig)
    cs.store(group="reward", name="reward_schema", node=RewardConfig)
    cs.store(group="curriculum", name="curriculum_schema", node=CurriculumConfig)


def make_env(cfg: DictConfig, num_envs: int | None = None, **overrides: Any) -> LeaderFollowerEnv:
    """The env a composed config describes; `num_envs` and env kwargs may be overridden."""
    kwargs = {
        "num_envs": cfg.num_envs if num_envs is None else num_envs,
        "device": cfg.device,
        "seed": cfg.seed,
        "compile_kernel": cfg.compile_env,
    }
    return LeaderFollowerEnv(cfg.env, cfg.reward, cfg.curriculum, **{**kwargs, **overrides})
