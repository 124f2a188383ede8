"""scripts/same_digits.py: a replay's metrics.csv against a committed run's, row by row, bit for bit."""

import csv
import importlib.util
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("same_digits", REPO / "scripts" / "same_digits.py")
same_digits = importlib.util.module_from_spec(spec)
spec.loader.exec_module(same_digits)

COLUMNS = ["batch", "wall_s", "frames_per_s", "train_captures_per_episode", "loss_critic", "loss_actor", "eval"]


def metrics(path: Path, rows: list[list], columns: list[str] = COLUMNS) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        csv.writer(f).writerows([columns, *(row[: len(columns)] for row in rows)])
    return path


def test_rows_agree_but_for_the_timing_columns_and_the_first_difference_is_named(tmp_path: Path) -> None:
    committed = [
        [1, 0.3, 75161.3, 8.48, "", "", ""],  # warm-up: no losses yet
        [2, 0.7, 72625.1, 8.53, "", "", ""],
        [3, 6.1, 44655.5, 8.77, "14.690826416015625", "-1.3338168859481812", ""],
        [4, 10.2, 29424.6, 2.05, "14.567695617675781", "5.744014263153076", "0.37"],  # the first evaluation
    ]
    old = metrics(tmp_path / "old.csv", committed)
    faster = [[r[0], r[1] / 3, r[2] * 3, *r[3:]] for r in committed]  # another host's times: the same digits
    got = same_digits.compare(metrics(tmp_path / "same.csv", faster), old)
    assert got == {"rows_same": 4, "rows_same_with_losses": 2, "first_difference": None}

    # the replay stopped before the first evaluation: lf-train has not written that column yet
    stopped = same_digits.compare(metrics(tmp_path / "short.csv", faster[:3], COLUMNS[:-1]), old)
    assert stopped == {"rows_same": 3, "rows_same_with_losses": 1, "first_difference": None}

    moved = [row[:] for row in faster]
    moved[3][4] = "14.567695617675783"  # one ulp's worth in the printed digits of the second update's loss
    got = same_digits.compare(metrics(tmp_path / "moved.csv", moved), old)
    assert got == {
        "rows_same": 3,
        "rows_same_with_losses": 1,
        "first_difference": {"row": 4, "columns": ["loss_critic"]},
    }

    assert same_digits.compare(tmp_path / "none.csv", old)["first_difference"]["row"] == 1  # a seed not written

    first = [row[:] for row in faster]
    first[0][3] = 8.49  # the collection itself differs
    got = same_digits.compare(metrics(tmp_path / "first.csv", first), old)
    assert got["rows_same"] == 0 and got["first_difference"] == {"row": 1, "columns": ["train_captures_per_episode"]}


def test_a_populations_seed_dirs_are_named_as_lf_train_names_them(tmp_path: Path) -> None:
    first = tmp_path / "case2_mappo_seed0"
    assert same_digits.seed_dirs(first, [0, 1, 2]) == [tmp_path / f"case2_mappo_seed{s}" for s in (0, 1, 2)]
    assert same_digits.seed_dirs(tmp_path / "case2_maddpg_seed10", [10]) == [tmp_path / "case2_maddpg_seed10"]
    assert same_digits.seed_dirs(tmp_path / "x_seed11", [11, 12]) == [tmp_path / "x_seed11", tmp_path / "x_seed12"]
    assert same_digits.seed_dirs(tmp_path / "replay", [3, 4]) == [
        tmp_path / "replay" / "seed3",
        tmp_path / "replay" / "seed4",
    ]
