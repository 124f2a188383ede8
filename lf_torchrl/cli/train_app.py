"""`lf-train`'s Hydra app: compose the config, tune the process (`runtime`), run (`training.loop.run`).

Imported by `lf_torchrl.cli.commands.train` after the process is prepared (torch loads with this module), and by
a launcher's worker processes, which unpickle `main` from here.
"""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from lf_torchrl import runtime
from lf_torchrl.cli.errors import exit_2_if_a_job_failed, user_errors
from lf_torchrl.config import CONF_DIR, register_configs
from lf_torchrl.training.loop import run

register_configs()  # the config schemas, in Hydra's ConfigStore before the app composes


@hydra.main(config_path=str(CONF_DIR), config_name="config", version_base="1.3")
@user_errors("lf-train")
def main(cfg: DictConfig) -> None:
    runtime.apply(cfg.runtime)  # a launcher's worker: what the command line did in its own process
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    out = run(cfg, run_dir)
    if out is not None and not (isinstance(out, list) and None in out):  # finished, not stopped
        here = run_dir.relative_to(Path.cwd()) if run_dir.is_relative_to(Path.cwd()) else run_dir
        seeds = f" (+{len(out) - 1} seeds beside it)" if isinstance(out, list) else ""
        print(f"[lf-train] done: {here}{seeds}; next: lf-evaluate run={here}, lf-analyze run={here}", file=sys.stderr)


cli = exit_2_if_a_job_failed(main)
