"""`lf-train`: one MADDPG run of the Leader-Follower game (Hydra entry point).

    lf-train                                            # case1, seed 0, the paper's 45,000 episodes
    lf-train reward=case2 seed=3 experiment=smoke       # seconds
    lf-train -m reward=case1,case2,case3,noncom seed='range(10)'   # the paper's grid
    lf-train resume=outputs/runs/<run dir>              # continue a stopped run
    lf-train -m reward=case1,case2,case3,noncom experiment.seeds=10   # the grid in four processes

The loop reads like the algorithm: collect a batch with the exploring policy, put it in the replay
buffer, then run every update that is due (one per `algo.frames_per_update` transitions once
`algo.learning_starts` are in), soft-updating the targets after each.

`experiment.seeds` = S trains seeds seed .. seed + S - 1 in one process (a population): one env of S
blocks of games, S replay buffers, and every network stacked over the seeds, so an update is the same
few batched matmuls for all of them. Each seed keeps its own generators, buffer, weights, optimizer
state, metrics, checkpoint and run dir, and gets the numbers it would get trained alone.
"""

from __future__ import annotations

import copy
import csv
import json
import random
import statistics
import sys
import time
from dataclasses import dataclass, field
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
from lf_torchrl.agents.maddpg import PRECISIONS, MADDPGLoss, clip_grad_norm_per_agent
from lf_torchrl.agents.models import Actors, Critics, JointLayout, Policy
from lf_torchrl.config import CONF_DIR, make_env, register_configs, resolve_defaults, saved_config
from lf_torchrl.env.leader_follower import LeaderFollowerEnv
from lf_torchrl.evaluate import block_capture_stats

TRAIN_EVAL_SEED = 1_000_003  # the in-training evaluation replays the same games every time
SHAPING_SECTIONS = ("env", "reward", "curriculum", "algo", "experiment", "seed")  # a resumed run must match these
PER_PROCESS = ("experiment.stop_after_batches", "experiment.seeds")  # ... except these, which belong to one process
EVAL_COLUMNS = (
    "captures_per_episode",
    "leader_captures_per_episode",
    "follower_captures_per_episode",
    "follower_sees_prey",
)


@dataclass
class Parts:
    """Everything a run is built from; `build` makes it from a config. Lists are per seed."""

    env: LeaderFollowerEnv
    eval_env: LeaderFollowerEnv
    policy: Policy
    loss: MADDPGLoss
    actor_opt: torch.optim.Optimizer
    critic_opt: torch.optim.Optimizer
    target_updater: SoftUpdate
    buffers: list[TensorDictReplayBuffer]
    stored_keys: list
    seeds: list[int] = field(default_factory=lambda: [0])
    generators: list[torch.Generator] = field(default_factory=list)  # exploration, Gumbel, replay sampling


def seed_everything(seed: int) -> None:
    """Python, NumPy and torch generators (the env and the learner have their own, seeded from the config too)."""
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def population(cfg: DictConfig) -> list[int]:
    """The seeds this process trains: seed .. seed + experiment.seeds - 1."""
    S = cfg.experiment.seeds
    if not isinstance(S, int) or S < 1:
        raise ValueError(f"experiment.seeds={S!r} is not allowed: an integer >= 1 (seeds trained in one process)")
    return list(range(cfg.seed, cfg.seed + S))


def seed_config(cfg: DictConfig, seed: int) -> DictConfig:
    """The config of one seed of a population, as a run of that seed alone would have it."""
    one = cfg.copy()
    one.seed, one.experiment.seeds = seed, 1
    return one


