"""The figures of `lf-report` (paper Figs. 4-6, learning curves, the channel) from a sweep's runs.

Each takes what `lf_torchrl.reporting.results` computed and writes one PNG; matplotlib is imported only here.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from lf_torchrl.reporting.results import SETTINGS, Run, mean_ci


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(plt, fig, path: Path, dpi: int) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def fig4(table: dict[str, dict], path: Path) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    for i, setting in enumerate(SETTINGS):
        values = table[setting]["captures_per_100k"]
        if not values:
            continue
        mean, ci = mean_ci(values)
        ax.bar(i, mean, color="#9bb7d4" if setting != "noncom" else "#cccccc", yerr=ci, capsize=6)
        ax.scatter(i + np.linspace(-0.2, 0.2, len(values)), values, color="black", s=12, zorder=3)
    ax.set_xticks(range(len(SETTINGS)), ["Case 1", "Case 2", "Case 3", "non-COM"])
    ax.set_ylabel("captures per 100,000 steps")
    ax.set_title("Captures per setting: mean, 95% CI over seeds, each seed")
    save_figure(plt, fig, path, 120)


def fig5(table: dict[str, dict], path: Path) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    shares = [table[s]["leader_share"] for s in SETTINGS]  # NaN: no run, or no capture at all
    leader = [0.0 if math.isnan(s) else s for s in shares]
    followers = [0.0 if math.isnan(s) else 1.0 - s for s in shares]
    ax.bar(range(4), leader, color="#7b2d8e", label="leader")
    ax.bar(range(4), followers, bottom=leader, color="#d62728", label="followers")
    ax.set_xticks(range(4), ["Case 1", "Case 2", "Case 3", "non-COM"])
    ax.set_ylabel("share of captures")
    ax.set_ylim(0, 1)
    ax.legend(loc="upper right")
    ax.set_title("Who captures: leader vs followers")
    save_figure(plt, fig, path, 120)


def fig6(runs: list[Run], path: Path) -> None:
    plt = pyplot()
    fig, axes = plt.subplots(1, 4, figsize=(16, 4.4))
    for ax, setting in zip(axes, SETTINGS, strict=True):
        good = sorted((r for r in runs if r.reward == setting and r.eval is not None), key=lambda r: r.seed)
        ax.set_title({"noncom": "non-COM"}.get(setting, setting.replace("case", "Case ")))
        ax.set_xlim(-1.3, 1.3)
        ax.set_ylim(-1.3, 1.3)
        ax.set_aspect("equal")
        ax.add_patch(plt.Rectangle((-0.9, -0.9), 1.8, 1.8, fill=False, ls=":", color="grey"))
        if not good or not good[0].eval["trained"].get("trajectories"):
            ax.text(0, 0, "no run", ha="center")
            continue
        path_ = good[0].eval["trained"]["trajectories"][0]
        leader, prey = np.array(path_["leader"]), np.array(path_["prey"])
        followers, sees = np.array(path_["followers"]), np.array(path_["sees"], dtype=bool)  # [T, n, 2], [T, n]
        ax.plot(*leader.T, color="#7b2d8e", lw=1.5)
        ax.plot(*prey.T, color="#2ca02c", lw=1.5)
        starts = np.concatenate([leader[:1], prey[:1], followers[0]])
        ax.scatter(*starts.T, s=14, facecolors="none", edgecolors="grey", zorder=3)  # where the episode began
        for j in range(followers.shape[1]):
            for t in range(len(followers) - 1):
                ax.plot(*followers[t : t + 2, j].T, color="#d62728" if sees[t, j] else "black", lw=1.0)
        ax.text(-1.25, 1.15, f"seed {good[0].seed}", fontsize=8)
    fig.suptitle("Movement loci, one greedy episode: leader purple, prey green, follower red while it sees the prey")
    save_figure(plt, fig, path, 110)


def learning_curves(runs: list[Run], path: Path) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    curriculum = 0
    for setting, color in zip(SETTINGS, ("C0", "C1", "C2", "grey"), strict=True):
        curves = [r.curve for r in runs if r.reward == setting and r.problem is None and r.curve]
        if not curves:
            continue
        curriculum = max([curriculum] + [r.curriculum_episodes for r in runs if r.reward == setting])
        length = min(len(c) for c in curves)
        x = np.array([p[0] for p in curves[0][:length]])
        y = np.array([[p[1] for p in c[:length]] for c in curves])  # [seeds, points]
        mean = y.mean(0)
        ci = [mean_ci(list(col))[1] for col in y.T]
        ax.plot(x, mean, color=color, label=f"{setting} ({len(curves)} seeds)")
        ax.fill_between(x, mean - ci, mean + ci, color=color, alpha=0.2)
    if curriculum:
        ax.axvline(curriculum, color="black", ls="--", lw=1)
        ax.text(curriculum, ax.get_ylim()[1] * 0.95, " curriculum ends", fontsize=8, va="top")
    ax.set_xlabel("training episodes")
    ax.set_ylabel("greedy captures per episode")
    ax.legend(fontsize=8)
    save_figure(plt, fig, path, 120)


def fig_interventions(table: dict[str, dict[str, tuple[float, float]]], path: Path) -> None:
    """Capture change per intervention and setting (`results.intervention_table`), 95% CI bars."""
    plt = pyplot()
    keys = list(next(iter(table.values())))
    fig, ax = plt.subplots(figsize=(10, 4.6))
    width = 0.8 / len(keys)
    for i, key in enumerate(keys):
        xs = [j + i * width for j, s in enumerate(SETTINGS) if s in table]
        means = [table[s][key][0] for s in SETTINGS if s in table]
        cis = [table[s][key][1] for s in SETTINGS if s in table]
        ax.bar(xs, means, width, yerr=cis, capsize=2, label=key.replace("/push_", ", push "))
    ax.axhline(0, color="black", lw=0.8)
    ax.set_xticks([j + 0.4 - width / 2 for j in range(len(SETTINGS))], ["Case 1", "Case 2", "Case 3", "non-COM"])
    ax.set_ylabel("change in captures per episode")
    ax.set_title("Command interventions vs the unmodified policy (95% CI over seeds)")
    ax.legend(fontsize=7, ncol=4, loc="upper center", bbox_to_anchor=(0.5, -0.1))  # below: bars reach the bottom
    save_figure(plt, fig, path, 120)


def fig_command_meaning(runs: list[Run], path: Path) -> None:
    """Per COM setting: how often each command is sent, and the followers' mean force on hearing it."""
    plt = pyplot()
    from lf_torchrl.env.leader_follower import COMMANDS

    fig, axes = plt.subplots(2, 3, figsize=(13, 7))
    for col, setting in enumerate(SETTINGS[:3]):
        found = [r.analysis["meaning"] for r in runs if r.reward == setting and r.analysis and r.analysis["meaning"]]
        top, bottom = axes[0, col], axes[1, col]
        top.set_title(setting.replace("case", "Case "))
        if not found:
            top.text(0.5, 0.5, "no analysis", ha="center")
            continue
        freq = np.mean([f["command_frequency"] for f in found], 0)
        top.bar(range(len(COMMANDS)), freq, color="#7b2d8e")
        top.set_xticks(range(len(COMMANDS)), COMMANDS, rotation=45, fontsize=7)
        top.set_ylabel("share of steps sent")
        for c, name in enumerate(COMMANDS):
            forces = [
                np.mean(f["follower_mean_force_given_heard_command"][str(c)], 0)
                for f in found
                if str(c) in f["follower_mean_force_given_heard_command"]
            ]
            if forces:
                fx, fy = np.mean(forces, 0)
                bottom.arrow(0, 0, fx, fy, head_width=0.04, length_includes_head=True, color=f"C{c}")
                bottom.text(fx * 1.15, fy * 1.15, name, fontsize=7, color=f"C{c}")
        bottom.set_xlim(-1.1, 1.1)
        bottom.set_ylim(-1.1, 1.1)
        bottom.set_aspect("equal")
        bottom.set_title("followers' mean force on hearing each command", fontsize=8)
    save_figure(plt, fig, path, 110)


