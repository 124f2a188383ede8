"""`lf-bench`: throughput figures as JSON, side by side with the peers, in one run.

    lf-bench env                  # LeaderFollowerEnv vs mpe2's simple_tag_v3
    lf-bench env --compile        # also with the torch.compile'd step kernel
    lf-bench train                # the real training loop: collect, sample, update; projected paper run

Progress goes to stderr, the JSON to stdout (and to `--out` if given).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from lf_torchrl.env.leader_follower import LeaderFollowerEnv


def _log(msg: str) -> None:
    print(f"[lf-bench] {msg}", file=sys.stderr, flush=True)


def _rate(run: Callable[[int], None], steps: int, windows: int) -> float:
    """Median over `windows` timed windows of `steps` calls: calls per second."""
    rates = []
    for _ in range(windows):
        start = time.perf_counter()
        run(steps)
        rates.append(steps / (time.perf_counter() - start))
    return statistics.median(rates)


def bench_lf_env(num_envs: int, steps: int, windows: int, device: str, compile_kernel: bool) -> dict:
    """Env-steps/s of `step_and_maybe_reset` (what a collector calls) with random actions, paper game."""
    start = time.perf_counter()
    env = LeaderFollowerEnv(num_envs=num_envs, device=device, seed=0, compile_kernel=compile_kernel)
    td = env.reset()
    pool = [env.rand_action(td.clone()) for _ in range(8)]  # drawn beforehand: we time the env, not the sampler

    def run(n: int) -> None:
        nonlocal td
        for i in range(n):
            action = pool[i % len(pool)]
            _, td = env.step_and_maybe_reset(action)
        if env.device.type == "cuda":
            torch.cuda.synchronize(env.device)

    run(2 * env.cfg.max_steps)  # warm-up: allocator, compile, and a full episode with its resets
    warmup_s = time.perf_counter() - start
    rate = _rate(run, steps, windows) * num_envs
    return {"env_steps_per_s": rate, "warmup_s": warmup_s}


def bench_mpe2(steps: int, windows: int) -> float:
    """Env-steps/s of mpe2's simple_tag_v3 parallel env: 4 adversaries, 1 prey, 0 obstacles, continuous."""
    from mpe2 import simple_tag_v3

    env = simple_tag_v3.parallel_env(
        num_good=1, num_adversaries=4, num_obstacles=0, max_cycles=50, continuous_actions=True
    )
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    pool = [{a: rng.uniform(0, 1, 5).astype(np.float32) for a in env.possible_agents} for _ in range(8)]

    def run(n: int) -> None:
        for i in range(n):
            _, _, _, truncations, _ = env.step(pool[i % len(pool)])
            if any(truncations.values()):
                env.reset()

    run(100)
    return _rate(run, steps, windows)