def build(cfg: DictConfig, seeds: list[int] | None = None) -> Parts:
    """Env, models, loss, optimizers, target updater and replay buffers for `seeds` (default: `population(cfg)`)."""
    if cfg.threads > 0:
        torch.set_num_threads(cfg.threads)
    seeds = population(cfg) if seeds is None else seeds
    if cfg.algo.precision not in PRECISIONS:
        raise ValueError(f"algo.precision={cfg.algo.precision!r} is not allowed: one of {PRECISIONS}")
    seed_everything(seeds[0])
    env = make_env(cfg, seed=seeds)
    eval_env = LeaderFollowerEnv(
        cfg.env,
        cfg.reward,
        0,
        num_envs=cfg.experiment.eval_games,
        device=cfg.device,
        seed=[TRAIN_EVAL_SEED] * len(seeds),
    )
    algo, M = cfg.algo, len(seeds)
    # Per seed: weights from a CPU generator seeded with it, then a generator on the env's device, seeded
    # from that one, for everything random in learning: so a seed's numbers do not depend on its peers.
    init = [torch.Generator().manual_seed(s) for s in seeds]
    layout = JointLayout.of(env)
    hidden = tuple(algo.hidden)
    actors = Actors(layout, hidden, algo.share_follower_params, M, init).to(env.device)
    critics = Critics(layout, hidden, algo.centralised, algo.share_follower_params, M, init).to(env.device)
    gens = [torch.Generator(device=env.device).manual_seed(int(torch.randint(2**62, (), generator=g))) for g in init]
    policy = Policy(actors, env.commands, algo.noise_std, algo.gumbel_tau, gens)
    loss = MADDPGLoss(
        actors,
        critics,
        centralised=algo.centralised,
        gamma=algo.gamma,
        actor_reg=algo.actor_reg,
        gumbel_tau=algo.gumbel_tau,
        precision=algo.precision,
        generators=gens,
    )
    actor_opt = torch.optim.Adam(loss.actor_parameters(), lr=algo.lr_actor, fused=True)
    critic_opt = torch.optim.Adam(loss.critic_parameters(), lr=algo.lr_critic, fused=True)
    buffers = [
        TensorDictReplayBuffer(storage=LazyTensorStorage(algo.buffer_size, device=env.device), generator=g)
        for g in gens
    ]
    target_updater = SoftUpdate(loss, tau=algo.tau)
    return Parts(
        env, eval_env, policy, loss, actor_opt, critic_opt, target_updater, buffers, stored_keys(env), seeds, gens
    )


def stored_keys(env: LeaderFollowerEnv) -> list:
    """What a transition keeps in the replay buffer: observations, actions, next observations, rewards."""
    obs = [(g, "observation") for g in ("leader", "followers")]
    keys = [*obs, *env.action_keys, *(("next", *k) for k in obs), *(("next", *k) for k in env.reward_keys)]
    return [*keys, ("next", "terminated")]


def check_memory(cfg: DictConfig) -> int:
    """Bytes the population's replay buffers will take; refuses, before any work, a population that cannot fit."""
    env = make_env(cfg, num_envs=1)
    one = env.rand_step(env.reset()).select(*stored_keys(env))  # one transition, as the buffer stores it
    per_seed = sum(t.element_size() * t.numel() for t in one.values(True, True)) * cfg.algo.buffer_size
    need = per_seed * cfg.experiment.seeds
    free = _free_memory(env.device)
    if free is not None and need > 0.9 * free:
        raise MemoryError(
            f"experiment.seeds={cfg.experiment.seeds}: the replay buffers need {need / 2**30:.1f} GiB "
            f"({per_seed / 2**30:.2f} GiB a seed at algo.buffer_size={cfg.algo.buffer_size}) and {env.device} "
            f"has {free / 2**30:.1f} GiB free: lower experiment.seeds or algo.buffer_size"
        )
    return need


def _free_memory(device: torch.device) -> int | None:
    """Bytes free on `device` (the CPU: MemAvailable of /proc/meminfo), or None where it cannot be told."""
    if device.type == "cuda":
        return torch.cuda.mem_get_info(device)[0]
    meminfo = Path("/proc/meminfo")
    for line in meminfo.read_text().splitlines() if meminfo.is_file() else []:
        if line.startswith("MemAvailable:"):
            return int(line.split()[1]) * 1024
    return None


def update(parts: Parts, sample: TensorDictBase, grad_clip: float, per_tensor: bool = False) -> TensorDictBase:
    """One MADDPG update of every agent's critic and actor (of every seed), then the soft target update."""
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


def sample_updates(buffers: list[TensorDictReplayBuffer], updates: int, batch_size: int) -> TensorDictBase:
    """`updates` batches for every seed, each seed's from its own buffer: [updates, seeds, batch_size]."""
    drawn = [b.sample(updates * batch_size).reshape(updates, batch_size) for b in buffers]
    return drawn[0].unsqueeze(1) if len(drawn) == 1 else torch.stack(drawn, 1)


@dataclass
class Progress:
    frames: int = 0  # per seed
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


