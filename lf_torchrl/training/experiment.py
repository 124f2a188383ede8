"""A run's experiment: everything of it but the algorithm (the env and collector, the seeds' replay buffers,
metrics, loggers, evaluation, checkpoints, provenance, preemption and resume), for `lf_torchrl.training.loop`'s loop.
"""

from __future__ import annotations

import json
import signal
import statistics
import sys
import time
from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf
from tensordict import TensorDictBase
from torchrl.collectors import Collector
from tqdm import tqdm

from lf_torchrl import runtime
from lf_torchrl.algorithms import algorithm_class
from lf_torchrl.config import resolve_defaults, seed_config
from lf_torchrl.evaluation.captures import greedy_rollout, per_seed_capture_stats, per_seed_stats
from lf_torchrl.evaluation.channel import curve_entries
from lf_torchrl.runtime import mkl
from lf_torchrl.runtime.threads import FOLLOW, FreeCores, Threads, run_threads
from lf_torchrl.training import checkpoint
from lf_torchrl.training.build import TRAIN_EVAL_SEED, build, check_memory
from lf_torchrl.training.checkpoint import Progress
from lf_torchrl.training.lock import RunLocks
from lf_torchrl.training.logs import MetricsCSV, log_eval_videos, torchrl_logger
from lf_torchrl.training.provenance import cpu_model, native_bf16, provenance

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


class Experiment:
    """Everything of a run but the algorithm: the env and collector, the seeds' buffers, metrics, loggers,
    evaluation, checkpoints and provenance, for `seeds` trained together, seed i into `run_dirs[i]`.
    Resume happens here and only here: `resume_from` (the seeds' checkpoints) restores every part."""

    def __init__(self, cfg: DictConfig, run_dirs: list[Path], seeds: list[int], resume_from: list[dict] | None):
        resolve_defaults(cfg)
        algorithm_class(cfg.algo.name).check(cfg.algo, cfg.reward.commands)  # before anything is written
        recorded = earlier_stretches(resume_from)[-1].get("threads") if resume_from is not None else None
        threads = run_threads(cfg.threads, recorded)  # fixed for the run (None: `threads: follow`)
        if cfg.algo.get("compile", False) and torch.device(cfg.device).type == "cpu" and cfg.threads != 1:
            # Two runs of one config at threads=2 differed from the first update (tiny MAPPO): inductor's CPU sums
            # depend on the threads. auto and follow become 1 (and say so, on a one-core process too); another
            # count is refused.
            if isinstance(cfg.threads, int) and cfg.threads not in FOLLOW:
                raise ValueError(
                    f"algo.compile=true needs threads=1 on a CPU (threads={cfg.threads}): the compiled loss sums in an "
                    "order that depends on the threads, so the run would not repeat its digits or resume bit for bit"
                )
            threads = cfg.threads = 1
            print("[lf-train] algo.compile=true: threads=1 (a compiled run repeats its digits at one)", file=sys.stderr)
        self.cfg, self.run_dirs, self.seeds, M = cfg, run_dirs, seeds, len(seeds)
        pop_cfg = cfg.copy()
        pop_cfg.experiment.seeds = M
        need = check_memory(pop_cfg)  # before anything is written: a population that cannot fit leaves no dir
        self.locks = RunLocks(run_dirs)  # one writer a run dir, for this process's life (training/lock.py)
        self.loggers = [torchrl_logger(cfg, d) for d in run_dirs]  # next: a bad logger setting fails before work
        if M > 1:
            buffers = f": replay buffers {need / 2**30:.1f} GiB" if need else ""  # on-policy keeps none
            print(f"[lf-train] seeds {seeds} in one process{buffers}", file=sys.stderr)
        warn_if_bf16_is_emulated(algo_precision=cfg.algo.precision, device=cfg.device)
        warn_if_mkl_is_generic(device=cfg.device)
        # follow: the count that trains fastest now, up to the free cores, batch by batch (runtime/threads.py)
        self.cores = Threads() if threads is None else None
        if self.cores is not None:
            time.sleep(0.1)  # a first look at what the other processes use (10 ticks of 10 ms on 2 cores)
            torch.set_num_threads(self.cores.threads())
        else:
            torch.set_num_threads(threads)
            warn_if_cores_are_taken(threads)
        self.threads = threads
        self.parts = parts = build(cfg, seeds)
        self.ckpt_paths = [d / checkpoint.CHECKPOINT for d in run_dirs]
        self.progress, rows = Progress(), [[] for _ in seeds]
        if resume_from is not None:
            self.progress, rows = checkpoint.restore(self.ckpt_paths, resume_from, cfg, parts)
        for run_dir, seed in zip(run_dirs, seeds, strict=True):  # only once the run is accepted
            (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(seed_config(cfg, seed), resolve=True))
        self.max_steps = parts.env.cfg.max_steps
        # Each stretch of training (a process, until a stop) records what trained it; a resumed run keeps all.
        numerics = parts.algorithm.numerics
        prov = provenance(numerics, cfg.algo.precision, seeds, cfg.device, parts.algorithm.compiled)
        here = {**prov, "threads": "follow" if threads is None else threads, "runtime": runtime.applied()}
        here["from_episode"] = self.episodes
        self.stretches = [*earlier_stretches(resume_from), here]
        warn_if_the_footing_changes(self.stretches)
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

    def choose_threads(self, spent: float | None = None, kind: int = 0) -> None:
        """Under `threads: follow`, the thread count for the next batch, from the seconds and kind (updates) of the one
        just run at the current count."""
        if self.cores is not None and (n := self.cores.threads(spent, kind)) != torch.get_num_threads():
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
            rollout = greedy_rollout(policy, env, TRAIN_EVAL_SEED)
            for row, stats in zip(per_seed, per_seed_stats(rollout, env), strict=True):
                row.update({f"eval_{k}": stats[k] for k in EVAL_COLUMNS})
            if exp.channel_curves and env.commands:
                for row, entries in zip(per_seed, curve_entries(rollout, policy, env), strict=True):
                    row.update({f"card_{k}": v for k, v in entries.items()})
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
        finals = per_seed_capture_stats(self.parts.algorithm.policy, self.parts.eval_env, TRAIN_EVAL_SEED, episodes=1)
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


