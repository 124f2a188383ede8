"""The training's footing: a tiny run's digits, recorded per matmul kind, fail a change that moves them
until it bumps its algorithm's `numerics` (`Algorithm.numerics`) and records them again
(`python tests/test_footing.py --record`)."""

from lf_torchrl.runtime import prepare_process

prepare_process([], "test_footing")  # before torch, as the lf-* commands: on an AMD CPU, MKL's own kernels

# isort: split
import csv
import hashlib
import json
import sys
import tempfile
import warnings
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir

from lf_torchrl.algorithms import ALGORITHMS
from lf_torchrl.config import CONF_DIR, register_configs
from lf_torchrl.training import checkpoint
from lf_torchrl.training.loop import run
from lf_torchrl.training.provenance import matmul_kind
from runs import TINY, TINY_PPO

DIGITS = Path(__file__).with_name("footing_digits.json")
# MADDPG: one seed in fp32 (the grid's footing), and a two-seed bf16 population of respawn x case 3 (the
# study's); MAPPO and IPPO: a two-seed fp32 population (their study's footing). Each case is held to the
# numerics version of its algorithm. Two threads, as every recorded machine's `threads: auto` gave (a sum may
# split by the threads; the suite's workers each have one core).
CASES = {
    "fp32": [*TINY, "reward=case2", "threads=2"],
    "bf16": [*TINY, "reading=respawn", "reward=case3", "algo.precision=bf16", "experiment.seeds=2", "threads=2"],
    "mappo_fp32": [*TINY_PPO, "algo=mappo", "reward=case1", "experiment.seeds=2", "threads=2"],
    "ippo_fp32": [*TINY_PPO, "algo=ippo", "reward=case1", "experiment.seeds=2", "threads=2"],
}


def numerics(case: str) -> int:
    algo = next((o.split("=", 1)[1] for o in CASES[case] if o.startswith("algo=")), "maddpg")
    return ALGORITHMS[algo].numerics


def tiny_digits(case: str, where: Path) -> dict:
    """Per seed: a digest of the trained weights and the last batch's critic loss, as metrics.csv holds it."""
    register_configs()  # the schemas the YAML files extend
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose(config_name="config", overrides=CASES[case])
    run(cfg, where / "run_seed0")
    out = {"params_sha256": [], "last_loss_critic": []}
    for seed_dir in sorted(where.glob("run_seed*")):
        learned = checkpoint.load(seed_dir / checkpoint.CHECKPOINT)["algorithm"]
        state = (
            learned["loss"]
            if "loss" in learned
            else {f"{part}.{k}": v for part in ("actor", "values") for k, v in learned[part].items()}
        )
        digest = hashlib.sha256()
        for key in sorted(state):
            digest.update(key.encode() + state[key].contiguous().view(torch.uint8).numpy().tobytes())
        out["params_sha256"].append(digest.hexdigest())
        with (seed_dir / "metrics.csv").open() as f:
            out["last_loss_critic"].append(list(csv.DictReader(f))[-1]["loss_critic"])
    return out


@pytest.mark.parametrize("precision", list(CASES))  # the case's name: its precision (and its algorithm)
def test_the_training_makes_the_digits_recorded_for_its_footing(tmp_path: Path, precision: str) -> None:
    got = tiny_digits(precision, tmp_path / "a")
    recorded = json.loads(DIGITS.read_text()).get(matmul_kind(), {}).get(precision)
    if recorded is None:  # a matmul kind never recorded: the digits are its own; it must at least repeat them
        assert tiny_digits(precision, tmp_path / "b") == got
        warnings.warn(
            f"no {precision} digits recorded for {matmul_kind()!r}: record them with python tests/test_footing.py "
            "--record on the commit the study's runs use",
            stacklevel=1,
        )
        return
    assert recorded["numerics"] == numerics(precision), (
        f"the algorithm's numerics is {numerics(precision)} but the recorded digits are of {recorded['numerics']}: "
        "record them again (python tests/test_footing.py --record)"
    )
    assert got == recorded["digits"], (
        f"the training's {precision} digits moved ({matmul_kind()}): if that is meant, bump the algorithm's "
        "numerics (runs trained before and after are then on different footings) and record them again"
    )


def record(cases: list[str]) -> None:
    """Write this machine's digits for `cases` into footing_digits.json (other entries kept)."""
    table = json.loads(DIGITS.read_text()) if DIGITS.is_file() else {}
    for precision in cases:
        with tempfile.TemporaryDirectory() as tmp:
            digits = tiny_digits(precision, Path(tmp))
        table.setdefault(matmul_kind(), {})[precision] = {"numerics": numerics(precision), "digits": digits}
    DIGITS.write_text(json.dumps(table, indent=2, sort_keys=True) + "\n")
    print(f"recorded {matmul_kind()!r} in {DIGITS}")


if __name__ == "__main__" and sys.argv[1:2] == ["--record"]:  # --record [case ...]: all cases by default
    record(sys.argv[2:] or list(CASES))
