"""torch.compile against eager for the update as it trains, in one process, windows alternated (issue 25: "measure
again on torch 2.13, with and without max-autotune-no-cudagraphs"; issue 24: the PPO update's share of the bmm rate).

What is compiled is the loss's forward: MADDPG's `MADDPGLoss.forward` (targets, critics, actors), or MAPPO's /
IPPO's `objective` (both ensembles, the two `ClipPPOLoss` calls, the value loss, the entropies); through
AOTAutograd its backward with it. Clipping, fused Adam and MADDPG's soft update stay eager (each already a few
foreach kernels).

    python benchmarks/compile_ab.py --algo maddpg [--seeds 1 10] [--modes default max-autotune-no-cudagraphs]
        [--windows 5] [--threads 1] [--global-rng] [overrides ...]
    python benchmarks/compile_ab.py --algo mappo [...]    # experiment=ppo; one update = 10 epochs x 4 minibatches

MADDPG draws its Gumbel noise from each seed's own generator, which torch.compile does not trace: every draw
breaks the graph. `--global-rng` draws from torch's global generator instead, so that the loss is one graph
(timing only: those are not the training's numbers). Prints one JSON line per (seeds, mode).
"""

from __future__ import annotations

from lf_torchrl.runtime import prepare_process

prepare_process([], "compile_ab")  # before torch, as the lf-* commands: on an AMD CPU, MKL's own kernels

# isort: split
import argparse
import json
import statistics
import time

import torch
from hydra import compose, initialize_config_dir

from lf_torchrl.config import CONF_DIR, register_configs, resolve_defaults
from lf_torchrl.training.build import build


def config(algo: str, seeds: int, threads: int, overrides: list[str]):
    register_configs()
    preset = ["experiment=ppo"] if algo in ("mappo", "ippo") else []
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose(
            config_name="config",
            overrides=[f"algo={algo}", *preset, f"experiment.seeds={seeds}", f"threads={threads}", *overrides],
        )
    return resolve_defaults(cfg)


def maddpg_case(cfg) -> dict:
    """MADDPG's learner and a closure timing `update` (s a round) over batches [seeds, batch_size] of its games."""
    cfg.experiment.num_envs = cfg.algo.batch_size  # one step of every game gives a seed's batch
    parts = build(cfg)
    algo = parts.algorithm
    with torch.no_grad():
        td = parts.env.rollout(3, algo.policy, break_when_any_done=False)  # [seeds * games, 3]
    keep = td.select(*parts.transitions.keys)
    batches = [keep[:, t].reshape(len(parts.seeds), -1) for t in range(3)]

    def window(rounds: int = 10) -> float:
        start = time.perf_counter()
        for r in range(rounds):
            algo.update(batches[r % len(batches)])
        return (time.perf_counter() - start) / rounds

    return {"module": algo.loss, "attr": "forward", "window": window, "unit": "ms a round", "scale": 1e3}


def ppo_case(cfg) -> dict:
    """MAPPO's / IPPO's learner on one batch collected by the real collector and a closure timing the whole
    update on it (s: GAE, then epochs x minibatches gradient steps)."""
    from torchrl.collectors import Collector

    from lf_torchrl.algorithms.networks import JointLayout
    from lf_torchrl.algorithms.ppo import ppo_shapes, update_flops
    from lf_torchrl.bench.common import bmm_timer

    parts = build(cfg)
    M, exp, algo = len(parts.seeds), cfg.experiment, cfg.algo
    frames = exp.num_envs * exp.steps_per_batch
    collector = Collector(
        parts.env,
        parts.algorithm.policy,
        frames_per_batch=frames * M,
        total_frames=frames * M,
        track_traj_ids=False,
        auto_register_policy_transforms=False,
    )
    batch = next(iter(collector))
    collector.shutdown()
    layout, rows = JointLayout.of(parts.env), frames // algo.minibatches
    dtype = torch.bfloat16 if algo.precision == "bf16" else torch.float32

    def window() -> float:
        start = time.perf_counter()
        parts.algorithm.update(batch)
        return time.perf_counter() - start

    return {
        "module": parts.algorithm,
        "attr": "objective",
        "window": window,
        "unit": "s an update",
        "scale": 1.0,
        "flops": update_flops(layout, algo, rows) * M,
        "bmm": bmm_timer(ppo_shapes(layout, algo, rows, M), dtype, cfg.device, reps=5),
    }


def global_rng() -> None:
    """Per-seed draws from torch's global generator: no graph break at each draw (timing only)."""
    from lf_torchrl.algorithms import networks as models

    models.draw = lambda sample, shape, generators, like: sample(shape, device=like.device, dtype=like.dtype)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--algo", default="maddpg", choices=["maddpg", "iddpg", "mappo", "ippo"])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 10])
    parser.add_argument("--modes", nargs="+", default=["default", "max-autotune-no-cudagraphs"])
    parser.add_argument("--windows", type=int, default=5)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--global-rng", action="store_true", help="MADDPG: draw from the global generator")
    parser.add_argument("overrides", nargs="*")
    args = parser.parse_args()
    if args.global_rng:
        global_rng()
    for seeds in args.seeds:
        for mode in args.modes:
            cfg = config(args.algo, seeds, args.threads, args.overrides)
            case = (ppo_case if args.algo in ("mappo", "ippo") else maddpg_case)(cfg)
            module, attr = case["module"], case["attr"]
            eager = getattr(module, attr)
            compiled = torch.compile(eager, mode=None if mode == "default" else mode)
            start = time.perf_counter()
            setattr(module, attr, compiled)
            case["window"]()  # compiles
            compile_s = time.perf_counter() - start
            times, limits = {"eager": [], "compiled": []}, []
            for fn in (eager, compiled):  # warm: Adam's state, the allocator
                setattr(module, attr, fn)
                case["window"]()
            for _ in range(args.windows):
                for name, fn in (("eager", eager), ("compiled", compiled)):
                    setattr(module, attr, fn)
                    times[name].append(case["window"]())
                if "bmm" in case:
                    limits.append(case["bmm"]())  # the limit, timed at the same moment of the host
            med = {name: statistics.median(v) for name, v in times.items()}
            row = {
                "algo": args.algo,
                "seeds": seeds,
                "mode": mode,
                "precision": cfg.algo.precision,
                "threads": torch.get_num_threads(),
                "global_rng": args.global_rng,
                "unit": case["unit"],
                "eager": round(med["eager"] * case["scale"], 3),
                "compiled": round(med["compiled"] * case["scale"], 3),
                "speedup": round(med["eager"] / med["compiled"], 3),
                "compile_s": round(compile_s, 1),
                "windows": {n: [round(t * case["scale"], 3) for t in v] for n, v in times.items()},
            }
            if limits:
                bmm = statistics.median(limits)
                row["bmm_gflop_per_s"] = round(bmm, 1)
                for name in ("eager", "compiled"):
                    row[f"fraction_of_bmm_rate_{name}"] = round(case["flops"] / med[name] / 1e9 / bmm, 3)
            print(json.dumps(row), flush=True)
            torch._dynamo.reset()


if __name__ == "__main__":
    main()