def env_benchmark(args: argparse.Namespace) -> dict:
    torch.set_num_threads(args.threads)
    result: dict = {
        "benchmark": "env",
        "what": "env-steps/s: one env-step = every agent of one game acts once. LeaderFollowerEnv."
        "step_and_maybe_reset, random actions drawn beforehand, default game (conf/env/paper.yaml, case1)",
        "env_steps_per_s": {},
        "compiled_env_steps_per_s": {},
        "warmup_s": {},
    }
    for num_envs in args.num_envs:
        # Whole episodes per window, so every window holds its share of resets.
        steps = 50 * max(1, args.steps * 64 // num_envs // 50) if num_envs > 64 else args.steps
        for compiled in (False, True) if args.compile else (False,):
            fig = bench_lf_env(num_envs, steps, args.windows, args.device, compiled)
            key = "compiled_env_steps_per_s" if compiled else "env_steps_per_s"
            result[key][str(num_envs)] = round(fig["env_steps_per_s"])
            result["warmup_s"][f"{num_envs}{'-compiled' if compiled else ''}"] = round(fig["warmup_s"], 2)
            _log(f"num_envs={num_envs} compiled={compiled}: {fig['env_steps_per_s']:,.0f} env-steps/s")
    if not args.compile:
        del result["compiled_env_steps_per_s"]
    mpe2 = bench_mpe2(args.mpe2_steps, args.windows)
    _log(f"mpe2 simple_tag_v3: {mpe2:,.0f} env-steps/s")
    largest = str(max(args.num_envs))
    result["mpe2_env_steps_per_s"] = round(mpe2, 1)
    result["ratio_vs_mpe2"] = round(result["env_steps_per_s"][largest] / mpe2, 1)
    result["ratio_at_num_envs"] = int(largest)
    if args.compile:
        result["compile_speedup"] = {
            n: round(result["compiled_env_steps_per_s"][n] / result["env_steps_per_s"][n], 2)
            for n in result["env_steps_per_s"]
        }
    return result


def train_benchmark(args: argparse.Namespace) -> dict:
    """Time the real loop (`lf_torchrl.train`'s parts) on the paper config and project a full run."""
    from hydra import compose, initialize_config_dir
    from torchrl.collectors import Collector

    from lf_torchrl.config import CONF_DIR, resolve_defaults
    from lf_torchrl.train import build, update

    torch.set_num_threads(args.threads)
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = resolve_defaults(compose(config_name="config", overrides=[f"device={args.device}", *args.overrides]))
    parts = build(cfg)
    exp, algo = cfg.experiment, cfg.algo
    frames_per_batch = exp.num_envs * exp.steps_per_batch
    updates_per_batch = frames_per_batch // algo.frames_per_update
    # Batches that fill the buffer before updates start, then one untimed batch of updates (Adam state,
    # allocator): the projection is of the steady state a 22,000-round run spends its time in.
    warm = -(-algo.learning_starts // frames_per_batch) + 1
    collector = Collector(
        parts.env,
        parts.policy,
        frames_per_batch=frames_per_batch,
        total_frames=(warm + args.batches) * frames_per_batch,
        device=cfg.device,
        track_traj_ids=False,
        auto_register_policy_transforms=False,
    )
    times = {"collect": 0.0, "extend": 0.0, "sample": 0.0, "update": 0.0}
    sync = torch.cuda.synchronize if parts.env.device.type == "cuda" else (lambda: None)
    tick = time.perf_counter()
    for i, batch in enumerate(collector):
        timed = i >= warm
        now = time.perf_counter()
        times["collect"] += (now - tick) * timed
        parts.buffer.extend(batch.select(*parts.stored_keys).reshape(-1))
        times["extend"] += (time.perf_counter() - now) * timed
        if i >= warm - 1 and len(parts.buffer) >= algo.learning_starts:
            now = time.perf_counter()
            samples = parts.buffer.sample(updates_per_batch * algo.batch_size).reshape(updates_per_batch, -1)
            sync()
            times["sample"] += (time.perf_counter() - now) * timed
            now = time.perf_counter()
            for sample in samples.unbind(0):
                update(parts, sample, algo.grad_clip, algo.grad_clip_per_tensor)
            sync()
            if timed:
                times["update"] += time.perf_counter() - now
                done = (i - warm + 1) * updates_per_batch
                _log(f"batch {i - warm + 1}/{args.batches}: {times['update'] / done * 1e3:.1f} ms/update")
        tick = time.perf_counter()
    collector.shutdown()
    frames = args.batches * frames_per_batch
    rounds = args.batches * updates_per_batch
    paper_frames = exp.episodes * parts.env.cfg.max_steps
    paper_rounds = (paper_frames - algo.learning_starts) // algo.frames_per_update
    per_frame = (times["collect"] + times["extend"]) / frames
    per_round = (times["sample"] + times["update"]) / rounds
    return {
        "benchmark": "train",
        "what": "the real lf-train loop on the paper config: Collector over the batched env with the exploring "
        "policy, replay buffer extend/sample, MADDPG updates of all 4 agents (batch 1024) and soft target updates",
        "projected_paper_run_s": round(paper_frames * per_frame + paper_rounds * per_round, 1),
        "env_frames_per_s": round(frames / times["collect"], 1),
        "update_rounds_per_s": round(rounds / times["update"], 2),
        "breakdown_s_per_paper_run": {
            "collect": round(paper_frames * times["collect"] / frames, 1),
            "extend": round(paper_frames * times["extend"] / frames, 1),
            "sample": round(paper_rounds * times["sample"] / rounds, 1),
            "update": round(paper_rounds * times["update"] / rounds, 1),
        },
        "measured": {
            "batches": args.batches,
            "frames": frames,
            "update_rounds": rounds,
            **{k: round(v, 3) for k, v in times.items()},
        },
        "paper_run": {"frames": paper_frames, "update_rounds": paper_rounds, "num_envs": exp.num_envs},
    }


def _machine() -> dict:
    return {
        "cpu_count": os.cpu_count(),
        "torch_threads": torch.get_num_threads(),
        "torch": torch.__version__,
        "python": platform.python_version(),
        "processor": platform.processor() or platform.machine(),
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="lf-bench", description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    sub = parser.add_subparsers(dest="what", required=True)
    env = sub.add_parser("env", help="env-steps/s of LeaderFollowerEnv and of mpe2's simple_tag_v3")
    env.add_argument("--num-envs", type=int, nargs="+", default=[1, 64, 1024, 8192])
    env.add_argument("--steps", type=int, default=400, help="steps per timed window (whole episodes)")
    env.add_argument("--windows", type=int, default=5, help="timed windows; the median is reported")
    env.add_argument("--mpe2-steps", type=int, default=2000)
    env.add_argument("--compile", action="store_true", help="also time the torch.compile'd step kernel")
    env.add_argument("--device", default="cpu")
    env.add_argument("--threads", type=int, default=os.cpu_count() or 1, help="torch intra-op threads")
    env.add_argument("--out", type=Path, help="also write the JSON here")
    train = sub.add_parser("train", help="frames/s, update rounds/s and the projected time of a paper-protocol run")
    train.add_argument("--batches", type=int, default=4, help="timed collector batches (after the warm-up fill)")
    train.add_argument("--device", default="cpu")
    train.add_argument("--threads", type=int, default=os.cpu_count() or 1, help="torch intra-op threads")
    train.add_argument("--out", type=Path, help="also write the JSON here")
    train.add_argument("overrides", nargs="*", help="Hydra overrides of the paper config, e.g. experiment.num_envs=200")
    args = parser.parse_args(argv)
    if args.device.startswith("cuda") and not torch.cuda.is_available():
        parser.error(f"--device {args.device}: CUDA is not available on this machine")
    result = env_benchmark(args) if args.what == "env" else train_benchmark(args)
    result["machine"] = _machine()
    text = json.dumps(result, indent=2)
    print(text)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
