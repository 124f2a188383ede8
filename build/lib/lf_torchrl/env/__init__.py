"""The Leader-Follower game: config, physics, prey, rewards, the TorchRL env and its PettingZoo view."""

from lf_torchrl.env.config import CurriculumConfig, EnvConfig, RewardConfig, reward_case
from lf_torchrl.env.leader_follower import COMMANDS, LeaderFollowerEnv

__all__ = ["COMMANDS", "CurriculumConfig", "EnvConfig", "LeaderFollowerEnv", "RewardConfig", "reward_case"]