def warn_if_bf16_is_emulated(algo_precision: str, device: str) -> None:
    """One line where bf16 was asked for on a CPU that has no native bf16 matmuls: there it trains slower than fp32
    (`lf-bench train` measures by how much on the machine it runs on)."""
    if algo_precision == "bf16" and torch.device(device).type == "cpu" and native_bf16() is None:
        print(
            f"[lf-train] algo.precision=bf16 on a CPU without native bf16 matmuls ({cpu_model()}: no AMX or "
            "AVX512_BF16): bf16 is emulated here and trains slower than fp32 (`lf-bench train` measures how much); "
            "train in fp32 here. Its digits also differ from a CPU with native bf16",
            file=sys.stderr,
        )


def warn_if_mkl_is_generic(device: str) -> None:
    """One line where MKL runs its generic fp32 code on an AMD CPU (the command line did not load MKL's own kernels,
    lf_torchrl/runtime/mkl.py): there fp32 matmuls run ~1.5x slower."""
    if torch.device(device).type != "cpu" or mkl.cpu_vendor() != "AuthenticAMD" or mkl.mkl_branch() != 0:
        return
    status = runtime.applied().get("mkl_kernels", "called from Python: the lf-* commands load them")
    why = {"loaded": "torch was imported before the command line loaded them"}.get(status, status)
    print(
        f"[lf-train] MKL runs its generic fp32 code on this AMD CPU ({cpu_model()}; {why}): fp32 matmuls run "
        "slower than with MKL's own kernels (lf_torchrl/runtime/mkl.py)",
        file=sys.stderr,
    )


def warn_if_cores_are_taken(threads: int) -> None:
    """One line where other processes already keep a core of those this run's fixed thread count needs busy: there
    the threads wait on each other for a core (3.5-10x slower a round beside one busy process)."""
    free = FreeCores()
    time.sleep(0.1)  # ten ticks of 10 ms: what the other processes use
    if threads > 1 and (n := free.threads()) < threads:
        print(
            f"[lf-train] threads={threads} (fixed for the run) but other processes keep {threads - n} of them busy: "
            f"threads={n} trains faster beside them (the digits follow the count; threads=follow adapts as it goes)",
            file=sys.stderr,
        )


def warn_if_the_footing_changes(stretches: list[dict]) -> None:
    """One line where a resumed run goes on with other digits than it was trained with (another numerics, precision
    or matmul kind): its summary will call the footing mixed."""
    before, now = stretches[-2].get("footing") if len(stretches) > 1 else None, stretches[-1]["footing"]
    if before is not None and before != now:
        gained_mkl = "MKL path" in now and "MKL path" not in before
        hint = " (LF_TORCHRL_MKL_AMD=generic gives MKL's generic code back)" if gained_mkl else ""
        print(
            f"[lf-train] resuming a run trained on footing {before!r} on {now!r}: its footing will be mixed{hint}",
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
