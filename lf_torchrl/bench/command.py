"""`lf-bench`: throughput figures as JSON, side by side with the peers, in one run.

    lf-bench env                  # LeaderFollowerEnv vs mpe2's simple_tag_v3
    lf-bench env --compile        # also with the torch.compile'd step kernel
    lf-bench train                # update rounds: one seed fp32 vs 10 seeds fp32 / bf16; projected runs and grid

Progress and, at the end, a short table of the figures go to stderr; the JSON to stdout (and to `--out` if given).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import torch

from lf_torchrl.bench.common import machine
from lf_torchrl.bench.env import env_benchmark
from lf_torchrl.bench.off_policy import train_benchmark
from lf_torchrl.bench.on_policy import on_policy_benchmark
from lf_torchrl.bench.summary import summary
from lf_torchrl.cli.errors import user_errors
from lf_torchrl.training.provenance import git_state


def logs_to_stderr() -> None:
    """TorchRL logs to stdout (its storages' "Initialized ..." lines): move it to stderr, so that stdout is the
    JSON alone (`lf-bench train | jq`)."""
    import logging

    import torchrl  # noqa: F401  (installs its handler)

    for handler in logging.getLogger("torchrl").handlers:
        if isinstance(handler, logging.StreamHandler) and handler.stream in (sys.stdout, sys.__stdout__):
            handler.setStream(sys.stderr)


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
    env.add_argument(
        "--threads",
        type=int,
        default=os.cpu_count() or 1,
        help="torch intra-op threads (0: the free cores, the cap of lf-train threads=follow)",
    )
    env.add_argument("--beside-busy", action="store_true", help="also time the env alone and beside one busy process")
    env.add_argument("--out", type=Path, help="also write the JSON here")
    train = sub.add_parser("train", help="frames/s, update rounds/s and the projected time of a paper-protocol run")
    train.add_argument("--batches", type=int, default=2, help="timed collector batches (after the warm-up fill)")
    train.add_argument("--seeds", type=int, default=10, help="S, the population compared with one seed")
    train.add_argument("--rounds", type=int, default=10, help="update rounds per timed window")
    train.add_argument("--windows", type=int, default=7, help="alternating timed windows; the median is reported")
    train.add_argument("--device", default="cpu")
    train.add_argument(
        "--threads",
        type=int,
        default=os.cpu_count() or 1,
        help="torch intra-op threads (0: the free cores, the cap of lf-train threads=follow)",
    )
    train.add_argument(
        "--beside-busy",
        action="store_true",
        help="also time each round alone and beside one busy process, windows alternated (off-policy)",
    )
    train.add_argument("--out", type=Path, help="also write the JSON here")
    train.add_argument("overrides", nargs="*", help="Hydra overrides of the paper config, e.g. experiment.num_envs=200")
    args = parser.parse_args(argv)
    if args.device.startswith("cuda") and not torch.cuda.is_available():
        parser.error(f"--device {args.device}: CUDA is not available on this machine")
    if args.threads < 0:
        parser.error(
            f"--threads {args.threads}: 0 (the free cores, the cap of lf-train threads=follow) or a positive count"
        )
    torch.set_num_threads(args.threads or os.cpu_count() or 1)
    logs_to_stderr()
    if args.what == "env":
        result = env_benchmark(args)
    elif algorithm_named(args.overrides).off_policy:
        result = train_benchmark(args)
    else:  # the on-policy loop
        result = on_policy_benchmark(args)
    commit, dirty = git_state()
    result["code"] = {"commit": commit, "dirty": dirty, "overrides": list(getattr(args, "overrides", []))}
    result["machine"] = machine()
    text = json.dumps(result, indent=2)
    print(text)
    print(summary(result), file=sys.stderr)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")


def algorithm_named(overrides: list[str]) -> type:
    """The algorithm the overrides' config trains (its family picks the benchmark), composed as lf-train would."""
    from hydra import compose, initialize_config_dir

    from lf_torchrl.algorithms import algorithm_class
    from lf_torchrl.config import CONF_DIR, register_configs

    register_configs()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return algorithm_class(compose(config_name="config", overrides=overrides).algo.name)


if __name__ == "__main__":
    main()
