"""lf-torchrl: the Leader-Follower predator-prey study of Tanda et al. (2019) on TorchRL."""

from lf_torchrl.env import COMMANDS, LeaderFollowerEnv

__all__ = ["COMMANDS", "LeaderFollowerEnv"]
