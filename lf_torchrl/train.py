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

import json
import shlex
import signal
import statistics
import sys
import time
from pathlib import Path

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf
from tensordict import TensorDictBase
from torchrl.collectors import Collector
from tqdm import tqdm

from lf_torchrl import checkpoint
from lf_torchrl.agents.maddpg import PRECISIONS
from lf_torchrl.algorithms import LearningError
from lf_torchrl.captures import block_capture_stats
from lf_torchrl.checkpoint import Progress
from lf_torchrl.cli import exit_2_if_a_job_failed, require_device, user_errors
from lf_torchrl.config import CONF_DIR, register_configs, resolve_defaults, saved_config, seed_config
from lf_torchrl.cores import FreeCores
from lf_torchrl.learner import TRAIN_EVAL_SEED, Parts, build, check_memory, population, sample_updates
from lf_torchrl.logs import MetricsCSV, log_eval_videos, torchrl_logger
from lf_torchrl.provenance import cpu_model, native_bf16, provenance

EVAL_COLUMNS = (
    "captures_per_episode",
    "leader_captures_per_episode",
    "follower_captures_per_episode",
    "follower_sees_prey",
)


class Preemption:
    """SIGTERM (what SLURM sends a preempted or timed-out job, and `kill`'s default) ends the run at the
    end of the batch, after a checkpoint of every seed; the sweep rerun with `resume=auto` finishes it."""

    def __init__(self) -> None:
        self.signal: int | None = None
        self._previous = None

    def __enter__(self) -> Preemption:
        try:
            self._previous = signal.signal(signal.SIGTERM, self._note)
        except ValueError:  # not the main thread (a launcher's worker thread): leave the default
            self._previous = None
        return self

    def _note(self, signum: int, frame: object) -> None:
        self.signal = signum

    def __exit__(self, *exc: object) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGTERM, self._previous)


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


