"""`lf-bench env`: env-steps/s of LeaderFollowerEnv against mpe2's simple_tag_v3, the physics peer."""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from lf_torchrl.bench.common import beside_busy, log, rate
from lf_torchrl.env.leader_follower import LeaderFollowerEnv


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

    def window() -> float:
        """Seconds of `steps` steps."""
        tick = time.perf_counter()
        run(steps)
        return time.perf_counter() - tick

    run(2 * env.cfg.max_steps)  # warm-up: allocator, compile, and a full episode with its resets
    warmup_s = time.perf_counter() - start
    steps_per_s = rate(run, steps, windows) * num_envs
    return {"env_steps_per_s": steps_per_s, "warmup_s": warmup_s, "window": window, "steps": steps}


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
    return rate(run, steps, windows)


def env_benchmark(args: argparse.Namespace) -> dict:
    result: dict = {
        "benchmark": "env",
        "what": "env-steps/s: one env-step = every agent of one game acts once. LeaderFollowerEnv."
        "step_and_maybe_reset, random actions drawn beforehand, default game (conf/env/paper.yaml, case1)",
        "env_steps_per_s": {},
        "compiled_env_steps_per_s": {},
        "warmup_s": {},
    }
    windows = {}  # num_envs -> a closure timing one window of the eager env, for --beside-busy
    for num_envs in args.num_envs:
        # Whole episodes per window, so every window holds its share of resets.
        steps = 50 * max(1, args.steps * 64 // num_envs // 50) if num_envs > 64 else args.steps
        for compiled in (False, True) if args.compile else (False,):
            fig = bench_lf_env(num_envs, steps, args.windows, args.device, compiled)
            key = "compiled_env_steps_per_s" if compiled else "env_steps_per_s"
            result[key][str(num_envs)] = round(fig["env_steps_per_s"])
            result["warmup_s"][f"{num_envs}{'-compiled' if compiled else ''}"] = round(fig["warmup_s"], 2)
            log(f"num_envs={num_envs} compiled={compiled}: {fig['env_steps_per_s']:,.0f} env-steps/s")
            if not compiled:
                windows[str(num_envs)] = {"window": fig["window"], "env_steps": fig["steps"] * num_envs}
    if not args.compile:
        del result["compiled_env_steps_per_s"]
    mpe2 = bench_mpe2(args.mpe2_steps, args.windows)
    log(f"mpe2 simple_tag_v3: {mpe2:,.0f} env-steps/s")
    largest = str(max(args.num_envs))
    result["mpe2_env_steps_per_s"] = round(mpe2, 1)
    result["ratio_vs_mpe2"] = round(result["env_steps_per_s"][largest] / mpe2, 1)
    result["ratio_at_num_envs"] = int(largest)
    if args.compile:
        result["compile_speedup"] = {
            n: round(result["compiled_env_steps_per_s"][n] / result["env_steps_per_s"][n], 2)
            for n in result["env_steps_per_s"]
        }
    if args.beside_busy:
        result["beside_busy"] = env_beside_busy(windows, args)
    return result


def env_beside_busy(built: dict, args: argparse.Namespace) -> dict:
    """The eager env's env-steps/s alone and beside one busy process, windows alternated."""
    out = beside_busy(built, "window", args.windows, args.threads)
    for n, case in ((k, v) for k, v in out.items() if k != "threads"):
        case["env_steps_per_s_alone"] = round(built[n]["env_steps"] / case.pop("s_alone"))
        case["env_steps_per_s_beside_busy"] = round(built[n]["env_steps"] / case.pop("s_beside_busy"))
    return out
