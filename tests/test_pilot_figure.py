"""scripts/ppo_pilot_figure.py: the pilot's table from run dirs with known curves: when a PPO seed first reaches
MADDPG's final captures, MADDPG's per-seed time for the paper's 2.25 M env-steps at its pilot run's pace, and the
one over the other."""

import csv
import importlib.util
import json
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("ppo_pilot_figure", REPO / "scripts" / "ppo_pilot_figure.py")
pilot = importlib.util.module_from_spec(spec)
spec.loader.exec_module(pilot)

COLUMNS = ["batch", "frames", "updates", "wall_s", "frames_per_s", "eval_captures_per_episode",
           "eval_leader_captures_per_episode"]  # fmt: skip


def run_dir(path: Path, seeds: int, rows: list[tuple[int, int, float, float | None]]) -> Path:
    """A run dir whose metrics.csv has (frames a seed, updates, wall s, greedy captures or None) rows."""
    path.mkdir(parents=True)
    with (path / "metrics.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        for i, (frames, updates, wall, captures) in enumerate(rows):
            evals = ["", ""] if captures is None else [captures, captures / 10]
            w.writerow([i + 1, frames, updates, wall, frames * seeds / wall, *evals])
    (path / "summary.json").write_text("{}")
    return path


def test_the_table_gives_each_ppo_seed_its_time_to_maddpgs_final_over_maddpgs_projected_time(tmp_path: Path) -> None:
    grid, out = tmp_path / "grid", tmp_path / "pilot"
    for seed, final in ((0, 50.0), (1, 60.0)):  # the committed grid's final evaluations: the target is 55
        run_dir(grid / f"case2_maddpg_seed{seed}", 1, [(1_125_000, 100, 500.0, 30.0), (2_250_000, 200, 1000.0, final)])
    # MADDPG here: its first update at 50,000 env-steps after 10 s, then 1,000 env-steps/s to 500,000: the paper's
    # 2.25 M would take 10 + 2,200,000 / 1,000 = 2,210 s a seed.
    run_dir(out / "case2_maddpg_seed0", 1, [(50_000, 1, 10.0, None), (250_000, 10, 210.0, 20.0),
                                            (500_000, 20, 460.0, 33.0)])  # fmt: skip
    # MAPPO, two seeds in one process: wall s a seed is half the process's; seed 0 passes 55 at 200,000 env-steps
    # (221 s a seed: 0.1 of 2,210), seed 1 never.
    run_dir(out / "case2_mappo_seed0", 2, [(100_000, 10, 200.0, 40.0), (200_000, 20, 442.0, 56.0)])
    run_dir(out / "case2_mappo_seed1", 2, [(100_000, 10, 200.0, 40.0), (200_000, 20, 442.0, 54.0)])

    pilot.main(out, grid)

    rows = {line.split(" | ")[1]: line for line in (out / "pilot.md").read_text().splitlines() if "| case2 |" in line}
    assert "2.25 M projected: 2,210 s a seed" in rows["maddpg"]
    assert rows["mappo"].endswith("| 200,000, 221; never | 0.10 |")
    data = json.loads((out / "pilot.json").read_text())
    maddpg = data["pilot"]["case2"]["maddpg"][0]
    assert maddpg["env_steps_per_s_per_seed_once_updating"] == 1000.0
    assert data["pilot"]["case2"]["mappo"][0]["seeds_together"] == 2
    assert (out / "fig_pilot.png").stat().st_size > 0


def test_a_maddpg_run_before_its_first_update_is_drawn_but_not_projected(tmp_path: Path) -> None:
    grid, out = tmp_path / "grid", tmp_path / "pilot"
    run_dir(grid / "case1_maddpg_seed0", 1, [(2_250_000, 200, 1000.0, 50.0)])
    run_dir(out / "case1_maddpg_seed0", 1, [(25_000, 0, 5.0, 0.5), (50_000, 0, 10.0, 0.6)])  # still collecting
    run_dir(out / "case1_mappo_seed0", 1, [(100_000, 10, 100.0, 60.0)])

    pilot.main(out, grid)

    rows = {line.split(" | ")[1]: line for line in (out / "pilot.md").read_text().splitlines() if "| case1 |" in line}
    assert rows["maddpg"].endswith("| never | too early to project |")
    assert rows["mappo"].endswith("| 100,000, 100 | - |")
