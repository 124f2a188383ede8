"""`lf-train`: one MADDPG run of the Leader-Follower game (Hydra entry point).

    lf-train                                            # case1, seed 0, the paper's 45,000 episodes
    lf-train reward=case2 seed=3 experiment=smoke       # seconds
    lf-train -m reward=case1,case2,case3,noncom seed='range(10)'   # the paper's grid
    lf-train resume=outputs/runs/<run dir>              # continue a stopped run

The loop reads like the algorithm: collect a batch with the exploring policy, put it in the replay
buffer, then run every update that is due (one per `algo.frames_per_update` transitions once
`algo.learning_starts` are in), soft-updating the targets after each.
"""

from __future__ import annotations

import copy
import csv
import json
import random
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import hydra
import numpy as np
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf
from tensordict import TensorDictBase
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.objectives import SoftUpdate
from tqdm import tqdm

from lf_torchrl import checkpoint
from lf_torchrl.agents.maddpg import MADDPGLoss, clip_grad_norm_per_agent
from lf_torchrl.agents.models import Actors, Critics, JointLayout, Policy
from lf_torchrl.config import CONF_DIR, make_env, register_configs, resolve_defaults, saved_config
from lf_torchrl.env.leader_follower import LeaderFollowerEnv
from lf_torchrl.evaluate import capture_stats

TRAIN_EVAL_SEED = 1_000_003  # the in-training evaluation replays the same games every time
SHAPING_SECTIONS = ("env", "reward", "curriculum", "algo", "experiment", "seed")  # a resumed run must match these
PER_PROCESS = ("experiment.stop_after_batches",)  # ... except these, which belong to one process
EVAL_COLUMNS = (
    "captures_per_episode",
    "leader_captures_per_episode",
    "follower_captures_per_episode",
    "follower_sees_prey",
)


@dataclass
class Parts:
    """Everything a run is built from; `build` makes it from a config."""

    env: LeaderFollowerEnv
    eval_env: LeaderFollowerEnv
    policy: Policy
    loss: MADDPGLoss
    actor_opt: torch.optim.Optimizer
    critic_opt: torch.optim.Optimizer
    target_updater: SoftUpdate
    buffer: TensorDictReplayBuffer
    stored_keys: list


def seed_everything(seed: int) -> None:
    """Python, NumPy and torch generators (the env has its own, seeded from the config too)."""
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def build(cfg: DictConfig) -> Parts:
    """Env, models, loss, optimizers, target updater and replay buffer for `cfg`."""
    if cfg.threads > 0:
        torch.set_num_threads(cfg.threads)
    seed_everything(cfg.seed)
    env = make_env(cfg)
    eval_env = LeaderFollowerEnv(
        cfg.env, cfg.reward, 0, num_envs=cfg.experiment.eval_games, device=cfg.device, seed=TRAIN_EVAL_SEED
    )
    algo = cfg.algo
    layout = JointLayout.of(env)
    hidden = tuple(algo.hidden)
    actors = Actors(layout, hidden, algo.share_follower_params).to(env.device)
    critics = Critics(layout, hidden, algo.centralised, algo.share_follower_params).to(env.device)
    policy = Policy(actors, env.commands, algo.noise_std, algo.gumbel_tau)
    loss = MADDPGLoss(
        actors,
        critics,
        centralised=algo.centralised,
        gamma=algo.gamma,
        actor_reg=algo.actor_reg,
        gumbel_tau=algo.gumbel_tau,
    )
    actor_opt = torch.optim.Adam(loss.actor_parameters(), lr=algo.lr_actor, fused=True)
    critic_opt = torch.optim.Adam(loss.critic_parameters(), lr=algo.lr_critic, fused=True)
    buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(algo.buffer_size, device=env.device))
    obs = [(g, "observation") for g in ("leader", "followers")]
    stored = [*obs, *env.action_keys, *(("next", *k) for k in obs), *(("next", *k) for k in env.reward_keys)]
    stored.append(("next", "terminated"))
    return Parts(env, eval_env, policy, loss, actor_opt, critic_opt, SoftUpdate(loss, tau=algo.tau), buffer, stored)


