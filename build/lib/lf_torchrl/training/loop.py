"""The training loop and `run`, what `lf-train` runs (its entry point: lf_torchrl/cli/train_app.py).

    lf-train                                            # case1, seed 0, the paper's 45,000 episodes
    lf-train reward=case2 seed=3 experiment=smoke       # seconds
    lf-train -m reward=case1,case2,case3,noncom seed='range(10)'   # the paper's grid
    lf-train resume=outputs/runs/<run dir>              # continue a stopped run
    lf-train -m reward=case1,case2,case3,noncom experiment.seeds=10   # the grid in four processes
    lf-train algo=mappo experiment=ppo                  # MAPPO on its own protocol

The loop (`train`) reads like the algorithm: collect a batch with the exploring policy, then learn from it
(`learn`): off-policy, put it in the replay buffers and run every update that is due (one per
`algo.frames_per_update` transitions once `algo.learning_starts` are in); on-policy, update from the batch
itself. Everything else of a run (env, collector, metrics, evaluation, checkpoints, resume) is the
`Experiment`'s (lf_torchrl/training/experiment.py); `run` honours `resume=` and trains the seeds that need it.

`experiment.seeds` = S trains seeds seed .. seed + S - 1 in one process (a population): one env of S
blocks of games, S replay buffers, and every network stacked over the seeds, so an update is the same
few batched matmuls for all of them. Each seed keeps its own generators, buffer, weights, optimizer
state, metrics, checkpoint and run dir, and gets the numbers it would get trained alone.
"""

from __future__ import annotations

import json
import shlex
import signal
import sys
import time
from pathlib import Path

from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf
from tensordict import TensorDictBase

from lf_torchrl.algorithms import LearningError
from lf_torchrl.cli.errors import require_device
from lf_torchrl.config import resolve_defaults, saved_config, seed_config
from lf_torchrl.training import checkpoint
from lf_torchrl.training.build import Parts, population
from lf_torchrl.training.checkpoint import Progress
from lf_torchrl.training.experiment import Experiment, Preemption, ProgressLine
from lf_torchrl.training.replay import extend, sample_updates


def finish_command(run_dir: Path, seeds: int) -> str:
    """The command that finishes a stopped run: its sweep's own command with resume=auto, `resume=<dir>` for a
    lone seed, or the run's own overrides with resume=auto in its dir for a population."""
    if not HydraConfig.initialized():  # run() called from Python
        return f"run(cfg, {str(run_dir)!r}) with resume=auto"
    hc = HydraConfig.get()
    own = ("resume=", "hydra.run.dir=", "hydra.sweep.dir=", "hydra.mode=", "hydra.job.num=", "hydra.job.id=")
    if hc.mode == RunMode.MULTIRUN:  # the sweep's overrides as given, saved by Hydra's sweeper
        sweep_dir = Path(hc.sweep.dir)
        sweep = OmegaConf.load(sweep_dir / "multirun.yaml").hydra.overrides
        given = [o for o in (*sweep.hydra, *sweep.task) if not o.startswith(own)]
        return shlex.join(["lf-train", "-m", *given, "resume=auto", f"hydra.sweep.dir={sweep_dir}"])
    if seeds == 1:
        return shlex.join(["lf-train", f"resume={run_dir}"])
    given = [o for o in (*hc.overrides.hydra, *hc.overrides.task) if not o.startswith(own)]
    return shlex.join(["lf-train", *given, "resume=auto", f"hydra.run.dir={run_dir}"])


def train(
    cfg: DictConfig,
    run_dirs: list[Path],
    seeds: list[int],
    resume_from: list[dict] | None = None,
    finish: str = "rerun with resume=auto",
) -> list[dict] | None:
    """Train (or continue) `seeds` together, seed i into `run_dirs[i]`; their summaries, or None if stopped early.
    `finish` is the command that finishes the run, printed when a signal stops it."""
    xp = Experiment(cfg, run_dirs, seeds, resume_from)
    try:
        exp, progress = cfg.experiment, xp.progress
        ckpt_every = max(exp.checkpoint_every_episodes, 1)
        bar = ProgressLine(xp)
        timers = {"collect": 0.0, "update": 0.0}
        tick = time.perf_counter()
        last = None  # the last batch's update: seconds and updates (its update and this collection ran at one count)
        with Preemption() as preempted:
            for batches_here, batch in enumerate(xp.collector, start=1):
                collect_s = time.perf_counter() - tick
                timers["collect"] += collect_s
                if last is None:
                    xp.choose_threads()
                else:
                    xp.choose_threads(spent=last[0] + collect_s, kind=last[1])
                before, updates = xp.episodes, progress.updates
                progress.frames += xp.frames_per_batch
                progress.batches += 1

                tick = time.perf_counter()
                try:
                    losses = learn(xp.parts, batch, progress, cfg.algo)
                except LearningError as err:  # the state before the failing step is kept, then the run stops
                    xp.save()
                    xp.collector.shutdown()
                    raise LearningError(f"{err} (batch {progress.batches}); checkpointed in {run_dirs[0]}") from None
                last = (time.perf_counter() - tick, progress.updates - updates)
                timers["update"] += last[0]

                bar.show(xp.record(batch, losses, before), before)
                episodes = xp.episodes
                stopping = exp.stop_after_batches and batches_here >= exp.stop_after_batches and episodes < exp.episodes
                stopping = stopping or (preempted.signal is not None and episodes < exp.episodes)
                if episodes // ckpt_every > before // ckpt_every or episodes >= exp.episodes or stopping:
                    xp.save()
                if stopping:
                    bar.close()
                    xp.collector.shutdown()
                    if preempted.signal is not None:
                        print(
                            f"[lf-train] {signal.Signals(preempted.signal).name}: checkpointed at episode {episodes:,} "
                            f"({', '.join(str(d) for d in run_dirs)}); finish it with: {finish}",
                            file=sys.stderr,
                            flush=True,
                        )
                        raise SystemExit(128 + preempted.signal)
                    return None
                tick = time.perf_counter()
        bar.close()
        xp.collector.shutdown()
        return xp.summaries(timers)
    finally:
        xp.locks.release()  # the run dir is free for the next writer


