"""`lf-bench`: throughput figures as JSON, side by side with the peers, in one run.

    lf-bench env                  # LeaderFollowerEnv vs mpe2's simple_tag_v3
    lf-bench env --compile        # also with the torch.compile'd step kernel
    lf-bench train                # update rounds: one seed fp32 vs 10 seeds fp32 / bf16; projected runs and grid

Progress goes to stderr, the JSON to stdout (and to `--out` if given).
"""

from __future__ import annotations

import argparse
import itertools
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

from lf_torchrl.agents.models import JointLayout
from lf_torchrl.cli import user_errors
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


def round_flops(layout: JointLayout, hidden: tuple[int, ...], batch: int, centralised: bool = True) -> dict:
    """Matmul FLOPs of one update round of one seed, from the layout: forward and backward passes.

    A linear layer [B, i] x [i, o] costs 2 B i o forward; its backward costs as much again for the
    weight gradient and again for the input gradient, where that is needed.
    """
    A = layout.n_agents
    c_obs = layout.joint_obs if centralised else layout.max_obs
    c_act = layout.joint_act if centralised else layout.max_act
    actor = [layout.max_obs, *hidden, layout.max_act]
    rest = [*hidden, 1]  # the critic after its first layer

    def lin(i: int, o: int) -> int:
        return 2 * batch * i * o * A

    actor_fwd = sum(lin(i, o) for i, o in itertools.pairwise(actor))
    rest_fwd = sum(lin(i, o) for i, o in itertools.pairwise(rest))
    critic_fwd = lin(c_obs, hidden[0]) + lin(c_act, hidden[0]) + rest_fwd
    forward = 2 * actor_fwd + 2 * critic_fwd + lin(c_act, hidden[0]) + rest_fwd  # targets, critic, actor, Q(fresh)
    critic_bwd = lin(c_obs, hidden[0]) + lin(c_act, hidden[0]) + 2 * rest_fwd  # dW everywhere, dX past layer 1
    through_critic = lin(c_act, hidden[0]) + rest_fwd  # the actor loss: dX only, critic frozen
    actor_bwd = 2 * actor_fwd - lin(actor[0], actor[1])  # no input gradient for the observations
    return {"forward": forward, "backward": critic_bwd + through_critic + actor_bwd}


def matmul_shapes(
    layout: JointLayout, hidden: tuple[int, ...], batch: int, members: int, centralised: bool = True
) -> list[tuple[int, ...]]:
    """The (batch, m, k, n) of every bmm in a round's forward pass (backward shapes are their transposes)."""
    A = layout.n_agents * members
    actor = [layout.max_obs, *hidden, layout.max_act]
    width = layout.joint_obs + layout.joint_act if centralised else layout.max_obs + layout.max_act
    critic = [width, *hidden, 1]
    return [(A, batch, i, o) for dims in (actor, critic) for i, o in itertools.pairwise(dims)]


def bmm_rate(shapes: list[tuple[int, ...]], dtype: torch.dtype, device: str, reps: int = 20) -> float:
    """GFLOP/s of plain `torch.bmm` over `shapes` and their backward transposes: the limit a round can reach."""
    calls = []
    for b, m, k, n in shapes:
        for x, y in (((b, m, k), (b, k, n)), ((b, m, n), (b, n, k)), ((b, k, m), (b, m, n))):  # fwd, dX, dW
            calls.append((torch.randn(x, device=device, dtype=dtype), torch.randn(y, device=device, dtype=dtype)))
    flops = sum(2 * x.shape[0] * x.shape[1] * x.shape[2] * y.shape[2] for x, y in calls)

    def run(n: int) -> None:
        for _ in range(n):
            for x, y in calls:
                torch.bmm(x, y)
        if device.startswith("cuda"):
            torch.cuda.synchronize()

    run(3)
    return flops * _rate(run, reps, 5) / 1e9


