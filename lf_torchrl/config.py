"""The run's typed config: Hydra ConfigStore schemas over the game's dataclasses.

`conf/` holds the values; the schemas here make Hydra itself refuse an unknown group option
(`reward=case9`), key (`env.view_radiu=0.3`) or type (`env.n_followers=many`) before anything runs.
Value checks (a negative radius, zero followers) run when the env is built from the config.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, OmegaConf

from lf_torchrl.algorithms import ALGORITHMS
from lf_torchrl.env.config import CONF_DIR, CurriculumConfig, EnvConfig, RewardConfig
from lf_torchrl.env.leader_follower import LeaderFollowerEnv
from lf_torchrl.runtime import RuntimeConfig


@dataclass
class ExperimentConfig:
    """How long and how wide a run is, and how often it evaluates and checkpoints."""

    name: str = "paper"
    episodes: int = 45_000  # training episodes of env.max_steps steps, counted over the batch
    num_envs: int = 100  # games stepped together; 100 games = one update per env step
    steps_per_batch: int = 50  # env steps per collector batch (frames_per_batch = num_envs * this)
    eval_every_episodes: int = 2_500  # short deterministic evaluation during training (0: off)
    eval_games: int = 200  # games (one episode each) of that evaluation
    channel_curves: bool = False  # COM: the channel card's entries of each seed at that evaluation, card_* columns
    checkpoint_every_episodes: int = 5_000
    save_buffer: bool = False  # put the replay buffer in checkpoints (needed for bit-exact resume)
    seeds: int = 1  # seeds seed .. seed + seeds - 1 trained together in one process, each into its own run dir
    stop_after_batches: int = 0  # stop early after this many batches of this process (0: never); tests preemption


@dataclass
class LoggerConfig:
    """A TorchRL logger beside the run's own metrics.csv: csv, tensorboard, wandb, or none."""

    backend: str = "csv"
    project: str = "lf-torchrl"
    # tensorboard and wandb: each in-training evaluation also logs this many of its greedy games of each
    # seed as a video (TorchRL's log_video; needs moviepy, in those extras); 0: none. csv logs no video.
    video_games: int = 1


@dataclass
class ReadingConfig:
    """Which reading of what the paper leaves open (docs/spec.md#readings) the run's keys follow: `conf/reading/`."""

    name: str = "paper"


READINGS_FOR_ONE_REWARD = {"prose_case3": "case3"}  # readings of one Table III cell


@dataclass
class Config:
    """Top level of `conf/config.yaml`."""

    env: EnvConfig = MISSING
    reward: RewardConfig = MISSING
    curriculum: CurriculumConfig = MISSING
    algo: Any = MISSING  # typed by the algorithm's own schema (`Algorithm.schema`), named in conf/algo/<name>.yaml
    experiment: ExperimentConfig = MISSING
    logger: LoggerConfig = MISSING
    reading: ReadingConfig = field(default_factory=ReadingConfig)
    seed: int = 0
    device: str = "cpu"  # any torch device: "cpu", "cuda", "cuda:1"
    compile_env: bool = False  # torch.compile the env's step kernel
    threads: Any = "auto"  # torch intra-op threads: auto (this process's cores, fixed), a count, or follow (threads.py)
    runtime: RuntimeConfig = field(default_factory=RuntimeConfig)  # the command line's process tuning (runtime/)
    resume: str | None = None  # a run dir to continue, or "auto": skip finished runs, resume interrupted ones