def save_checkpoints(
    paths: list[Path], cfg: DictConfig, parts: Parts, progress: Progress, rows: list[list[dict]]
) -> None:
    """One checkpoint per seed, each exactly what a run of that seed alone would write."""
    M = len(parts.seeds)
    loss, actor_opt, critic_opt = parts.loss.state_dict(), parts.actor_opt.state_dict(), parts.critic_opt.state_dict()
    for m, (path, seed) in enumerate(zip(paths, parts.seeds, strict=True)):
        payload = {
            "config": OmegaConf.to_container(seed_config(cfg, seed), resolve=True),
            "progress": vars(progress),
            "loss": checkpoint.member(loss, m, M),
            "actor_opt": checkpoint.member_optimizer(actor_opt, m, M),
            "critic_opt": checkpoint.member_optimizer(critic_opt, m, M),
            "env": parts.env.game_state(m),
            "rng": {**_rng_state(), "learner": parts.generators[m].get_state()},
            "metrics": rows[m],
        }
        if cfg.experiment.save_buffer:
            payload["buffer"] = parts.buffers[m].state_dict()
        checkpoint.save(path, payload)


def restore(
    paths: list[Path], payloads: list[dict], cfg: DictConfig, parts: Parts
) -> tuple[Progress, list[list[dict]]]:
    """Load each seed's checkpoint into freshly built parts; refuse one from another game or algorithm."""
    for path, payload, seed in zip(paths, payloads, parts.seeds, strict=True):
        current = OmegaConf.to_container(seed_config(cfg, seed), resolve=True)
        checkpoint.check_compatible(path, payload["config"], current, SHAPING_SECTIONS, PER_PROCESS)
        if "learner" not in payload["rng"]:
            raise checkpoint.CheckpointError(
                f"{path}: written by an older lf-torchrl (no learner generator); start afresh"
            )
    try:
        parts.loss.load_state_dict(checkpoint.stack_members([p["loss"] for p in payloads]))
        parts.actor_opt.load_state_dict(checkpoint.stack_optimizers([p["actor_opt"] for p in payloads]))
        parts.critic_opt.load_state_dict(checkpoint.stack_optimizers([p["critic_opt"] for p in payloads]))
    except (RuntimeError, KeyError, ValueError) as err:
        raise checkpoint.CheckpointError(f"{paths[0]}: weights do not fit this run's models ({err})") from None
    for path, payload, buffer, gen in zip(paths, payloads, parts.buffers, parts.generators, strict=True):
        if "buffer" in payload:
            buffer.load_state_dict(_to_device(payload["buffer"], parts.env.device))
        else:
            print(
                f"[lf-train] {path} has no replay buffer (experiment.save_buffer=false): refilling "
                f"{cfg.algo.learning_starts} transitions before updates resume; the run will not be bit-identical",
                file=sys.stderr,
            )
        buffer.set_rng(gen)  # loading a buffer installs a generator of its own; the seed's learner one is shared
    return Progress(**payloads[0]["progress"]), [list(p["metrics"]) for p in payloads]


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


