"""`lf-report emergence=<folder>`: when does a language form? The channel card of every seed at every in-training
evaluation (runs trained with `experiment.channel_curves=true`), against env-steps, a column (setting x algorithm)
at a time, beside the same card of the column's seeds at their initial weights.

A seed *signals* at an evaluation when I(command; the prey's bearing from each follower) is above its permutation
null's 95th percentile and above that of every one of the column's untrained teams, and *is listened to* when its
followers' causal influence (the mean distance a command moves their greedy force, the policy held at the state)
is above every untrained team's. An untrained network's output already moves with its inputs (its leader's
command with the prey's bearing, its followers' force with the command), so the untrained teams are the bar.
A protocol *has formed* from the evaluation on which both hold at it and at every later one. Written to
`<folder>/emergence.md` and `<folder>/fig_emergence_<algo>.png`.
"""

from __future__ import annotations

import csv
import statistics
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import yaml

SIGNAL, LISTEN = "signalling_bearing", "influence"
DRAWN = (  # (entry, its axis): a column of the figure each
    ("signalling_bearing", "signalling: I(command; prey bearing), bits"),
    ("coordination", "coordination: I(command_t; follower force_t+1), bits"),
    ("influence", "causal influence: force moved, per command"),
    ("influence_kl", "causal influence: I(uniform command; action), bits"),
)


@dataclass
class Curve:
    """One seed's card at each in-training evaluation (entries without their `card_` prefix)."""

    run: Path
    reward: str
    algo: str
    seed: int
    frames: list[int]
    entries: dict[str, list[float]] = field(default_factory=dict)


def load_curves(folder: Path) -> dict[tuple[str, str], list[Curve]]:
    """Every run under `folder` whose metrics.csv has card_* columns, by (setting, algorithm), in seed order."""
    found: dict[tuple[str, str], list[Curve]] = defaultdict(list)
    for metrics in sorted(folder.rglob("metrics.csv")):
        with metrics.open() as f:
            rows = [r for r in csv.DictReader(f) if r.get("card_signalling_bearing")]
        if not rows:
            continue
        config_path = metrics.parent / "config.yaml"
        if not config_path.is_file():
            raise FileNotFoundError(f"{metrics.parent}: a run with card_* columns but no config.yaml")
        cfg = yaml.safe_load(config_path.read_text())
        curve = Curve(metrics.parent, cfg["reward"]["name"], cfg["algo"]["name"], int(cfg["seed"]), [])
        curve.frames = [int(r["frames"]) for r in rows]
        keys = [k.removeprefix("card_") for k in rows[0] if k.startswith("card_")]
        curve.entries = {k: [float(r[f"card_{k}"]) for r in rows] for k in keys}
        found[(curve.reward, curve.algo)].append(curve)
    return {k: sorted(v, key=lambda c: c.seed) for k, v in found.items()}


def untrained_entries(curve: Curve) -> dict[str, float]:
    """The card of `curve`'s seed at its initial weights, on the games its in-training evaluations play."""
    from lf_torchrl.algorithms import ALGORITHMS
    from lf_torchrl.config import runnable_here, saved_config
    from lf_torchrl.env.leader_follower import LeaderFollowerEnv
    from lf_torchrl.evaluation.captures import greedy_rollout
    from lf_torchrl.evaluation.channel import curve_entries
    from lf_torchrl.training.build import TRAIN_EVAL_SEED

    cfg = runnable_here(saved_config(yaml.safe_load((curve.run / "config.yaml").read_text())), "lf-report")
    games = cfg.experiment.eval_games
    env = LeaderFollowerEnv(cfg.env, cfg.reward, 0, num_envs=games, device=cfg.device, seed=[TRAIN_EVAL_SEED])
    team = ALGORITHMS[cfg.algo.name].team(cfg.algo, env, [curve.seed])
    return curve_entries(greedy_rollout(team.policy, env, TRAIN_EVAL_SEED), team.policy, env)[0]