def update(parts: Parts, sample: TensorDictBase, grad_clip: float, per_tensor: bool = False) -> TensorDictBase:
    """One MADDPG update of every agent's critic and actor, then the soft target update."""
    losses = parts.loss(sample)
    parts.actor_opt.zero_grad(set_to_none=True)
    parts.critic_opt.zero_grad(set_to_none=True)
    # The actor loss sees detached critic params, so one backward gives each optimizer its own gradients.
    (losses["loss_critic"] + losses["loss_actor"]).backward()
    clip_grad_norm_per_agent(parts.loss.critic_parameters(), grad_clip, per_tensor)
    clip_grad_norm_per_agent(parts.loss.actor_parameters(), grad_clip, per_tensor)
    parts.critic_opt.step()
    parts.actor_opt.step()
    parts.target_updater.step()
    return losses


@dataclass
class Progress:
    frames: int = 0
    updates: int = 0  # updates run
    skipped_updates: int = 0  # updates due while a resumed run refilled an unsaved buffer
    batches: int = 0
    wall_s: float = 0.0


def _rng_state() -> dict[str, Any]:
    state = {"torch": torch.get_rng_state(), "numpy": np.random.get_state(), "python": random.getstate()}
    if torch.cuda.is_available():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def _set_rng_state(state: dict[str, Any]) -> None:
    torch.set_rng_state(state["torch"])
    np.random.set_state(state["numpy"])
    random.setstate(state["python"])
    if "cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])


def save_checkpoint(path: Path, cfg: DictConfig, parts: Parts, progress: Progress, rows: list[dict]) -> None:
    payload = {
        "config": OmegaConf.to_container(cfg, resolve=True),
        "progress": vars(progress),
        "loss": parts.loss.state_dict(),
        "actor_opt": parts.actor_opt.state_dict(),
        "critic_opt": parts.critic_opt.state_dict(),
        "env": parts.env.game_state(),
        "rng": _rng_state(),
        "metrics": rows,
    }
    if cfg.experiment.save_buffer:
        payload["buffer"] = parts.buffer.state_dict()
    checkpoint.save(path, payload)


def restore(path: Path, payload: dict, cfg: DictConfig, parts: Parts) -> tuple[Progress, list[dict]]:
    """Load a checkpoint into freshly built parts; refuse one from another game or algorithm."""
    current = OmegaConf.to_container(cfg, resolve=True)
    checkpoint.check_compatible(path, payload["config"], current, SHAPING_SECTIONS, PER_PROCESS)
    try:
        parts.loss.load_state_dict(payload["loss"])
        parts.actor_opt.load_state_dict(payload["actor_opt"])
        parts.critic_opt.load_state_dict(payload["critic_opt"])
    except (RuntimeError, KeyError, ValueError) as err:
        raise checkpoint.CheckpointError(f"{path}: weights do not fit this run's models ({err})") from None
    if "buffer" in payload:
        parts.buffer.load_state_dict(_to_device(payload["buffer"], parts.env.device))
    else:
        print(
            f"[lf-train] {path} has no replay buffer (experiment.save_buffer=false): refilling "
            f"{cfg.algo.learning_starts} transitions before updates resume; the run will not be bit-identical",
            file=sys.stderr,
        )
    return Progress(**payload["progress"]), list(payload["metrics"])


def _to_device(state: Any, device: torch.device) -> Any:
    """A nested state dict with every tensor moved to `device` (checkpoints load on the CPU)."""
    if isinstance(state, torch.Tensor | TensorDictBase):
        return state.to(device)
    if isinstance(state, dict):  # a shallow copy keeps the type and what TensorDict notes on it (batch size)
        out = copy.copy(state)
        for k, v in state.items():
            out[k] = _to_device(v, device)
        return out
    if isinstance(state, list | tuple):
        return type(state)(_to_device(v, device) for v in state)
    return state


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