def train(
    cfg: DictConfig, run_dirs: list[Path], seeds: list[int], resume_from: list[dict] | None = None
) -> list[dict] | None:
    """Train (or continue) `seeds` together, seed i into `run_dirs[i]`; their summaries, or None if stopped early."""
    resolve_defaults(cfg)
    if cfg.algo.precision not in PRECISIONS:
        raise ValueError(f"algo.precision={cfg.algo.precision!r} is not allowed: one of {PRECISIONS}")
    for run_dir in run_dirs:
        run_dir.mkdir(parents=True, exist_ok=True)
    loggers = [_torchrl_logger(cfg, d) for d in run_dirs]  # first: a bad logger setting fails before any work
    pop_cfg = cfg.copy()
    pop_cfg.experiment.seeds = len(seeds)
    need = check_memory(pop_cfg)
    if len(seeds) > 1:
        print(f"[lf-train] seeds {seeds} in one process: replay buffers {need / 2**30:.1f} GiB", file=sys.stderr)
    parts = build(cfg, seeds)
    exp, algo, M = cfg.experiment, cfg.algo, len(seeds)
    ckpt_paths = [d / checkpoint.CHECKPOINT for d in run_dirs]
    progress, rows = Progress(), [[] for _ in seeds]
    if resume_from is not None:
        progress, rows = restore(ckpt_paths, resume_from, cfg, parts)
    for run_dir, seed in zip(run_dirs, seeds, strict=True):  # only once the run is accepted
        (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(seed_config(cfg, seed), resolve=True))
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
        frames_per_batch=frames_per_batch * M,
        total_frames=(total_frames - progress.frames) * M,
        device=cfg.device,
        track_traj_ids=False,
        auto_register_policy_transforms=False,
    )
    if resume_from is not None:
        parts.env.load_game_state([p["env"] for p in resume_from])
        collector._carrier = parts.env.observe()  # TorchRL's collector cannot restore its carrier (the live obs)
        _set_rng_state(resume_from[0]["rng"])
        for gen, payload in zip(parts.generators, resume_from, strict=True):  # after the collector's trial call
            gen.set_state(payload["rng"]["learner"])
    metrics = [MetricsCSV(d / "metrics.csv", r) for d, r in zip(run_dirs, rows, strict=True)]

    eval_every, ckpt_every = exp.eval_every_episodes, max(exp.checkpoint_every_episodes, 1)
    bar = tqdm(total=exp.episodes, initial=progress.frames // max_steps, unit="ep", file=sys.stderr, dynamic_ncols=True)
    start = time.perf_counter() - progress.wall_s
    timers = {"collect": 0.0, "update": 0.0}
    tick = time.perf_counter()
    for batches_here, batch in enumerate(collector, start=1):
        timers["collect"] += time.perf_counter() - tick
        blocks = batch.select(*parts.stored_keys).reshape(M, -1)  # seed m's games are block m
        for buffer, block in zip(parts.buffers, blocks.unbind(0), strict=True):
            buffer.extend(block)
        before = progress.frames // max_steps
        progress.frames += frames_per_batch
        progress.batches += 1
        episodes = progress.frames // max_steps

        tick = time.perf_counter()
        target = max(0, (progress.frames - algo.learning_starts) // algo.frames_per_update)
        due = target - progress.updates - progress.skipped_updates
        if due > 0 and len(parts.buffers[0]) < algo.learning_starts:  # resumed without a buffer: refill first
            progress.skipped_updates += due
            due = 0
        losses = None
        if due > 0:
            # Every update due now draws from the same buffers, so one sampling call per seed serves them all.
            for sample in sample_updates(parts.buffers, due, algo.batch_size).unbind(0):
                losses = update(parts, sample, algo.grad_clip, algo.grad_clip_per_tensor)
            progress.updates += due
        timers["update"] += time.perf_counter() - tick

        captured = batch["next", "leader", "captured"].reshape(M, -1).sum(1) + batch[
            "next", "followers", "captured"
        ].reshape(M, -1).sum(1)
        progress.wall_s = time.perf_counter() - start
        common = {
            "batch": progress.batches,
            "episodes": episodes,
            "frames": progress.frames,
            "updates": progress.updates,
            "wall_s": round(progress.wall_s, 3),
            "frames_per_s": round(progress.frames * M / max(progress.wall_s, 1e-9), 1),
            "in_curriculum": episodes <= cfg.curriculum.episodes,
        }
        per_seed = [
            {**common, "train_captures_per_episode": c / (frames_per_batch / max_steps)} for c in captured.tolist()
        ]
        if losses is not None:
            A = parts.loss.layout.n_agents
            for key, values in (
                ("loss_critic", losses["critic_loss_per_agent"].detach().view(M, A).sum(1)),
                ("loss_actor", losses["actor_loss_per_agent"].detach().view(M, A).sum(1)),
                ("q_mean", losses["q_mean_per_member"]),
            ):
                for row, v in zip(per_seed, values.tolist(), strict=True):
                    row[key] = v
        if eval_every and (episodes // eval_every > before // eval_every or episodes >= exp.episodes):
            for row, stats in zip(
                per_seed, block_capture_stats(parts.policy, parts.eval_env, TRAIN_EVAL_SEED), strict=True
            ):
                row.update({f"eval_{k}": stats[k] for k in EVAL_COLUMNS})
        for m, row in enumerate(per_seed):
            metrics[m].append(row)
            if loggers[m] is not None:
                for key, value in row.items():
                    loggers[m].log_scalar(key, float(value), step=progress.frames)
        bar.update(episodes - before)
        bar.set_postfix(
            cap_ep=f"{statistics.fmean(r['train_captures_per_episode'] for r in per_seed):.2f}",
            Lq=f"{per_seed[0].get('loss_critic', float('nan')):.3f}",
            fps=f"{common['frames_per_s']:.0f}",
            refresh=False,
        )

        stopping = exp.stop_after_batches and batches_here >= exp.stop_after_batches and episodes < exp.episodes
        if episodes // ckpt_every > before // ckpt_every or episodes >= exp.episodes or stopping:
            save_checkpoints(ckpt_paths, cfg, parts, progress, [m.rows for m in metrics])
        if stopping:
            bar.close()
            collector.shutdown()
            return None
        tick = time.perf_counter()
    bar.close()
    collector.shutdown()

    finals = block_capture_stats(parts.policy, parts.eval_env, TRAIN_EVAL_SEED, episodes=1)
    summaries = []
    for run_dir, seed, final in zip(run_dirs, seeds, finals, strict=True):
        summary = {
            "episodes": progress.frames // max_steps,
            "frames": progress.frames,
            "updates": progress.updates,
            "wall_s": round(progress.wall_s, 2),
            "time_split_s_this_process": {k: round(v, 2) for k, v in timers.items()},
            "final_eval": final,
            "reward": cfg.reward.name,
            "algo": cfg.algo.name,
            "precision": cfg.algo.precision,
            "seed": seed,
            "trained_with_seeds": seeds,  # wall_s is the whole population's
        }
        (run_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        summaries.append(summary)
    return summaries


def seed_dirs(run_dir: Path, cfg: DictConfig) -> list[Path]:
    """Run dir of each seed of the population: siblings named like the job's with its seed swapped
    (`case1_maddpg_seed0` -> `case1_maddpg_seed1`), or `seed<s>/` inside it if its name has no seed."""
    seeds = population(cfg)
    if len(seeds) == 1:
        return [run_dir]
    suffix = f"seed{cfg.seed}"
    if run_dir.name.endswith(suffix):
        stem = run_dir.name[: -len(suffix)]
        return [run_dir.parent / f"{stem}seed{s}" for s in seeds]
    return [run_dir / f"seed{s}" for s in seeds]


def _finished(run_dir: Path, cfg: DictConfig) -> dict:
    """The summary of a finished run of this very config; refuses one of another config (a sweep over
    other keys must not skip into it)."""
    finished = resolve_defaults(saved_config(OmegaConf.to_container(OmegaConf.load(run_dir / "config.yaml"))))
    current = OmegaConf.to_container(resolve_defaults(cfg.copy()), resolve=True)
    checkpoint.check_compatible(
        run_dir / "config.yaml", OmegaConf.to_container(finished, resolve=True), current, SHAPING_SECTIONS, PER_PROCESS
    )
    print(f"[lf-train] {run_dir} is finished; skipping", file=sys.stderr)
    return json.loads((run_dir / "summary.json").read_text())


def run(cfg: DictConfig, run_dir: Path) -> dict | list[dict | None] | None:
    """Honour `resume`: None starts fresh, "auto" skips a finished run or continues an interrupted one,
    a path continues that run dir with the config stored in it.

    Returns the run's summary (None if it stopped early); with `experiment.seeds` > 1, one per seed.
    """
    if cfg.resume not in (None, "auto"):
        run_dir = Path(cfg.resume)
        if (run_dir / "summary.json").is_file():
            print(f"[lf-train] {run_dir} is finished (summary.json); nothing to resume", file=sys.stderr)
            return json.loads((run_dir / "summary.json").read_text())
        payload = checkpoint.load(run_dir / checkpoint.CHECKPOINT)
        saved = saved_config(payload["config"])
        saved.resume = None
        saved.experiment.stop_after_batches = cfg.experiment.stop_after_batches
        out = train(saved, [run_dir], [saved.seed], resume_from=[payload])
        return None if out is None else out[0]
    seeds, dirs = population(cfg), seed_dirs(run_dir, cfg)
    results: dict[int, dict | None] = {}
    groups: dict[int, list[tuple[int, Path, dict | None]]] = {}  # seeds at the same progress train together
    for seed, d in zip(seeds, dirs, strict=True):
        if (d / "summary.json").is_file() and cfg.resume == "auto":
            results[seed] = _finished(d, seed_config(cfg, seed))
            continue
        ckpt = d / checkpoint.CHECKPOINT
        if ckpt.is_file() and cfg.resume != "auto":
            raise checkpoint.CheckpointError(
                f"{ckpt} exists: pass resume=auto to continue it, or choose another hydra.run.dir"
            )
        payload = checkpoint.load(ckpt) if ckpt.is_file() else None
        groups.setdefault(payload["progress"]["frames"] if payload else 0, []).append((seed, d, payload))
    for members in groups.values():
        payloads = [p for _, _, p in members]
        out = train(
            cfg.copy(),
            [d for _, d, _ in members],
            [s for s, _, _ in members],
            resume_from=payloads if payloads[0] is not None else None,
        )
        for i, (seed, _, _) in enumerate(members):
            results[seed] = None if out is None else out[i]
    ordered = [results[s] for s in seeds]
    return ordered[0] if len(seeds) == 1 else ordered


register_configs()


@hydra.main(config_path=str(CONF_DIR), config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    run(cfg, Path(HydraConfig.get().runtime.output_dir))


if __name__ == "__main__":
    main()