class Experiment:
    """Everything of a run but the algorithm: the env and collector, the seeds' buffers, metrics, loggers,
    evaluation, checkpoints and provenance, for `seeds` trained together, seed i into `run_dirs[i]`.
    Resume happens here and only here: `resume_from` (the seeds' checkpoints) restores every part."""

    def __init__(self, cfg: DictConfig, run_dirs: list[Path], seeds: list[int], resume_from: list[dict] | None):
        resolve_defaults(cfg)
        if cfg.algo.precision not in PRECISIONS:
            raise ValueError(f"algo.precision={cfg.algo.precision!r} is not allowed: one of {PRECISIONS}")
        self.cfg, self.run_dirs, self.seeds, M = cfg, run_dirs, seeds, len(seeds)
        for run_dir in run_dirs:
            run_dir.mkdir(parents=True, exist_ok=True)
        self.loggers = [torchrl_logger(cfg, d) for d in run_dirs]  # first: a bad logger setting fails before work
        pop_cfg = cfg.copy()
        pop_cfg.experiment.seeds = M
        need = check_memory(pop_cfg)
        if M > 1:
            buffers = f": replay buffers {need / 2**30:.1f} GiB" if need else ""  # on-policy keeps none
            print(f"[lf-train] seeds {seeds} in one process{buffers}", file=sys.stderr)
        warn_if_bf16_is_emulated(algo_precision=cfg.algo.precision, device=cfg.device)
        self.cores = FreeCores() if cfg.threads == 0 else None  # threads: 0 follows the cores others leave free
        if self.cores is not None:
            time.sleep(0.1)  # a first look at what the other processes use (10 ticks of 10 ms on 2 cores)
            torch.set_num_threads(self.cores.threads())
        self.parts = parts = build(cfg, seeds)
        self.ckpt_paths = [d / checkpoint.CHECKPOINT for d in run_dirs]
        self.progress, rows = Progress(), [[] for _ in seeds]
        if resume_from is not None:
            self.progress, rows = checkpoint.restore(self.ckpt_paths, resume_from, cfg, parts)
        for run_dir, seed in zip(run_dirs, seeds, strict=True):  # only once the run is accepted
            (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(seed_config(cfg, seed), resolve=True))
        self.max_steps = parts.env.cfg.max_steps
        # Each stretch of training (a process, until a stop) records what trained it; a resumed run keeps all.
        here = {**provenance(cfg.algo.precision, seeds, cfg.device), "from_episode": self.episodes}
        self.stretches = [*earlier_stretches(resume_from), here]
        exp = cfg.experiment
        total_frames = exp.episodes * self.max_steps
        self.frames_per_batch = exp.num_envs * exp.steps_per_batch
        if total_frames % self.frames_per_batch:
            raise ValueError(
                f"experiment.episodes * env.max_steps = {total_frames} frames is not a whole number of batches of "
                f"experiment.num_envs * experiment.steps_per_batch = {self.frames_per_batch}"
            )
        if resume_from is not None:  # the collector's first reset then continues the saved games
            parts.env.load_game_state([p["env"] for p in resume_from])
        self.collector = Collector(
            parts.env,
            parts.algorithm.policy,
            frames_per_batch=self.frames_per_batch * M,
            total_frames=(total_frames - self.progress.frames) * M,
            device=cfg.device,
            track_traj_ids=False,
            auto_register_policy_transforms=False,
        )
        if resume_from is not None:
            checkpoint.set_rng_state(resume_from[0]["rng"])
            # after the collector's trial call of the policy, which draws from them
            for gen, payload, d in zip(parts.algorithm.generators, resume_from, run_dirs, strict=True):
                checkpoint.set_generator_state(gen, payload["rng"]["learner"], f"{d}: learner")
        self.metrics = [MetricsCSV(d / "metrics.csv", r) for d, r in zip(run_dirs, rows, strict=True)]
        self.start = time.perf_counter() - self.progress.wall_s

    @property
    def episodes(self) -> int:
        return self.progress.frames // self.max_steps

    def follow_free_cores(self) -> None:
        if self.cores is not None and (n := self.cores.threads()) != torch.get_num_threads():
            torch.set_num_threads(n)

    def save(self) -> None:
        """One checkpoint per seed, all written before any replaces its previous one."""
        rows = [m.rows for m in self.metrics]
        checkpoint.save_checkpoints(self.ckpt_paths, self.cfg, self.parts, self.progress, rows, self.stretches)

    def record(self, batch: TensorDictBase, losses: TensorDictBase | None, before: int) -> list[dict]:
        """Each seed's metrics.csv row of this batch (its greedy evaluation when one is due), logged too."""
        exp, M, progress = self.cfg.experiment, len(self.seeds), self.progress
        captured = batch["next", "leader", "captured"].reshape(M, -1).sum(1) + batch[
            "next", "followers", "captured"
        ].reshape(M, -1).sum(1)
        progress.wall_s = time.perf_counter() - self.start
        common = {
            "batch": progress.batches,
            "episodes": self.episodes,
            "frames": progress.frames,
            "updates": progress.updates,
            "wall_s": round(progress.wall_s, 3),
            "frames_per_s": round(progress.frames * M / max(progress.wall_s, 1e-9), 1),
            "in_curriculum": self.episodes <= self.cfg.curriculum.episodes,
        }
        games = self.frames_per_batch / self.max_steps
        per_seed = [{**common, "train_captures_per_episode": c / games} for c in captured.tolist()]
        if losses is not None:
            for key, values in self.parts.algorithm.scalars(losses).items():
                for row, v in zip(per_seed, values, strict=True):
                    row[key] = v
        every, policy, env = exp.eval_every_episodes, self.parts.algorithm.policy, self.parts.eval_env
        if every and (self.episodes // every > before // every or self.episodes >= exp.episodes):
            for row, stats in zip(per_seed, block_capture_stats(policy, env, TRAIN_EVAL_SEED), strict=True):
                row.update({f"eval_{k}": stats[k] for k in EVAL_COLUMNS})
            log_eval_videos(self.cfg, self.loggers, policy, env, TRAIN_EVAL_SEED, progress.frames)
        for metrics, logger, row in zip(self.metrics, self.loggers, per_seed, strict=True):
            metrics.append(row)
            if logger is not None:
                for key, value in row.items():
                    logger.log_scalar(key, float(value), step=progress.frames)
        return per_seed

    def summaries(self, timers: dict[str, float]) -> list[dict]:
        """Each seed's summary.json, after its final greedy evaluation."""
        cfg, progress = self.cfg, self.progress
        finals = block_capture_stats(self.parts.algorithm.policy, self.parts.eval_env, TRAIN_EVAL_SEED, episodes=1)
        summaries = []
        for run_dir, seed, final in zip(self.run_dirs, self.seeds, finals, strict=True):
            summary = {
                "episodes": self.episodes,
                "frames": progress.frames,
                "updates": progress.updates,
                "wall_s": round(progress.wall_s, 2),
                "time_split_s_this_process": {k: round(v, 2) for k, v in timers.items()},
                "final_eval": final,
                "reward": cfg.reward.name,
                "algo": cfg.algo.name,
                "precision": cfg.algo.precision,
                "seed": seed,
                "trained_with_seeds": self.seeds,  # wall_s is the whole population's
                "provenance": summary_provenance(self.stretches),
            }
            (run_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
            summaries.append(summary)
        return summaries


class ProgressLine:
    """A bar on a terminal; under a launcher or with stderr redirected, a plain line every 5% of the run."""

    def __init__(self, xp: Experiment) -> None:
        self.xp, self.tty = xp, sys.stderr.isatty()
        total = xp.cfg.experiment.episodes
        self.bar = tqdm(total=total, initial=xp.episodes, unit="ep", file=sys.stderr, disable=not self.tty)
        self.line_every = max(total // 20, 1)

    def show(self, per_seed: list[dict], before: int) -> None:
        xp, episodes, total = self.xp, self.xp.episodes, self.xp.cfg.experiment.episodes
        cap_ep, fps = statistics.fmean(r["train_captures_per_episode"] for r in per_seed), per_seed[0]["frames_per_s"]
        self.bar.update(episodes - before)
        lq = per_seed[0].get("loss_critic", float("nan"))
        self.bar.set_postfix(cap_ep=f"{cap_ep:.2f}", Lq=f"{lq:.3f}", fps=f"{fps:.0f}", refresh=False)
        if not self.tty and (episodes // self.line_every > before // self.line_every or episodes >= total):
            evaluated = [r["eval_captures_per_episode"] for r in per_seed if "eval_captures_per_episode" in r]
            M = len(xp.seeds)
            print(
                f"[lf-train] {xp.run_dirs[0].name}{f' (+{M - 1} seeds)' if M > 1 else ''}: episode {episodes:,}/"
                f"{total:,}, {xp.progress.wall_s:.0f} s, {fps:.0f} frames/s, training captures/episode {cap_ep:.2f}"
                + (f", greedy {statistics.fmean(evaluated):.2f}" if evaluated else ""),
                file=sys.stderr,
                flush=True,
            )

    def close(self) -> None:
        self.bar.close()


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
    exp, progress = cfg.experiment, xp.progress
    ckpt_every = max(exp.checkpoint_every_episodes, 1)
    bar = ProgressLine(xp)
    timers = {"collect": 0.0, "update": 0.0}
    tick = time.perf_counter()
    with Preemption() as preempted:
        for batches_here, batch in enumerate(xp.collector, start=1):
            timers["collect"] += time.perf_counter() - tick
            xp.follow_free_cores()
            before = xp.episodes
            progress.frames += xp.frames_per_batch
            progress.batches += 1

            tick = time.perf_counter()
            try:
                losses = learn(xp.parts, batch, progress, cfg.algo)
            except LearningError as err:  # the state before the failing step is kept, then the run stops
                xp.save()
                xp.collector.shutdown()
                raise LearningError(f"{err} (batch {progress.batches}); checkpointed in {run_dirs[0]}") from None
            timers["update"] += time.perf_counter() - tick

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


def learn(parts: Parts, batch: TensorDictBase, progress: Progress, algo: DictConfig) -> TensorDictBase | None:
    """What the algorithm learns from a collected batch: off-policy, the transitions go to each seed's buffer
    and every update due runs (one per `algo.frames_per_update` frames once `algo.learning_starts` are in);
    on-policy, the batch itself. The last update's losses, or None when none ran."""
    if not parts.algorithm.off_policy:
        progress.updates += 1
        return parts.algorithm.update(batch)
    M = len(parts.seeds)
    blocks = batch.select(*parts.stored_keys).reshape(M, -1)  # seed m's games are block m
    for buffer, block in zip(parts.buffers, blocks.unbind(0), strict=True):
        buffer.extend(block)
    target = max(0, (progress.frames - algo.learning_starts) // algo.frames_per_update)
    due = target - progress.updates - progress.skipped_updates
    if due > 0 and len(parts.buffers[0]) < algo.learning_starts:  # resumed without a buffer: refill first
        progress.skipped_updates += due
        due = 0
    losses = None
    if due > 0:
        # Every update due now draws from the same buffers, so one sampling call per seed serves them all.
        for sample in sample_updates(parts.buffers, due, algo.batch_size).unbind(0):
            losses = parts.algorithm.update(sample)
        progress.updates += due
    return losses


def warn_if_bf16_is_emulated(algo_precision: str, device: str) -> None:
    """One line where bf16 was asked for on a CPU that has no native bf16 matmuls: there it is slower."""
    if algo_precision == "bf16" and torch.device(device).type == "cpu" and native_bf16() is None:
        print(
            f"[lf-train] algo.precision=bf16 on a CPU without native bf16 matmuls ({cpu_model()}: no AMX or "
            "AVX512_BF16): bf16 is emulated here and slower than fp32 (`lf-bench train` measures by how much); "
            "its digits also differ from a CPU with AMX",
            file=sys.stderr,
        )


def earlier_stretches(resume_from: list[dict] | None) -> list[dict]:
    """The provenance of the stretches a resumed run was trained in before (unknown for older checkpoints)."""
    if resume_from is None:
        return []
    return list(resume_from[0].get("provenance") or [{"recorded": "unknown: a checkpoint from before provenance"}])


def summary_provenance(stretches: list[dict]) -> dict:
    """This stretch's provenance, with every stretch listed and the footing called mixed where they differ."""
    out = dict(stretches[-1])
    if len(stretches) > 1:
        footings = list(dict.fromkeys(s.get("footing", "unknown") for s in stretches))
        out["stretches"] = stretches
        out["footing"] = footings[0] if len(footings) == 1 else "mixed: " + " + ".join(footings)
    return out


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
            finish=finish,
        )
        for i, (seed, _, _) in enumerate(members):
            results[seed] = None if out is None else out[i]
    ordered = [results[s] for s in seeds]
    return ordered[0] if len(seeds) == 1 else ordered


register_configs()


@hydra.main(config_path=str(CONF_DIR), config_name="config", version_base="1.3")
@user_errors("lf-train")
def main(cfg: DictConfig) -> None:
    run(cfg, Path(HydraConfig.get().runtime.output_dir))


cli = exit_2_if_a_job_failed(main)  # the lf-train console script


if __name__ == "__main__":
    cli()