def register_configs() -> None:
    """Put the schemas in Hydra's ConfigStore; the YAML files in `conf/` extend them."""
    cs = ConfigStore.instance()
    cs.store(name="config_schema", node=Config)
    cs.store(group="schema", name="env", node=EnvConfig)
    cs.store(group="schema", name="reward", node=RewardConfig)
    cs.store(group="schema", name="curriculum", node=CurriculumConfig)
    for name, algorithm in ALGORITHMS.items():  # schema/maddpg, schema/mappo, ...: one per algorithm
        cs.store(group="schema", name=name, node=algorithm.schema)
    cs.store(group="schema", name="experiment", node=ExperimentConfig)
    cs.store(group="schema", name="logger", node=LoggerConfig)
    resolvers = {
        # Run dirs of a reading other than the paper's sit in a folder named for it: <reading>/<run>.
        "reading_dir": lambda name: "" if name == "paper" else f"{name}/",
        # conf/hydra/launcher/slurm.yaml: CPUs = threads (auto or follow ask for 2); GB for the buffers.
        "slurm_cpus": lambda threads: int(threads) if str(threads).isdigit() and int(threads) > 0 else 2,
        "slurm_mem_gb": lambda seeds, size: 2 + math.ceil(0.913 * int(seeds) * int(size) / 1e6),  # 0.85 GiB / 1e6
        "user_groups": user_groups,  # lf-train --help (conf/config.yaml: hydra.help.template)
    }
    for name, fn in resolvers.items():
        if not OmegaConf.has_resolver(name):
            OmegaConf.register_new_resolver(name, fn)


def user_groups() -> str:
    """The config groups a user picks from, one line each (`algo: iddpg, ippo, maddpg, mappo`), for lf-train
    --help: Hydra's own list also offers the schemas and `algo_experiment`, which config.yaml picks itself."""
    picked_for_the_user = {"hydra", "algo_experiment"}
    groups = sorted(d for d in CONF_DIR.iterdir() if d.is_dir() and d.name not in picked_for_the_user)
    return "\n".join(f"{d.name}: {', '.join(sorted(f.stem for f in d.glob('*.yaml')))}" for d in groups)


def resolve_defaults(cfg: DictConfig) -> DictConfig:
    """Fill the keys whose default depends on others (in place): algo.learning_starts = batch_size * 50.

    Also refuses a reading that does not apply to the run's reward (prose_case3 reads case 3 only).
    """
    reading = cfg.get("reading", {}).get("name", "paper")
    if reading in READINGS_FOR_ONE_REWARD and cfg.reward.name != READINGS_FOR_ONE_REWARD[reading]:
        raise ValueError(
            f"reading={reading} reads reward={READINGS_FOR_ONE_REWARD[reading]} only; got reward={cfg.reward.name}"
        )
    if cfg.algo.get("learning_starts", 0) is None:  # off-policy algorithms
        cfg.algo.learning_starts = 50 * cfg.algo.batch_size
    return cfg


def saved_config(config: dict) -> DictConfig:
    """A config stored in a checkpoint, typed by today's schema (keys added since get their defaults)."""
    name = config.get("algo", {}).get("name", "maddpg")
    if name not in ALGORITHMS:
        raise ValueError(
            f"algo.name={name!r} (a stored config) is not an algorithm of this lf-torchrl: {tuple(ALGORITHMS)}"
        )
    algo = OmegaConf.structured(ALGORITHMS[name].schema)
    return OmegaConf.merge(OmegaConf.structured(Config), {"algo": algo}, config)


def runnable_here(cfg: DictConfig, tool: str) -> DictConfig:
    """A stored run's config with its device kept if this machine has it, else the CPU (said on stderr)."""
    import sys

    import torch

    if str(cfg.device).startswith("cuda") and not torch.cuda.is_available():
        print(f"[{tool}] the run was trained on {cfg.device}; this machine has no CUDA: using the CPU", file=sys.stderr)
        cfg.device = "cpu"
    return cfg


def make_env(cfg: DictConfig, num_envs: int | None = None, **overrides: Any) -> LeaderFollowerEnv:
    """The env a composed config describes; `num_envs` and env kwargs may be overridden."""
    kwargs = {
        "num_envs": cfg.experiment.num_envs if num_envs is None else num_envs,
        "device": cfg.device,
        "seed": cfg.seed,
        "compile_kernel": cfg.compile_env,
    }
    return LeaderFollowerEnv(cfg.env, cfg.reward, cfg.curriculum, **{**kwargs, **overrides})


def seed_config(cfg: DictConfig, seed: int) -> DictConfig:
    """The config of one seed of a population, as a run of that seed alone would have it."""
    one = cfg.copy()
    one.seed, one.experiment.seeds = seed, 1
    return one