def _torchrl_logger(cfg: DictConfig, run_dir: Path):
    """TorchRL's logger for `logger.backend`; a missing package is named with the extra that brings it."""
    backend = cfg.logger.backend
    if backend not in LOGGERS:
        raise ValueError(f"logger.backend={backend!r} is not allowed: one of {LOGGERS}")
    if backend == "none":
        return None
    from torchrl.record.loggers import get_logger

    kwargs = {"project": cfg.logger.project} if backend == "wandb" else {}
    try:
        return get_logger(backend, logger_name=str(run_dir), experiment_name="torchrl_logs", **kwargs)
    except ImportError as err:
        raise ImportError(f"logger={backend} needs its package: pip install -e '.[{backend}]' ({err})") from None


def train(cfg: DictConfig, run_dir: Path, resume_from: dict | None = None) -> dict | None:
    """Run (or continue) training into `run_dir`; returns the summary, or None if stopped early."""
    resolve_defaults(cfg)
    run_dir.mkdir(parents=True, exist_ok=True)
    logger = _torchrl_logger(cfg, run_dir)  # first: a bad logger setting fails before any work
    parts = build(cfg)
    exp, algo = cfg.experiment, cfg.algo
    ckpt_path = run_dir / checkpoint.CHECKPOINT
    progress, rows = Progress(), []
    if resume_from is not None:
        progress, rows = restore(ckpt_path, resume_from, cfg, parts)
    (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))  # only once the run is accepted
    max_steps = parts.env.cfg.max_steps
    total_frames = exp.episodes * max_steps
    frames_per_batch = exp.num_envs * exp.steps_per_batch
    if total_frames % frames_per_batch:
        raise ValueError(
            f"experiment.episodes * env.max_steps = {total_frames} frames is not a whole number of batches of "
            f"experiment.num_envs * experiment.steps_per_batch = {frames_per_batch}"
        )
    collector = Collector(
        parts.env,
        parts.policy,
        frames_per_batch=frames_per_batch,
        total_frames=total_frames - progress.frames,
        device=cfg.device,
        track_traj_ids=False,
        auto_register_policy_transforms=False,
    )
    if resume_from is not None:
        parts.env.load_game_state(resume_from["env"])
        collector._carrier = parts.env.observe()  # TorchRL's collector cannot restore its carrier (the live obs)
        _set_rng_state(resume_from["rng"])
    metrics = MetricsCSV(run_dir / "metrics.csv", rows)

    eval_every, ckpt_every = exp.eval_every_episodes, max(exp.checkpoint_every_episodes, 1)
    bar = tqdm(total=exp.episodes, initial=progress.frames // max_steps, unit="ep", file=sys.stderr, dynamic_ncols=True)
    start = time.perf_counter() - progress.wall_s
    timers = {"collect": 0.0, "update": 0.0}
    tick = time.perf_counter()
    for batches_here, batch in enumerate(collector, start=1):
        timers["collect"] += time.perf_counter() - tick
        parts.buffer.extend(batch.select(*parts.stored_keys).reshape(-1))
        before = progress.frames // max_steps
        progress.frames += batch.numel()
        progress.batches += 1
        episodes = progress.frames // max_steps

        tick = time.perf_counter()
        target = max(0, (progress.frames - algo.learning_starts) // algo.frames_per_update)
        due = target - progress.updates - progress.skipped_updates
        if due > 0 and len(parts.buffer) < algo.learning_starts:  # resumed without a buffer: refill first
            progress.skipped_updates += due
            due = 0
        losses = None
        if due > 0:
            # Every update due now draws from the same buffer, so one sampling call serves them all.
            samples = parts.buffer.sample(due * algo.batch_size).reshape(due, algo.batch_size)
            for sample in samples.unbind(0):
                losses = update(parts, sample, algo.grad_clip, algo.grad_clip_per_tensor)
            progress.updates += due
        timers["update"] += time.perf_counter() - tick

        captured = batch["next", "leader", "captured"].sum() + batch["next", "followers", "captured"].sum()
        progress.wall_s = time.perf_counter() - start
        row = {
            "batch": progress.batches,
            "episodes": episodes,
            "frames": progress.frames,
            "updates": progress.updates,
            "wall_s": round(progress.wall_s, 3),
            "frames_per_s": round(progress.frames / max(progress.wall_s, 1e-9), 1),
            "train_captures_per_episode": captured.item() / (batch.numel() / max_steps),
            "in_curriculum": episodes <= cfg.curriculum.episodes,
        }
        if losses is not None:
            row["loss_critic"] = losses["loss_critic"].item()
            row["loss_actor"] = losses["loss_actor"].item()
            row["q_mean"] = losses["q_mean"].item()
        if eval_every and (episodes // eval_every > before // eval_every or episodes >= exp.episodes):
            stats = capture_stats(parts.policy, parts.eval_env, TRAIN_EVAL_SEED)
            row.update({f"eval_{k}": stats[k] for k in EVAL_COLUMNS})
        metrics.append(row)
        if logger is not None:
            for key, value in row.items():
                logger.log_scalar(key, float(value), step=progress.frames)
        bar.update(episodes - before)
        bar.set_postfix(
            cap_ep=f"{row['train_captures_per_episode']:.2f}",
            Lq=f"{row.get('loss_critic', float('nan')):.3f}",
            fps=f"{row['frames_per_s']:.0f}",
            refresh=False,
        )

        stopping = exp.stop_after_batches and batches_here >= exp.stop_after_batches and episodes < exp.episodes
        if episodes // ckpt_every > before // ckpt_every or episodes >= exp.episodes or stopping:
            save_checkpoint(ckpt_path, cfg, parts, progress, metrics.rows)
        if stopping:
            bar.close()
            collector.shutdown()
            return None
        tick = time.perf_counter()
    bar.close()
    collector.shutdown()

    final = capture_stats(parts.policy, parts.eval_env, TRAIN_EVAL_SEED, episodes=1)
    summary = {
        "episodes": progress.frames // max_steps,
        "frames": progress.frames,
        "updates": progress.updates,
        "wall_s": round(progress.wall_s, 2),
        "time_split_s_this_process": {k: round(v, 2) for k, v in timers.items()},
        "final_eval": final,
        "reward": cfg.reward.name,
        "algo": cfg.algo.name,
        "seed": cfg.seed,
    }
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def run(cfg: DictConfig, run_dir: Path) -> dict | None:
    """Honour `resume`: None starts fresh, "auto" skips a finished run or continues an interrupted one,
    a path continues that run dir with the config stored in it."""
    if cfg.resume not in (None, "auto"):
        run_dir = Path(cfg.resume)
        if (run_dir / "summary.json").is_file():
            print(f"[lf-train] {run_dir} is finished (summary.json); nothing to resume", file=sys.stderr)
            return json.loads((run_dir / "summary.json").read_text())
        payload = checkpoint.load(run_dir / checkpoint.CHECKPOINT)
        saved = saved_config(payload["config"])
        saved.resume = None
        saved.experiment.stop_after_batches = cfg.experiment.stop_after_batches
        return train(saved, run_dir, resume_from=payload)
    if (run_dir / "summary.json").is_file() and cfg.resume == "auto":
        # Skip only a finished run of this very config: a sweep over other keys must not skip into it.
        finished = resolve_defaults(saved_config(OmegaConf.to_container(OmegaConf.load(run_dir / "config.yaml"))))
        current = OmegaConf.to_container(resolve_defaults(cfg.copy()), resolve=True)
        checkpoint.check_compatible(
            run_dir / "config.yaml",
            OmegaConf.to_container(finished, resolve=True),
            current,
            SHAPING_SECTIONS,
            PER_PROCESS,
        )
        print(f"[lf-train] {run_dir} is finished; skipping", file=sys.stderr)
        return json.loads((run_dir / "summary.json").read_text())
    ckpt = run_dir / checkpoint.CHECKPOINT
    if ckpt.is_file():
        if cfg.resume != "auto":
            raise checkpoint.CheckpointError(
                f"{ckpt} exists: pass resume=auto to continue it, or choose another hydra.run.dir"
            )
        return train(cfg, run_dir, resume_from=checkpoint.load(ckpt))
    return train(cfg, run_dir)


register_configs()


@hydra.main(config_path=str(CONF_DIR), config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    run(cfg, Path(HydraConfig.get().runtime.output_dir))


if __name__ == "__main__":
    main()