def _train_case(cfg_overrides: list[str], args: argparse.Namespace) -> dict:
    """Run the real loop of one config: per-frame collect/extend and per-round sample costs, and a
    closure timing `n` update rounds on samples drawn from its filled buffers."""
    from hydra import compose, initialize_config_dir
    from torchrl.collectors import Collector

    from lf_torchrl.config import CONF_DIR, register_configs, resolve_defaults
    from lf_torchrl.learner import build, sample_updates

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
        for buffer, block in zip(parts.buffers, batch.select(*parts.stored_keys).reshape(M, -1).unbind(0), strict=True):
            buffer.extend(block)
        times["extend"] += (time.perf_counter() - now) * timed
        if timed:
            now = time.perf_counter()
            sample_updates(parts.buffers, updates_per_batch, algo.batch_size)
            _sync(args.device)
            times["sample"] += time.perf_counter() - now
        tick = time.perf_counter()
    collector.shutdown()
    samples = sample_updates(parts.buffers, args.rounds, algo.batch_size).unbind(0)

    def rounds() -> float:
        """Seconds per update round over `args.rounds` rounds."""
        start = time.perf_counter()
        for sample in samples:
            parts.algorithm.update(sample)
        _sync(args.device)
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


def build_cases(make: Callable, doing: str, args: argparse.Namespace) -> tuple[dict, dict]:
    """The three cases (one seed in fp32, S seeds in fp32 and in bf16: name -> (seeds, precision)), each built
    by `make` from the overrides it implies."""
    S = args.seeds
    cases = {"1_fp32": (1, "fp32"), f"{S}_fp32": (S, "fp32"), f"{S}_bf16": (S, "bf16")}
    built = {}
    for name, (seeds, precision) in cases.items():
        _log(f"{name}: {doing}")
        built[name] = make([f"experiment.seeds={seeds}", f"algo.precision={precision}", *args.overrides], args)
    return cases, built


def alternating(built: dict, timer: str, windows: int, scale: float, unit: str) -> dict[str, list[float]]:
    """Each case's `timer` closure timed in alternating windows, so a drift of the host's speed hits all alike."""
    times = {name: [] for name in built}
    for w in range(windows):
        for name, case in built.items():
            times[name].append(case[timer]())
        _log(f"window {w + 1}/{windows}: " + ", ".join(f"{n} {v[-1] * scale:.2f} {unit}" for n, v in times.items()))
    return times


def _sync(device: str) -> None:
    if device.startswith("cuda"):
        torch.cuda.synchronize()


