"""`lf-bench train` (the off-policy loop) and `lf-bench env` on tiny sizes: the JSON they print, alone on
stdout, with figures that hang together (a benchmark's numbers, not its speed, are what a test can hold)."""

import json
import subprocess
import sys

import pytest

from lf_torchrl.bench import command as bench
from lf_torchrl.bench.summary import precision_advice, summary
from runs import TINY


def test_lf_bench_train_times_the_off_policy_round_and_prints_json_alone(tmp_path) -> None:
    overrides = [o for o in TINY if not o.startswith(("logger", "experiment.eval", "experiment.checkpoint"))]
    out = tmp_path / "train.json"
    argv = ["train", "--seeds", "2", "--windows", "2", "--batches", "1", "--rounds", "2", "--threads", "1"]
    argv.append("--beside-busy")
    cmd = [sys.executable, "-m", "lf_torchrl.cli", "bench", *argv, "--out", str(out), *overrides]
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
    table = done.stderr[done.stderr.index(summary(printed).splitlines()[0]) :].splitlines()  # the table, last
    assert table == summary(printed).splitlines()
    rows = {line.split()[0]: line.split() for line in table[2:5]}
    for name, case in printed["cases"].items():
        assert rows[name][1:3] == [f"{case['round_ms']:.1f}", f"{case['round_ms_per_seed']:.1f}"]
    assert table[-1].startswith("precision: 2 bf16 seeds train")


def test_lf_bench_env_compares_the_env_with_mpe2(capsys) -> None:
    argv = ["env", "--num-envs", "1", "4", "--steps", "50", "--windows", "1", "--mpe2-steps", "50", "--threads", "1"]
    bench.main([*argv, "--beside-busy"])
    out = capsys.readouterr()
    printed = json.loads(out.out)
    assert summary(printed) in out.err and "x that at 4 games" in out.err
    row = next(ln.split() for ln in out.err.splitlines() if ln.startswith("4 "))  # 4 games: its env-steps/s
    assert row == ["4", f"{printed['env_steps_per_s']['4']:,}"]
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


def _result(fp32_per_seed: float, bf16_per_seed: float, native: str | None) -> dict:
    """An lf-bench train result of three cases, with the per-seed speeds against one fp32 seed given."""
    case = lambda seeds, precision, speed: {  # noqa: E731
        "seeds": seeds, "precision": precision, "round_ms": 10.0 * seeds / speed, "round_ms_per_seed": 10.0 / speed,
        "per_seed_speedup_vs_1_fp32": speed, "fraction_of_bmm_rate": 0.5, "projected_paper_run_s_per_seed": 300.0,
        "projected_grid_h": 3.3,
    }  # fmt: skip
    cases = {"1_fp32": case(1, "fp32", 1.0), "10_fp32": case(10, "fp32", fp32_per_seed)}
    cases["10_bf16"] = case(10, "bf16", bf16_per_seed)
    machine = {"cpu_model": "CPU", "matmul": "AVX512", "native_bf16": native, "torch_threads": 1}
    return {"benchmark": "train", "cases": cases, "machine": machine, "code": {"commit": "0123456789", "dirty": True}}


def test_the_summary_advises_the_precision_from_the_same_run() -> None:
    native = precision_advice(_result(1.2, 1.8, "AMX"))  # bf16 per seed 1.8 / 1.2 = 1.5x the fp32 population's
    assert native == "precision: 10 bf16 seeds train 1.50x faster a seed than 10 fp32 seeds (native bf16: AMX): " + (
        "algo.precision=bf16 pays here"
    )
    emulated = precision_advice(_result(1.5, 0.75, None))  # half the fp32 population's speed
    assert "2.00x slower" in emulated and "bf16 emulated on this CPU" in emulated and "train in fp32 here" in emulated
    lines = summary(_result(1.2, 1.8, "AMX")).splitlines()
    assert lines[0] == "CPU (AVX512), 1 thread, torch None, commit 0123456 dirty"
    assert lines[3].split() == ["10_fp32", "83.3", "8.3", "1.20x", "0.50", "300", "3.30"]
