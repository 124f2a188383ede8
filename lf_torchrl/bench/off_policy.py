"""`lf-bench train` for an off-policy algorithm (MADDPG, IDDPG, MASAC, ISAC): update rounds of one seed in fp32
against S seeds in fp32 and bf16, with the collect / extend / sample costs of the real loop, and projected paper
runs; the update's FLOPs and matmul shapes are the algorithm's own (`Algorithm.update_cost`)."""

from __future__ import annotations

import argparse
import statistics
import time

import torch

from lf_torchrl.algorithms import algorithm_class
from lf_torchrl.bench.common import alternating, beside_busy, bmm_rate, build_cases, sync
from lf_torchrl.config import make_env


def _train_case(cfg_overrides: list[str], args: argparse.Namespace) -> dict:
    """Run the real loop of one config: per-frame collect/extend and per-round sample costs, and a
    closure timing `n` update rounds on samples drawn from its filled buffers."""
    from hydra import compose, initialize_config_dir
    from torchrl.collectors import Collector

    from lf_torchrl.config import CONF_DIR, register_configs, resolve_defaults
    from lf_torchrl.training.build import build
    from lf_torchrl.training.replay import extend, sample_updates

    register_configs()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = resolve_defaults(compose(config_name="config", overrides=[f"device={args.device}", *cfg_overrides]))
    parts = build(cfg)
    exp, algo, M = cfg.experiment, cfg.algo, len(parts.seeds)
    frames_per_batch = exp.num_envs * exp.steps_per_batch
    updates_per_batch = frames_per_batch // algo.frames_per_update
    warm = -(-algo.learning_starts // frames_per_batch)  # batches that fill the buffers before updates start
    collector = Collector(
        parts.env,
        parts.algorithm.policy,
        frames_per_batch=frames_per_batch * M,
        total_frames=(warm + args.batches) * frames_per_batch * M,
        device=cfg.device,
        track_traj_ids=False,
        auto_register_policy_transforms=False,
    )
    times = {"collect": 0.0, "extend": 0.0, "sample": 0.0}
    tick = time.perf_counter()
    for i, batch in enumerate(collector):
        timed = i >= warm
        now = time.perf_counter()
        times["collect"] += (now - tick) * timed
        extend(parts.buffers, parts.transitions, batch)
        times["extend"] += (time.perf_counter() - now) * timed
        if timed:
            now = time.perf_counter()
            sample_updates(parts.buffers, parts.transitions, updates_per_batch, algo.batch_size, parts.draws)
            sync(args.device)
            times["sample"] += time.perf_counter() - now
        tick = time.perf_counter()
    collector.shutdown()
    samples = sample_updates(parts.buffers, parts.transitions, args.rounds, algo.batch_size).unbind(0)

    def rounds() -> float:
        """Seconds per update round over `args.rounds` rounds."""
        start = time.perf_counter()
        for sample in samples:
            parts.algorithm.update(sample)
        sync(args.device)
        return (time.perf_counter() - start) / len(samples)

    rounds()  # Adam state, allocator, autocast caches
    frames = args.batches * frames_per_batch  # per seed
    paper_frames = exp.episodes * parts.env.cfg.max_steps
    return {
        "cfg": cfg,
        "seeds": M,
        "rounds": rounds,
        "collect_s_per_frame": times["collect"] / frames,
        "extend_s_per_frame": times["extend"] / frames,
        "sample_s_per_round": times["sample"] / (args.batches * updates_per_batch),
        "paper_frames": paper_frames,
        "paper_rounds": (paper_frames - algo.learning_starts) // algo.frames_per_update,
    }


def train_benchmark(args: argparse.Namespace) -> dict:
    """The update round of one seed in fp32 against S seeds in fp32 and bf16, in one run; projected runs."""
    S = args.seeds
    cases, built = build_cases(_train_case, "filling the buffer(s) with the real loop", args)
    per_round = alternating(built, "rounds", args.windows, 1e3, "ms")
    cfg = built["1_fp32"]["cfg"]
    cost = algorithm_class(cfg.algo.name).update_cost(cfg.algo, make_env(cfg, num_envs=1), cfg.algo.batch_size)
    if not cost:
        raise SystemExit(f"lf-bench train: algo={cfg.algo.name} does not model its update's cost (update_cost)")
    seed_flops, shapes = cost["flops"], cost["shapes"]
    limit = {
        "1_fp32": bmm_rate(shapes(1), torch.float32, args.device),
        f"{S}_fp32": bmm_rate(shapes(S), torch.float32, args.device),
        f"{S}_bf16": bmm_rate(shapes(S), torch.bfloat16, args.device),
    }
    result: dict = {
        "benchmark": "train",
        "what": f"{cfg.algo.name} update rounds (batch {cfg.algo.batch_size}) of one seed in fp32 and of "
        f"{S} seeds trained together (experiment.seeds) in fp32 and bf16, timed in alternating windows in one "
        "run; collect/extend/sample costs from the real lf-train loop of each; projected paper runs and grid",
        "round_gflop_per_seed": round(seed_flops / 1e9, 4),
        "cases": {},
    }
    base = statistics.median(per_round["1_fp32"])
    for name, case in built.items():
        t = statistics.median(per_round[name])
        seeds = case["seeds"]
        run_s = case["paper_frames"] * (case["collect_s_per_frame"] + case["extend_s_per_frame"]) + case[
            "paper_rounds"
        ] * (t + case["sample_s_per_round"])
        gflops = seed_flops * seeds / t / 1e9
        result["cases"][name] = {
            "seeds": seeds,
            "precision": cases[name][1],
            "round_ms": round(t * 1e3, 2),
            "round_ms_per_seed": round(t * 1e3 / seeds, 2),
            "per_seed_speedup_vs_1_fp32": round(base / (t / seeds), 2),
            "gflop_per_s": round(gflops, 1),
            "bmm_gflop_per_s_at_these_shapes": round(limit[name], 1),
            "fraction_of_bmm_rate": round(gflops / limit[name], 3),
            "projected_paper_run_s": round(run_s, 1),  # one process: all its seeds
            "projected_paper_run_s_per_seed": round(run_s / seeds, 1),
            "projected_grid_h": round(
                -(-40 // seeds) * run_s / 3600, 2
            ),  # 4 settings x 10 seeds, one process at a time
            "breakdown_s_per_paper_run": {
                "collect": round(case["paper_frames"] * case["collect_s_per_frame"], 1),
                "extend": round(case["paper_frames"] * case["extend_s_per_frame"], 1),
                "sample": round(case["paper_rounds"] * case["sample_s_per_round"], 1),
                "update": round(case["paper_rounds"] * t, 1),
            },
            "round_ms_windows": [round(v * 1e3, 2) for v in per_round[name]],
        }
    if args.beside_busy:
        result["beside_busy"] = round_beside_busy(built, args)
    return result


def round_beside_busy(built: dict, args: argparse.Namespace) -> dict:
    """Each case's round alone and beside one busy process (issue 25's bound: beside it no worse than 2x)."""
    out = beside_busy(built, "rounds", args.windows, args.threads)
    for case in (v for k, v in out.items() if k != "threads"):
        case["round_ms_alone"] = round(case.pop("s_alone") * 1e3, 2)
        case["round_ms_beside_busy"] = round(case.pop("s_beside_busy") * 1e3, 2)
    return out
