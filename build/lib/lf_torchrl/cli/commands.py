"""The `lf-*` console scripts. Each prepares its process first (`runtime.prepare_process`: it must come before
torch loads), then imports and runs its tool. `python -m lf_torchrl.cli <tool> ...` runs the same.

    lf-train       training/loop.py        one run or a sweep (Hydra)
    lf-evaluate    evaluation/evaluate.py  the paper's evaluation, policy files, videos
    lf-analyze     evaluation/analysis.py  what the commands carry and mean
    lf-report      reporting/report.py     figures, tables and the claims of a sweep or study
    lf-bench       bench/command.py        throughput figures
"""

from __future__ import annotations

import importlib
import sys

TOOLS = {  # tool -> (its main, whether it trains or plays: those get the process tuning)
    "lf-train": ("lf_torchrl.cli.train_app:cli", True),
    "lf-evaluate": ("lf_torchrl.evaluation.evaluate:main", True),
    "lf-analyze": ("lf_torchrl.evaluation.analysis:main", True),
    "lf-report": ("lf_torchrl.reporting.report:main", False),
    "lf-bench": ("lf_torchrl.bench.command:main", True),
}


def run_tool(tool: str) -> None:
    """Prepare the process for `tool` where it plays or trains, then run its main on sys.argv."""
    target, tuned = TOOLS[tool]
    if tuned:
        from lf_torchrl.runtime import prepare_process

        prepare_process(sys.argv[1:], tool)
    module, _, name = target.partition(":")
    getattr(importlib.import_module(module), name)()


def train() -> None:
    run_tool("lf-train")


def evaluate() -> None:
    run_tool("lf-evaluate")


def analyze() -> None:
    run_tool("lf-analyze")


def report() -> None:
    run_tool("lf-report")


def bench() -> None:
    run_tool("lf-bench")