def learn(parts: Parts, batch: TensorDictBase, progress: Progress, algo: DictConfig) -> TensorDictBase | None:
    """What the algorithm learns from a collected batch: off-policy, the transitions go to each seed's buffer
    and every update due runs (one per `algo.frames_per_update` frames once `algo.learning_starts` are in);
    on-policy, the batch itself. The last update's losses, or None when none ran."""
    if not parts.algorithm.off_policy:
        progress.updates += 1
        return parts.algorithm.update(batch)
    extend(parts.buffers, parts.transitions, batch)
    target = max(0, (progress.frames - algo.learning_starts) // algo.frames_per_update)
    due = target - progress.updates - progress.skipped_updates
    if due > 0 and len(parts.buffers[0]) < algo.learning_starts:  # resumed without a buffer: refill first
        progress.skipped_updates += due
        due = 0
    losses = None
    if due > 0:
        # Every update due now draws from the same buffers, so one sampling call per seed serves them all.
        for sample in sample_updates(parts.buffers, parts.transitions, due, algo.batch_size, parts.draws).unbind(0):
            losses = parts.algorithm.update(sample)
        progress.updates += due
    return losses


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
        run_dir / "config.yaml",
        OmegaConf.to_container(finished, resolve=True),
        current,
        checkpoint.SHAPING_SECTIONS,
        checkpoint.PER_PROCESS,
    )
    print(f"[lf-train] {run_dir} is finished; skipping", file=sys.stderr)
    return json.loads((run_dir / "summary.json").read_text())


def run(cfg: DictConfig, run_dir: Path) -> dict | list[dict | None] | None:
    """Honour `resume`: None starts fresh, "auto" skips a finished run or continues an interrupted one,
    a path continues that run dir with the config stored in it.

    Returns the run's summary (None if it stopped early); with `experiment.seeds` > 1, one per seed.
    """
    require_device(cfg.device)
    if cfg.resume not in (None, "auto"):
        run_dir = Path(cfg.resume)
        if (run_dir / "summary.json").is_file():
            print(f"[lf-train] {run_dir} is finished (summary.json); nothing to resume", file=sys.stderr)
            return json.loads((run_dir / "summary.json").read_text())
        payload = checkpoint.load(run_dir / checkpoint.CHECKPOINT)
        saved = saved_config(payload["config"])
        saved.resume = None
        saved.experiment.stop_after_batches = cfg.experiment.stop_after_batches
        saved.device = cfg.device  # the process's, not the run's: a CUDA run resumes on the CPU with device=cpu
        out = train(saved, [run_dir], [saved.seed], resume_from=[payload], finish=finish_command(run_dir, 1))
        return None if out is None else out[0]
    seeds, dirs = population(cfg), seed_dirs(run_dir, cfg)
    finish = finish_command(run_dir, len(seeds))
    results: dict[int, dict | None] = {}
    by_progress: dict[int, list[tuple[int, Path, dict | None]]] = {}  # seeds at the same progress train together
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
        by_progress.setdefault(payload["progress"]["frames"] if payload else 0, []).append((seed, d, payload))
    for together in by_progress.values():
        payloads = [p for _, _, p in together]
        out = train(
            cfg.copy(),
            [d for _, d, _ in together],
            [s for s, _, _ in together],
            resume_from=payloads if payloads[0] is not None else None,
            finish=finish,
        )
        for i, (seed, _, _) in enumerate(together):
            results[seed] = None if out is None else out[i]
    ordered = [results[s] for s in seeds]
    return ordered[0] if len(seeds) == 1 else ordered