def train_benchmark(args: argparse.Namespace) -> dict:
    """The update round of one seed in fp32 against S seeds in fp32 and bf16, in one run; projected runs."""
    torch.set_num_threads(args.threads)
    if any(o in ("algo=mappo", "algo=ippo") for o in args.overrides):
        return on_policy_benchmark(args)
    S = args.seeds
    cases, built = build_cases(_train_case, "filling the buffer(s) with the real loop", args)
    per_round = alternating(built, "rounds", args.windows, 1e3, "ms")
    cfg = built["1_fp32"]["cfg"]
    from lf_torchrl.config import make_env

    layout = JointLayout.of(make_env(cfg, num_envs=1))
    hidden, batch = tuple(cfg.algo.hidden), cfg.algo.batch_size
    flops = round_flops(layout, hidden, batch, cfg.algo.centralised)
    seed_flops = flops["forward"] + flops["backward"]
    central = cfg.algo.centralised
    limit = {
        "1_fp32": bmm_rate(matmul_shapes(layout, hidden, batch, 1, central), torch.float32, args.device),
        f"{S}_fp32": bmm_rate(matmul_shapes(layout, hidden, batch, S, central), torch.float32, args.device),
        f"{S}_bf16": bmm_rate(matmul_shapes(layout, hidden, batch, S, central), torch.bfloat16, args.device),
    }
    result: dict = {
        "benchmark": "train",
        "what": "MADDPG update rounds (4 actors + 4 critics per seed, batch 1024) of one seed in fp32 and of "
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
    return result


def _on_policy_case(cfg_overrides: list[str], args: argparse.Namespace) -> dict:
    """One batch collected by the real collector and a closure timing the whole update on it (GAE, epochs)."""
    from hydra import compose, initialize_config_dir
    from torchrl.collectors import Collector

    from lf_torchrl.config import CONF_DIR, register_configs, resolve_defaults
    from lf_torchrl.learner import build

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

    def update() -> float:
        start = time.perf_counter()
        parts.algorithm.update(batch)
        _sync(args.device)
        return time.perf_counter() - start

    update()  # Adam state, allocator, autocast caches
    return {"cfg": cfg, "seeds": M, "update": update, "collect_s": statistics.median(collect[1:]), "frames": frames}


def ppo_shapes(layout: JointLayout, cfg, rows: int, members: int) -> list[tuple[int, ...]]:
    """The (batch, m, k, n) of every bmm of a PPO gradient step's forward (actor and values, all agents)."""
    A = layout.n_agents * members
    actor = [layout.max_obs, *cfg.hidden, 2 * 2 + (layout.act_dims[0] - 2)]
    values = [layout.joint_obs if cfg.centralised else layout.max_obs, *cfg.hidden, 1]
    return [(A, rows, i, o) for dims in (actor, values) for i, o in itertools.pairwise(dims)]


def on_policy_benchmark(args: argparse.Namespace) -> dict:
    """MAPPO / IPPO: the whole loop's frames/s (collect, GAE, epochs) and the update's GFLOP/s against the bmm
    rate at its shapes, one seed in fp32 against S seeds in fp32 and bf16, in alternating windows of one run."""
    S = args.seeds
    cases, built = build_cases(_on_policy_case, "collecting with the real collector", args)
    per_update = alternating(built, "update", args.windows, 1.0, "s")
    cfg = built["1_fp32"]["cfg"]
    from lf_torchrl.config import make_env

    layout = JointLayout.of(make_env(cfg, num_envs=1))
    frames, algo = built["1_fp32"]["frames"], cfg.algo
    rows = frames // algo.minibatches
    step_flops = 3 * sum(2 * b * m * k * n for b, m, k, n in ppo_shapes(layout, algo, rows, 1))  # fwd, dX, dW
    update_flops = step_flops * algo.epochs * algo.minibatches  # one seed; GAE's two value passes left out
    total_frames = cfg.experiment.episodes * make_env(cfg, num_envs=1).cfg.max_steps
    result: dict = {
        "benchmark": "train",
        "what": f"{algo.name}: one collected batch ({cfg.experiment.num_envs} games x {cfg.experiment.steps_per_batch} "
        f"steps a seed) and the whole update on it ({algo.epochs} epochs x {algo.minibatches} minibatches of {rows} "
        f"frames), one seed in fp32 and {S} seeds in fp32 and bf16, timed in alternating windows in one run",
        "update_gflop_per_seed": round(update_flops / 1e9, 3),
        "cases": {},
    }
    base = None
    for name, case in built.items():
        seeds, t = case["seeds"], statistics.median(per_update[name])
        dtype = torch.bfloat16 if cases[name][1] == "bf16" else torch.float32
        limit = bmm_rate(ppo_shapes(layout, algo, rows, seeds), dtype, args.device)
        loop_fps = frames * seeds / (case["collect_s"] + t)  # every seed's frames
        base = base or loop_fps
        gflops = update_flops * seeds / t / 1e9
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
        }
    return result


def _machine() -> dict:
    """What the figures were measured on: a speed is only this machine's scale (bf16 above all)."""
    from lf_torchrl.provenance import cpu_model, matmul_kind, native_bf16

    return {
        "cpu_count": os.cpu_count(),
        "torch_threads": torch.get_num_threads(),
        "torch": torch.__version__,
        "python": platform.python_version(),
        "processor": platform.processor() or platform.machine(),
        "cpu_model": cpu_model(),
        "native_bf16": native_bf16(),  # AMX or AVX512_BF16; None: bf16 matmuls are emulated here
        "matmul": matmul_kind(),
        "cuda": torch.cuda.get_device_name() if torch.cuda.is_available() else None,
    }


@user_errors("lf-bench")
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
    train.add_argument("--batches", type=int, default=2, help="timed collector batches (after the warm-up fill)")
    train.add_argument("--seeds", type=int, default=10, help="S, the population compared with one seed")
    train.add_argument("--rounds", type=int, default=10, help="update rounds per timed window")
    train.add_argument("--windows", type=int, default=7, help="alternating timed windows; the median is reported")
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
