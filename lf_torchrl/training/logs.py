"""What a run writes as it learns: its metrics.csv, and TorchRL's logger (csv, tensorboard, wandb) with
the in-training evaluation's scalars and, where the logger shows them, videos."""

from __future__ import annotations

import csv
import importlib
import os
from pathlib import Path

from omegaconf import DictConfig
from tensordict.nn import TensorDictModuleBase

from lf_torchrl.env.leader_follower import LeaderFollowerEnv


class MetricsCSV:
    """The run's metrics.csv: one row per batch, every metric a column.

    TorchRL's CSV logger (kept beside it) writes one file per metric; reports want one table.
    """

    def __init__(self, path: Path, rows: list[dict]) -> None:
        self.path, self.rows = path, rows
        self._rewrite()

    def append(self, row: dict) -> None:
        self.rows.append(row)
        self._rewrite()

    def _rewrite(self) -> None:
        if not self.rows:
            return
        columns = list(dict.fromkeys(k for row in self.rows for k in row))
        tmp = self.path.with_suffix(".tmp")
        with tmp.open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=columns)
            writer.writeheader()
            writer.writerows(self.rows)
        tmp.replace(self.path)


LOGGERS = ("csv", "tensorboard", "wandb", "none")
VIDEO_LOGGERS = ("tensorboard", "wandb")  # TorchRL loggers whose log_video shows a video (csv would dump tensors)


def torchrl_logger(cfg: DictConfig, run_dir: Path):
    """TorchRL's logger for `logger.backend`; a missing package is named with the extra that brings it."""
    backend = cfg.logger.backend
    if backend not in LOGGERS:
        raise ValueError(f"logger.backend={backend!r} is not allowed: one of {LOGGERS}")
    if backend == "none":
        return None
    from torchrl.record.loggers import get_logger

    kwargs = {"project": cfg.logger.project} if backend == "wandb" else {}
    if not isinstance(cfg.logger.video_games, int) or cfg.logger.video_games < 0:
        raise ValueError(f"logger.video_games={cfg.logger.video_games!r} is not allowed: a count of games, 0 for none")
    try:
        if backend in VIDEO_LOGGERS and cfg.logger.video_games:  # both encode videos with moviepy: checked now
            for driver in ("SDL_AUDIODRIVER", "SDL_VIDEODRIVER"):  # moviepy 1 starts pygame where it is installed
                os.environ.setdefault(driver, "dummy")  # headless: no sound card or screen errors in the log
            # torch's add_video needs moviepy 1's moviepy.editor (with moviepy 2 it logs nothing, silently)
            importlib.import_module("moviepy.editor" if backend == "tensorboard" else "moviepy")
        return get_logger(backend, logger_name=str(run_dir), experiment_name="torchrl_logs", **kwargs)
    except ImportError as err:
        raise ImportError(f"logger={backend} needs its package: pip install -e '.[{backend}]' ({err})") from None


def log_eval_videos(
    cfg: DictConfig, loggers: list, policy: TensorDictModuleBase, env: LeaderFollowerEnv, seed: int, step: int
) -> None:
    """Each seed's first `logger.video_games` greedy games of the evaluation env, to its logger (tag
    `eval/episodes`), where the backend shows videos."""
    if cfg.logger.backend not in VIDEO_LOGGERS or not cfg.logger.video_games:
        return
    from lf_torchrl.evaluation.video import per_seed_videos

    for logger, clip in zip(loggers, per_seed_videos(policy, env, seed, cfg.logger.video_games), strict=True):
        logger.log_video("eval/episodes", clip, step=step, fps=10)