def fig_lexicon(lexicon: dict, path: Path) -> None:
    """One row a setting, one panel a command: each team's meaning of it (solid: where the prey is, from the
    followers' centre, when its leader sends it; length = how consistently) and its followers' response
    (dashed: their mean force on hearing it, less their mean over commands), a colour a seed."""
    from lf_torchrl.env.leader_follower import COMMANDS

    plt = pyplot()
    settings = sorted(lexicon["settings"].items())
    fig, axes = plt.subplots(len(settings), len(COMMANDS), figsize=(1.9 * len(COMMANDS), 2.1 * len(settings)))
    axes = np.asarray(axes).reshape(len(settings), -1)
    colours = plt.get_cmap("tab10")
    for row, (reward, data) in zip(axes, settings, strict=True):
        agreement = data["agreement"]
        for c, ax in enumerate(row):
            for k, team in enumerate(data["teams"]):
                if team["sent"][c] < 0.01:
                    continue
                m, r = np.array(team["meaning"][c]), np.array(team["response"][c])
                scale = max(np.linalg.norm(np.array(t["response"]), axis=-1).max() for t in data["teams"]) or 1.0
                ax.plot([0, m[0]], [0, m[1]], color=colours(k % 10), lw=1.2)
                ax.plot([0, r[0] / scale], [0, r[1] / scale], color=colours(k % 10), lw=0.8, ls="--")
            ax.set_xlim(-1.05, 1.05)
            ax.set_ylim(-1.05, 1.05)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
            ax.axhline(0, color="grey", lw=0.3)
            ax.axvline(0, color="grey", lw=0.3)
            used = sum(t["sent"][c] >= 0.01 for t in data["teams"])
            agreed = agreement["meaning"][c]
            said = "-" if agreed is None else f"{agreed:.2f}"
            ax.set_title(f'{reward} "{COMMANDS[c]}"\n{used} seeds send it; agree {said}', fontsize=6.5)
    fig.suptitle(
        f"{lexicon['algo']}: what each command means (solid) and what hearing it does (dashed), a colour a seed",
        fontsize=8,
    )
    save_figure(plt, fig, path, dpi=110)
