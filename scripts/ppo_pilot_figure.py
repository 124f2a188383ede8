"""A pilot's figure (the on-policy pilot, the max-entropy pilot): greedy captures per episode against env-steps and
per seed, MAPPO, IPPO and MADDPG on the same axes, case 2 and case 1; its data beside it as JSON.

    python scripts/ppo_pilot_figure.py [studies/ppo_pilot] [studies/paper_grid]

Curves are the in-training greedy evaluations (200 games, one episode each, the same games every time) of
each run dir's metrics.csv. Wall time per seed is the process's wall time over the seeds it trained together.
MADDPG's committed grid (`studies/paper_grid`, fp32, one seed a process, trained on another machine) is drawn
dashed on the env-steps axis only: its wall times are another machine's.
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

ORDER = ["case2", "case1", "case3", "noncom"]  # the settings, in the pilot's order
PAPER_STEPS = 2_250_000  # MADDPG's budget: 45,000 episodes of 50 steps
COLORS = {"mappo": "tab:blue", "ippo": "tab:orange", "maddpg": "tab:green", "masac": "tab:red", "isac": "tab:purple"}


def curve(run_dir: Path) -> dict | None:
    """env-steps, wall seconds per seed and greedy captures per episode at each in-training evaluation."""
    metrics, summary = run_dir / "metrics.csv", run_dir / "summary.json"
    if not metrics.is_file():
        return None
    every = list(csv.DictReader(metrics.open()))
    rows = [r for r in every if r.get("eval_captures_per_episode")]
    if not rows:
        return None
    last = rows[-1]  # frames_per_s counts every seed's frames: it tells how many trained together
    seeds = round(float(last["frames_per_s"]) * float(last["wall_s"]) / int(last["frames"]))
    first = next((r for r in every if int(r["updates"]) > 0), every[-1])  # the env-steps/s once updates began
    span = float(every[-1]["wall_s"]) - float(first["wall_s"])
    rate = (int(every[-1]["frames"]) - int(first["frames"])) / span if span > 0 else None  # None: too early to tell
    return {
        "run": str(run_dir),
        "seeds_together": seeds,
        "env_steps": [int(r["frames"]) for r in rows],
        "wall_s_per_seed": [float(r["wall_s"]) / seeds for r in rows],
        "captures_per_episode": [float(r["eval_captures_per_episode"]) for r in rows],
        "leader_captures_per_episode": [float(r["eval_leader_captures_per_episode"]) for r in rows],
        "finished": summary.is_file(),
        "env_steps_per_s_per_seed_once_updating": rate,
        # the paper's 2.25 M env-steps a seed at this run's pace: the time to its first update, the rest at `rate`
        "projected_2_25M_wall_s_per_seed": (float(first["wall_s"]) + (PAPER_STEPS - int(first["frames"])) / rate)
        / seeds
        if rate
        else None,
    }


def main(pilot: Path, grid: Path) -> None:
    data = {}
    for run_dir in sorted(p for p in pilot.iterdir() if p.is_dir()):
        reward, rest = run_dir.name.split("_", 1)
        algo = rest.rsplit("_seed", 1)[0]  # the algorithm, and a variant's suffix if it has one (masac_mlr)
        c = curve(run_dir)
        if c is not None:
            data.setdefault(reward, {}).setdefault(algo, []).append(c)
    committed = {}
    for reward in data:
        for seed in (0, 1):
            c = curve(grid / f"{reward}_maddpg_seed{seed}")
            if c is not None:
                committed.setdefault(reward, []).append(c)
    rewards = sorted(data, key=ORDER.index)
    fig, axes = plt.subplots(len(rewards), 2, figsize=(11, 3.6 * len(rewards)), squeeze=False)
    for row, reward in zip(axes, rewards, strict=True):
        for algo, curves in sorted(data[reward].items()):
            for i, c in enumerate(curves):
                label = f"{algo} ({c['seeds_together']} seeds together)" if i == 0 else None
                base, variant = algo.split("_", 1)[0], "_" in algo  # a variant (masac_mlr): its algorithm's colour
                style = {"color": COLORS.get(base), "ls": "-." if variant else "-", "label": label}
                row[0].plot(c["env_steps"], c["captures_per_episode"], **style)
                row[1].plot(c["wall_s_per_seed"], c["captures_per_episode"], **style)
        for i, c in enumerate(committed.get(reward, [])):
            label = "maddpg, committed fp32 grid (another machine)" if i == 0 else None
            row[0].plot(c["env_steps"], c["captures_per_episode"], "--", color=COLORS["maddpg"], label=label, lw=1)
        row[0].set(xlabel="env-steps per seed", ylabel="greedy captures / episode", title=f"{reward}: samples")
        row[1].set(xlabel="wall time per seed (s), this machine", title=f"{reward}: wall time")
        for ax in row:
            ax.grid(alpha=0.3)
        row[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(pilot / "fig_pilot.png", dpi=110)
    (pilot / "pilot.json").write_text(json.dumps({"pilot": data, "committed_maddpg": committed}, indent=1) + "\n")
    (pilot / "pilot.md").write_text(table(data, committed))
    print(f"{pilot / 'fig_pilot.png'}, {pilot / 'pilot.json'}, {pilot / 'pilot.md'}", file=sys.stderr)


def last(curves: list[dict], key: str, digits: int) -> str:
    return ", ".join(f"{c[key][-1]:.{digits}f}" for c in curves)


def table(data: dict, committed: dict) -> str:
    """Per setting and algorithm: the last greedy evaluation, the leader's part, when (env-steps, wall time per seed)
    each seed first reached the committed MADDPG grid's final captures (its seeds 0-1, 2.25 M), and that time over
    MADDPG's own per-seed time for its 2.25 M env-steps at the pace of the pilot's MADDPG run of the setting."""
    lines = [
        "| setting | algorithm | seeds | env-steps a seed | greedy captures / episode (per seed) | leader's "
        "| first at MADDPG's final: env-steps, wall s a seed | of MADDPG's per-seed time |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for reward in sorted(data, key=ORDER.index):
        target = sum(c["captures_per_episode"][-1] for c in committed.get(reward, [])) / max(len(committed[reward]), 1)
        lines.append(
            f"| {reward} | maddpg, committed grid | {len(committed[reward])} | 2,250,000 | "
            f"{last(committed[reward], 'captures_per_episode', 1)} | "
            f"{last(committed[reward], 'leader_captures_per_episode', 2)} | - | - |"
        )
        maddpg = data[reward].get("maddpg", [])
        paper_s = maddpg[0]["projected_2_25M_wall_s_per_seed"] if maddpg else None
        for algo, curves in sorted(data[reward].items()):
            reached, shares = [], []
            for c in curves:
                hit = next((i for i, v in enumerate(c["captures_per_episode"]) if v >= target), None)
                reached.append("never" if hit is None else f"{c['env_steps'][hit]:,}, {c['wall_s_per_seed'][hit]:.0f}")
                if algo == "maddpg":
                    shares.append(f"2.25 M projected: {paper_s:,.0f} s a seed" if paper_s else "too early to project")
                elif hit is not None and paper_s:
                    shares.append(f"{c['wall_s_per_seed'][hit] / paper_s:.2f}")
            lines.append(
                f"| {reward} | {algo} | {len(curves)} | {curves[0]['env_steps'][-1]:,} | "
                f"{last(curves, 'captures_per_episode', 1)} | "
                f"{last(curves, 'leader_captures_per_episode', 2)} | {'; '.join(reached)} | "
                f"{'; '.join(shares) or '-'} |"
            )
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    args = [Path(a) for a in sys.argv[1:]]
    main(args[0] if args else Path("studies/ppo_pilot"), args[1] if len(args) > 1 else Path("studies/paper_grid"))