def signals(curve: Curve, bar: float) -> list[bool]:
    """At each evaluation: is its signalling above its permutation null and above `bar`?"""
    e = curve.entries
    return [s > max(n, bar) for s, n in zip(e[SIGNAL], e[f"{SIGNAL}_null95"], strict=True)]


def listened(curve: Curve, bar: float) -> list[bool]:
    """At each evaluation: is its followers' causal influence above `bar`?"""
    return [i > bar for i in curve.entries[LISTEN]]


def formed_from(curve: Curve, bars: dict[str, float]) -> list[bool]:
    """At each evaluation: does the seed signal and is it listened to (each above its bar)?"""
    heard = listened(curve, bars[LISTEN])
    return [s and li for s, li in zip(signals(curve, bars[SIGNAL]), heard, strict=True)]


def onset(flags: list[bool], frames: list[int]) -> int | None:
    """The env-steps of the first evaluation from which `flags` holds to the end (None: not at the end)."""
    if not flags or not flags[-1]:
        return None
    i = len(flags) - 1
    while i > 0 and flags[i - 1]:
        i -= 1
    return frames[i]


def first(flags: list[bool], frames: list[int]) -> int | None:
    return next((f for ok, f in zip(flags, frames, strict=True) if ok), None)


def column_summary(curves: list[Curve], untrained: list[dict[str, float]]) -> dict:
    """A column's emergence: the listening bar, each seed's onsets, and how many seeds form a protocol."""
    bars = {key: max(u[key] for u in untrained) for key in (SIGNAL, LISTEN)}
    seeds = []
    for c in curves:
        seeds.append(
            {
                "seed": c.seed,
                "signals_first": first(signals(c, bars[SIGNAL]), c.frames),
                "listened_first": first(listened(c, bars[LISTEN]), c.frames),
                "formed_from": onset(formed_from(c, bars), c.frames),
                "final": {k: v[-1] for k, v in c.entries.items()},
            }
        )
    both = [s for s in seeds if s["signals_first"] is not None and s["listened_first"] is not None]
    return {
        "bars": bars,
        "untrained": untrained,
        "seeds": seeds,
        "formed": sum(s["formed_from"] is not None for s in seeds),
        "signalling_first": sum(s["signals_first"] < s["listened_first"] for s in both),
        "listening_first": sum(s["listened_first"] < s["signals_first"] for s in both),
        "together": sum(s["listened_first"] == s["signals_first"] for s in both),
    }


def figure(algo: str, cells: dict[str, tuple[list[Curve], dict]], path: Path) -> None:
    """One row a setting, one column an entry (and the share of seeds with a protocol formed), seeds as lines."""
    from lf_torchrl.reporting.figures import pyplot, save_figure

    plt = pyplot()
    drawn = [(k, label) for k, label in DRAWN if any(k in c.entries for cs, _ in cells.values() for c in cs)]
    fig, axes = plt.subplots(len(cells), len(drawn) + 1, figsize=(3.6 * (len(drawn) + 1), 2.8 * len(cells)))
    axes = axes.reshape(len(cells), -1)
    for row, (reward, (curves, summary)) in zip(axes, sorted(cells.items()), strict=True):
        for ax, (key, label) in zip(row, drawn, strict=False):
            for c in curves:
                if key in c.entries:
                    ax.plot(c.frames, c.entries[key], lw=0.8, alpha=0.7)
                if f"{key}_null95" in c.entries:
                    ax.plot(c.frames, c.entries[f"{key}_null95"], color="grey", lw=0.5, ls=":")
            untrained = [u[key] for u in summary["untrained"] if key in u]
            if untrained:
                ax.axhspan(min(untrained), max(untrained), color="grey", alpha=0.2, lw=0)
            ax.set_title(f"{reward}: {label}", fontsize=7)
            ax.set_xlabel("env-steps a seed", fontsize=7)
            ax.tick_params(labelsize=6)
        frames = sorted({f for c in curves for f in c.frames})
        both = [dict(zip(c.frames, formed_from(c, summary["bars"]), strict=True)) for c in curves]
        share = [sum(b.get(f, False) for b in both) / len(curves) for f in frames]
        row[-1].step(frames, share, where="post", color="black")
        row[-1].set_ylim(-0.05, 1.05)
        row[-1].set_title(f"{reward}: share of seeds signalling and listened to", fontsize=7)
        row[-1].set_xlabel("env-steps a seed", fontsize=7)
        row[-1].tick_params(labelsize=6)
    fig.suptitle(f"{algo}: the channel card during training (grey band: the untrained teams; dotted: null 95%)")
    save_figure(plt, fig, path, dpi=110)


