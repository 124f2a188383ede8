"""A tiny run for tests: the config overrides, the composed config, and a run's metrics rows."""

import csv
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir

from lf_torchrl.algorithms import ALGORITHMS
from lf_torchrl.config import CONF_DIR, register_configs

# Smaller still than experiment=smoke: 8 batches of 4 games x 25 steps, updates from the third batch.
TINY_BUDGET = [
    "experiment=smoke",
    "experiment.episodes=16",
    "experiment.num_envs=4",
    "experiment.eval_every_episodes=8",
    "experiment.eval_games=4",
    "experiment.checkpoint_every_episodes=4",
    "algo.hidden=[16,16]",
    "logger=none",
]
# An algorithm's own keys, by its typed contract: an off-policy one's sampling, an on-policy one's batch handling.
TINY = [*TINY_BUDGET, "algo.batch_size=32", "algo.learning_starts=200"]  # off-policy (MADDPG, the default algo)
TINY_PPO = [*TINY_BUDGET, "algo.epochs=2", "algo.minibatches=2"]  # on-policy


def tiny_cfg(*overrides: str):
    """The real config, composed through Hydra, with TINY's budget and `overrides` (TINY_PPO's where `algo=`
    names an on-policy algorithm)."""
    names = [o.removeprefix("algo=") for o in overrides if o.startswith("algo=")]
    on_policy = bool(names) and not ALGORITHMS[names[-1]].off_policy
    register_configs()  # the schemas the YAML files extend (lf_torchrl.training.loop registers them on import)
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(config_name="config", overrides=[*(TINY_PPO if on_policy else TINY), *overrides])


def metric_rows(run_dir: Path) -> list[dict]:
    """metrics.csv's rows without the wall-clock columns (what two equal runs share to the digit)."""
    with (run_dir / "metrics.csv").open() as f:
        return [{k: v for k, v in row.items() if k not in ("wall_s", "frames_per_s")} for row in csv.DictReader(f)]


def assert_reordered(a: dict, b: dict, lr: float) -> None:
    """Two runs' weights equal up to float reordering: nearly every element to 1e-6 and none apart by more than an
    Adam step (`lr`). A ReLU whose pre-activation sits at ~0 can open on one sample under one summation order and
    stay shut under another; that moves its unit's weights by up to about a step (seen: one unit of a tiny MAPPO
    actor, 13 of ~1,700 elements, 3e-5 apart). Another seed's weights differ in every element."""
    assert a.keys() == b.keys()
    diffs = torch.cat([(a[k] - b[k]).abs().flatten() for k in b])
    assert diffs.max() <= lr, f"{diffs.max():.2e} apart: more than an Adam step ({lr})"
    assert (diffs > 1e-6).float().mean() <= 0.05, f"{int((diffs > 1e-6).sum())} of {diffs.numel()} elements apart"
