"""A study's cells as its runs record them: `python scripts/study_manifest.py <study dir>` prints the `cells:`
block of its manifest.yaml (reading, reward, algorithm; the seeds; the commits and footings that trained them;
the seeds trained together), read from every run's config.yaml and summary.json, so a manifest's facts about
its runs are never typed."""

from __future__ import annotations

import json
import sys
from collections import defaultdict
from pathlib import Path

import yaml


def cells(study: Path) -> list[dict]:
    found: dict[tuple, dict] = defaultdict(
        lambda: {"seeds": [], "commits": set(), "footings": set(), "processes": set()}
    )
    for cfg_path in sorted(study.rglob("config.yaml")):
        if ".hydra" in cfg_path.parts or not (cfg_path.parent / "summary.json").is_file():
            continue
        cfg = yaml.safe_load(cfg_path.read_text())
        summary = json.loads((cfg_path.parent / "summary.json").read_text())
        prov = summary.get("provenance") or {}
        reward, algo = cfg["reward"]["name"], cfg["algo"]["name"]
        # a variant of a cell (its run dirs named <reward>_<algo>_<variant>_seed<n>, e.g. other settings of a pilot)
        variant = cfg_path.parent.name.rsplit("_seed", 1)[0].removeprefix(f"{reward}_{algo}").removeprefix("_")
        key = ((cfg.get("reading") or {}).get("name", "paper"), reward, algo, variant)
        cell = found[key]
        cell["seeds"].append(int(cfg["seed"]))
        cell["commits"].add((prov.get("commit") or "unrecorded")[:7])
        cell["footings"].add(prov.get("footing", "unrecorded"))
        cell["processes"].add(tuple(summary.get("trained_with_seeds") or [cfg["seed"]]))
    return [
        {
            "reading": r,
            "reward": w,
            "algo": a,
            **({"variant": v} if v else {}),
            "seeds": sorted(c["seeds"]),
            "commits": sorted(c["commits"]),
            "footings": sorted(c["footings"]),
            "processes": [list(p) for p in sorted(c["processes"])],
        }
        for (r, w, a, v), c in sorted(found.items())
    ]


if __name__ == "__main__":
    print(yaml.safe_dump({"cells": cells(Path(sys.argv[1]))}, sort_keys=False, width=120, default_flow_style=None))
