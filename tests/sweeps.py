"""Synthetic run dirs with known answers, for the report and readings-study tests."""

import csv
import json
from pathlib import Path

import yaml


def synthetic_run(
    sweep: Path, setting: str, seed: int, per_100k: int, leader: float, finished=True, evaluated=True, algo="maddpg"
) -> Path:
    """A finished run dir as lf-report reads it (config, metrics, summary, eval with one trajectory), whose
    greedy evaluation made `per_100k` captures per 100,000 steps, the leader `leader` of them; `finished` and
    `evaluated` leave out summary.json / eval.json."""
    run = sweep / f"{setting}_{algo}_seed{seed}"
    run.mkdir(parents=True)
    cfg = {"reward": {"name": setting}, "algo": {"name": algo}, "seed": seed, "curriculum": {"episodes": 5000}}
    (run / "config.yaml").write_text(yaml.safe_dump(cfg))
    with (run / "metrics.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, ["episodes", "eval_captures_per_episode"])
        w.writeheader()
        for i, ep in enumerate((2500, 5000, 7500, 10000)):
            w.writerow({"episodes": ep, "eval_captures_per_episode": per_100k / 2000 * (i + 1) / 4})
    if not finished:
        return run
    (run / "summary.json").write_text(json.dumps({"episodes": 10000, "wall_s": 100.0 * (seed + 1)}))
    if not evaluated:
        return run
    per_episode = per_100k / 2000
    path = {
        "leader": [[0.1 * t, 0.0] for t in range(5)],
        "prey": [[0.0, 0.1 * t] for t in range(5)],
        "followers": [[[0.5, 0.1 * t], [-0.5, 0.1 * t], [0.0, -0.5]] for t in range(5)],
        "sees": [[t > 2, False, True] for t in range(5)],
    }
    trained = {
        "captures": per_100k,
        "steps": 100_000,
        "captures_per_episode": per_episode,
        "leader_captures_per_episode": leader * per_episode,
        "trajectories": [path],
    }
    random = {"captures": 50, "steps": 100_000, "captures_per_episode": 0.025, "leader_captures_per_episode": 0.01}
    evaluation = {"trained": trained, "random": random, "trained_episodes": 10000, "eval_wall_s": 0.5}
    (run / "eval.json").write_text(json.dumps(evaluation))
    return run
