"""lf-torchrl: the Leader-Follower predator-prey study of Tanda et al. (2019) on TorchRL."""

from lf_torchrl.mkl import use_mkl_kernels

use_mkl_kernels()  # on an AMD CPU, MKL's own fp32 kernels: only before torch loads (lf_torchrl/mkl.py)

__all__ = ["COMMANDS", "LeaderFollowerEnv"]


def __getattr__(name: str):
    """The env on first use, so that a tool that needs no torch (`lf-report`) starts without importing it."""
    if name in __all__:
        from lf_torchrl import env

        return getattr(env, name)
    raise AttributeError(f"module 'lf_torchrl' has no attribute {name!r}")
