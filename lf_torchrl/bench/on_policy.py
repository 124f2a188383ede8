"""`lf-bench train algo=<an on-policy algorithm>` (MAPPO, IPPO): the on-policy loop's frames/s (collect, GAE,
epochs) and the update's GFLOP/s against the bmm rate at its shapes (`Algorithm.update_cost`)."""

from __future__ import annotations

import argparse
import statistics
import time

import torch

from lf_torchrl.bench.common import alternating, bmm_timer, build_cases, sync


def _on_policy_case(cfg_overrides: list[str], args: argparse.Namespace) -> dict:
    """One batch collected by the real collector and a closure timing the whole update on it (GAE, epochs)."""
    from hydra import compose, initialize_config_dir
    from torchrl.collectors import Collector

    from lf_torchrl.config import CONF_DIR, register_configs, resolve_defaults
    from lf_torchrl.training.build import build

    register_configs()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = resolve_defaults(compose(config_name="config", overrides=[f"device={args.device}", *cfg_overrides]))
    parts = build(cfg)
    M, exp = len(parts.seeds), cfg.experiment
    frames = exp.num_envs * exp.steps_per_batch  # per seed
    collector = Collector(
        parts.env,
        parts.algorithm.policy,
        frames_per_batch=frames * M,
        total_frames=(1 + args.batches) * frames * M,
        device=cfg.device,
        track_traj_ids=False,
        auto_register_policy_transforms=False,
    )
    tick, collect = time.perf_counter(), []
    for batch in collector:  # noqa: B007  (the last one is what the update is timed on)
        collect.append(time.perf_counter() - tick)
        tick = time.perf_counter()
    collector.shutdown()

    algo = cfg.algo
    dtype = torch.bfloat16 if algo.precision == "bf16" else torch.float32
    shapes = type(parts.algorithm).update_cost(algo, parts.env, frames // algo.minibatches)["shapes"](M)
    limit, bmm_rates = bmm_timer(shapes, dtype, cfg.device, reps=5), []

    def update() -> float:
        """The whole update, then plain bmm at its shapes: the limit timed at the same moment of the host."""
        start = time.perf_counter()
        parts.algorithm.update(batch)
        sync(args.device)
        seconds = time.perf_counter() - start
        bmm_rates.append(limit())
        return seconds

    update()  # Adam state, allocator, autocast caches
    bmm_rates.clear()
    collect_s = statistics.median(collect[1:])
    return {
        "cfg": cfg,
        "seeds": M,
        "update": update,
        "collect_s": collect_s,
        "frames": frames,
        "bmm": bmm_rates,
        # the parts `update` times, for a script that times inside them (benchmarks/update_matmuls.py)
        "algorithm": parts.algorithm,
        "env": parts.env,
        "batch": batch,
        "limit": limit,
    }


def on_policy_benchmark(args: argparse.Namespace) -> dict:
    """An on-policy algorithm: the whole loop's frames/s (collect, GAE, epochs) and the update's GFLOP/s against the bmm
    rate at its shapes, one seed in fp32 against S seeds in fp32 and bf16, in alternating windows of one run."""
    S = args.seeds
    cases, built = build_cases(_on_policy_case, "collecting with the real collector", args)
    per_update = alternating(built, "update", args.windows, 1.0, "s")
    cfg = built["1_fp32"]["cfg"]
    frames, algo = built["1_fp32"]["frames"], cfg.algo
    rows = frames // algo.minibatches
    one = built["1_fp32"]
    flops = type(one["algorithm"]).update_cost(algo, one["env"], rows)["flops"]
    total_frames = cfg.experiment.episodes * cfg.env.max_steps
    result: dict = {
        "benchmark": "train",
        "what": f"{algo.name}: one collected batch ({cfg.experiment.num_envs} games x {cfg.experiment.steps_per_batch} "
        f"steps a seed) and the whole update on it ({algo.epochs} epochs x {algo.minibatches} minibatches of {rows} "
        f"frames), one seed in fp32 and {S} seeds in fp32 and bf16, timed in alternating windows in one run",
        "update_gflop_per_seed": round(flops / 1e9, 3),
        "cases": {},
    }
    base = None
    for name, case in built.items():
        seeds, t = case["seeds"], statistics.median(per_update[name])
        limit = statistics.median(case["bmm"])  # timed right after each of its update windows
        loop_fps = frames * seeds / (case["collect_s"] + t)  # every seed's frames
        base = base or loop_fps
        gflops = flops * seeds / t / 1e9
        run_s = total_frames * seeds / loop_fps  # the process, all its seeds
        result["cases"][name] = {
            "seeds": seeds,
            "precision": cases[name][1],
            "collect_s": round(case["collect_s"], 3),
            "update_s": round(t, 3),
            "loop_frames_per_s": round(loop_fps, 1),
            "per_seed_speedup_vs_1_fp32": round(loop_fps / base, 2),
            "update_gflop_per_s": round(gflops, 1),
            "bmm_gflop_per_s_at_these_shapes": round(limit, 1),
            "fraction_of_bmm_rate": round(gflops / limit, 3),
            "projected_run_s": round(run_s, 1),  # experiment.episodes of this config, one process
            "projected_run_s_per_seed": round(run_s / seeds, 1),
            "update_s_windows": [round(v, 3) for v in per_update[name]],
            "bmm_gflop_per_s_windows": [round(v, 1) for v in case["bmm"]],
        }
    return result