def _steps(x: int | None) -> str:
    return "-" if x is None else f"{x:,}"


def emergence_md(folder: Path, summaries: dict[tuple[str, str], dict]) -> str:
    lines = [
        f"# Emergence: `{folder}`",
        "",
        "The channel card of each seed at each in-training evaluation. A seed signals when I(command; prey "
        "bearing) is above its permutation null's 95th percentile and above every untrained team's of the column "
        "(an untrained leader's command already varies with what it sees); it is listened to when its followers' "
        "causal influence is above every untrained team's; a protocol has formed from the evaluation on which both "
        "hold to the end. Onsets in env-steps a seed (median over the seeds that reach them).",
        "",
        "| setting | algo | seeds | bars: signalling, influence | signals from (median) | listened to from (median) | "
        "signalling first / listening first / together | protocol formed by the end |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for (reward, algo), s in sorted(summaries.items()):
        seeds = s["seeds"]

        def median(key: str, seeds=seeds) -> str:
            got = [x[key] for x in seeds if x[key] is not None]
            return f"{statistics.median(got):,.0f} ({len(got)} seeds)" if got else "none"

        lines.append(
            f"| {reward} | {algo} | {len(seeds)} | {s['bars'][SIGNAL]:.3f}, {s['bars'][LISTEN]:.3f} | "
            f"{median('signals_first')} | "
            f"{median('listened_first')} | {s['signalling_first']} / {s['listening_first']} / {s['together']} | "
            f"{s['formed']} of {len(seeds)} |"
        )
    lines += ["", "Each seed: when it first signals, is first listened to, and forms a protocol (env-steps).", ""]
    lines += [
        "| setting | algo | seed | signals | listened to | formed from | final signalling bits | final influence |"
    ]
    lines += ["| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for (reward, algo), s in sorted(summaries.items()):
        for x in s["seeds"]:
            lines.append(
                f"| {reward} | {algo} | {x['seed']} | {_steps(x['signals_first'])} | {_steps(x['listened_first'])} | "
                f"{_steps(x['formed_from'])} | {x['final'][SIGNAL]:.3f} | {x['final'][LISTEN]:.3f} |"
            )
    return "\n".join(lines) + "\n"


def write_emergence(folder: Path) -> dict[tuple[str, str], dict]:
    """emergence.md, emergence.json and one figure an algorithm, from the runs under `folder`."""
    import json

    curves = load_curves(folder)
    if not curves:
        raise FileNotFoundError(
            f"emergence={folder}: no run under it with card_* columns (train with experiment.channel_curves=true)"
        )
    summaries = {cell: column_summary(cs, [untrained_entries(c) for c in cs]) for cell, cs in curves.items()}
    (folder / "emergence.md").write_text(emergence_md(folder, summaries))
    (folder / "emergence.json").write_text(
        json.dumps({f"{r}/{a}": s for (r, a), s in sorted(summaries.items())}, indent=2) + "\n"
    )
    for algo in sorted({a for _, a in curves}):
        cells = {r: (curves[(r, a)], summaries[(r, a)]) for r, a in curves if a == algo}
        figure(algo, cells, folder / f"fig_emergence_{algo}.png")
    return summaries
