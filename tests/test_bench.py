"""`lf-bench train` (the off-policy loop) and `lf-bench env` on tiny sizes: the JSON they print, alone on
stdout, with figures that hang together (a benchmark's numbers, not its speed, are what a test can hold)."""

import json
import subprocess
import sys

import pytest

from lf_torchrl import bench
from runs import TINY


def test_lf_bench_train_times_the_off_policy_round_and_prints_json_alone(tmp_path) -> None:
    overrides = [o for o in TINY if not o.startswith(("logger", "experiment.eval", "experiment.checkpoint"))]
    out = tmp_path / "train.json"
    argv = ["train", "--seeds", "2", "--windows", "2", "--batches", "1", "--rounds", "2", "--threads", "1"]
    argv.append("--beside-busy")
    cmd = [sys.executable, "-m", "lf_torchrl.bench", *argv, "--out", str(out), *overrides]
    done = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    printed = json.loads(done.stdout)  # stdout is the JSON and nothing else (TorchRL's log lines go to stderr)
    assert printed == json.loads(out.read_text())
    assert list(printed["cases"]) == ["1_fp32", "2_fp32", "2_bf16"]
    for name, case in printed["cases"].items():
        assert case["seeds"] == (1 if name == "1_fp32" else 2) and case["round_ms"] > 0
        assert case["round_ms_per_seed"] * case["seeds"] == pytest.approx(case["round_ms"], rel=0.01)
        assert case["fraction_of_bmm_rate"] > 0 and set(case["breakdown_s_per_paper_run"]) == {
            "collect",
            "extend",
            "sample",
            "update",
        }
        assert all(v >= 0 for v in case["breakdown_s_per_paper_run"].values())
    assert printed["machine"]["torch_threads"] == 1 and "matmul" in printed["machine"]
    assert printed["code"]["overrides"] == overrides and "commit" in printed["code"]  # what was timed
    busy = printed["beside_busy"]  # each round alone and beside one busy process, two windows each
    assert busy["threads"] == 1 and set(busy) == {"threads", *printed["cases"]}
    for name in printed["cases"]:
        case = busy[name]
        assert case["threads_alone"] == case["threads_beside"] == [1, 1]
        assert case["beside_over_alone"] == pytest.approx(
            case["round_ms_beside_busy"] / case["round_ms_alone"], rel=0.02
        )


def test_lf_bench_env_compares_the_env_with_mpe2(capsys) -> None:
    argv = ["env", "--num-envs", "1", "4", "--steps", "50", "--windows", "1", "--mpe2-steps", "50", "--threads", "1"]
    bench.main([*argv, "--beside-busy"])
    printed = json.loads(capsys.readouterr().out)
    assert printed["machine"]["torch_threads"] == 1
    assert set(printed["env_steps_per_s"]) == {"1", "4"} and all(v > 0 for v in printed["env_steps_per_s"].values())
    assert printed["mpe2_env_steps_per_s"] > 0
    assert printed["ratio_vs_mpe2"] == pytest.approx(  # printed to 1 decimal: off by up to 0.05 (2.1 for 2.145)
        printed["env_steps_per_s"]["4"] / printed["mpe2_env_steps_per_s"], rel=0.02, abs=0.051
    )
    busy = printed["beside_busy"]  # the env alone and beside one busy process
    assert set(busy) == {"threads", "1", "4"} and busy["4"]["threads_beside"] == [1]
    assert busy["4"]["beside_over_alone"] == pytest.approx(
        busy["4"]["env_steps_per_s_alone"] / busy["4"]["env_steps_per_s_beside_busy"], rel=0.02, abs=0.0051
    )
