"""lf-torchrl: the Leader-Follower predator-prey study of Tanda et al. (2019) on TorchRL.

Importing the package defines things and does nothing else; the `lf-*` commands tune their own process
(`lf_torchrl.runtime`).
"""

__all__ = ["COMMANDS", "LeaderFollowerEnv"]


def __getattr__(name: str):
    """The env on first use, so that a tool that needs no torch (`lf-report`) starts without importing it."""
    if name in __all__:
        from lf_torchrl import env

        return getattr(env, name)
    raise AttributeError(f"module 'lf_torchrl' has no attribute {name!r}")
