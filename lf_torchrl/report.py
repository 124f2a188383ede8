"""`lf-report sweep=<dir> [algo=maddpg]`: a sweep's runs -> the paper's figures and a results table (SPEC §6).

Reads every run dir's `config.yaml`, `eval.json` (from `lf-evaluate`) and `metrics.csv`, and writes
under the sweep dir:

- `fig4_captures.png`: captures per 100,000 greedy steps per setting, mean with a 95% CI over seeds
  (t interval), every seed a dot (paper Fig. 4);
- `fig5_capture_share.png`: the leader's and the followers' share of captures per setting (Fig. 5);
- `fig6_loci.png`: movement loci of one evaluation episode per setting (Fig. 6): leader purple,
  prey green, followers black while they do not see the prey and red while they do;
- `learning_curves.png`: greedy captures per episode during training, mean and CI over seeds, the
  curriculum's end marked;
- `results.md`: the table behind the figures, every run that is missing or failed, and each of the
  paper's claims with a one-sided t-test over seeds and whether it holds here, alone and after a
  Holm correction over all the claims (seven tests at alpha = 0.05 pass a false claim more often
  than one time in twenty).
"""

from __future__ import annotations

import csv
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from scipy import stats

from lf_torchrl.cli import user_errors

SETTINGS = ("case1", "case2", "case3", "noncom")
STEPS = 100_000  # captures are reported per 100,000 steps, as in the paper
ALPHA = 0.05


@dataclass
class Run:
    dir: Path
    reward: str
    algo: str
    seed: int
    curriculum_episodes: int
    reading: str = "paper"  # SPEC §8 (conf/reading/); runs from before the group have the paper's keys
    eval: dict | None = None
    analysis: dict | None = None  # lf-analyze's analysis.json, when there is one
    curve: list[tuple[float, float]] = field(default_factory=list)  # (episodes, greedy captures per episode)
    wall_s: float | None = None  # the training loop's seconds, from summary.json
    problem: str | None = None  # why this run is not in the averages


def load_runs(sweep: Path, algo: str | None = "maddpg", nested: bool = False) -> list[Run]:
    """Every run dir under `sweep` (one with a config.yaml), with what is missing said, not skipped.

    `nested`: also run dirs in subfolders (`<reading>/<run>`); `algo=None` keeps every algorithm.
    """
    runs = []
    for cfg_path in sorted(sweep.glob("**/config.yaml" if nested else "*/config.yaml")):
        if any(part.startswith(".") for part in cfg_path.relative_to(sweep).parts):
            continue  # Hydra's own <run>/.hydra/config.yaml
        cfg = yaml.safe_load(cfg_path.read_text())
        run = Run(
            cfg_path.parent,
            cfg["reward"]["name"],
            cfg["algo"]["name"],
            int(cfg["seed"]),
            int(cfg["curriculum"]["episodes"]),
            (cfg.get("reading") or {}).get("name", "paper"),
        )
        eval_path, summary = run.dir / "eval.json", run.dir / "summary.json"
        if algo is not None and run.algo != algo:
            run.problem = f"algo {run.algo}: this report is of algo={algo}"
        elif not summary.is_file():
            run.problem = "unfinished or failed: no summary.json"
        elif not eval_path.is_file():
            run.problem = "not evaluated: no eval.json (run lf-evaluate)"
        else:
            try:
                run.eval = json.loads(eval_path.read_text())
                done = json.loads(summary.read_text())
                finished, run.wall_s = done.get("episodes"), done.get("wall_s")
                if run.wall_s is not None:  # seeds trained together share one loop: each its share of it
                    run.wall_s /= len(done.get("trained_with_seeds") or [run.seed])
            except json.JSONDecodeError as err:
                run.problem = f"eval.json or summary.json unreadable ({err})"
            else:
                if run.eval.get("trained_episodes") != finished:
                    run.problem = (
                        f"stale eval.json: of a checkpoint at {run.eval.get('trained_episodes')} episodes, "
                        f"the run finished at {finished} (rerun lf-evaluate)"
                    )
                    run.eval = None
        if run.problem is None and (run.dir / "analysis.json").is_file():
            run.analysis = json.loads((run.dir / "analysis.json").read_text())
        metrics = run.dir / "metrics.csv"
        if metrics.is_file():
            with metrics.open() as f:
                run.curve = [
                    (float(r["episodes"]), float(r["eval_captures_per_episode"]))
                    for r in csv.DictReader(f)
                    if r.get("eval_captures_per_episode")
                ]
        runs.append(run)
    return runs


def mean_ci(values: list[float]) -> tuple[float, float]:
    """Mean and the half-width of its 95% t interval (0 for a single value)."""
    x = np.asarray(values, dtype=float)
    if len(x) < 2:
        return float(x.mean()) if len(x) else math.nan, 0.0
    return float(x.mean()), float(stats.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x)))


def per_setting(runs: list[Run]) -> dict[str, dict]:
    """Per reward setting: each good seed's captures per 100k steps, leader and follower shares."""
    table = {}
    for setting in SETTINGS:
        good = [r for r in runs if r.reward == setting and r.eval is not None]
        per_100k = [r.eval["trained"]["captures"] * STEPS / r.eval["trained"]["steps"] for r in good]
        leader = [r.eval["trained"]["leader_captures_per_episode"] for r in good]
        total = [r.eval["trained"]["captures_per_episode"] for r in good]
        random_100k = [r.eval["random"]["captures"] * STEPS / r.eval["random"]["steps"] for r in good]
        # Shares exist only for seeds that caught something; a seed with no capture has no share.
        shares = [(lead / t, r.seed) for lead, t, r in zip(leader, total, good, strict=True) if t > 0]
        table[setting] = {
            "seeds": [r.seed for r in good],
            "captures_per_100k": per_100k,
            "leader_share_per_seed": [sh for sh, _ in shares],
            "follower_share_per_seed": [1.0 - sh for sh, _ in shares],
            "seeds_without_captures": [r.seed for r, t in zip(good, total, strict=True) if t <= 0],
            "leader_share": float(np.sum(leader) / np.sum(total)) if np.sum(total) > 0 else math.nan,
            "random_per_100k": random_100k,
        }
    return table


def welch(a: list[float], b: list[float], greater: bool = True) -> tuple[float, bool]:
    """One-sided Welch t-test p-value that mean(a) > mean(b) (or <), and whether it holds at ALPHA."""
    if len(a) < 2 or len(b) < 2:
        return math.nan, False
    res = stats.ttest_ind(a, b, equal_var=False, alternative="greater" if greater else "less")
    p = float(res.pvalue)
    return p, bool(p < ALPHA)


def one_sample(values: list[float], threshold: float) -> tuple[float, bool]:
    """One-sided t-test p-value that mean(values) > threshold, and whether it holds at ALPHA."""
    if len(values) < 2:
        return math.nan, False
    p = float(stats.ttest_1samp(values, threshold, alternative="greater").pvalue)
    return p, bool(p < ALPHA)


def holm(pvalues: list[float]) -> list[float]:
    """Holm-Bonferroni adjusted p-values, in the given order; NaN stays NaN and is not counted.

    By hand because scipy offers only the Benjamini-Hochberg FDR control, and this family-wise
    correction is the one for "does each claim hold"; statsmodels is not worth a dependency for it.
    """
    order = sorted((p, i) for i, p in enumerate(pvalues) if not math.isnan(p))
    adjusted, running = [math.nan] * len(pvalues), 0.0
    for rank, (p, i) in enumerate(order):
        running = max(running, min(1.0, (len(order) - rank) * p))
        adjusted[i] = running
    return adjusted


def claims(table: dict[str, dict]) -> list[dict]:
    """The paper's claims (V-C), each with its test over seeds."""
    out = []
    non = table["noncom"]["captures_per_100k"]
    for case in ("case1", "case2", "case3"):
        p, holds = welch(table[case]["captures_per_100k"], non)
        out.append(
            {"claim": f"{case} captures more than non-COM", "test": "Welch t, one-sided", "p": p, "holds": holds}
        )
    p, holds = one_sample(table["case1"]["leader_share_per_seed"], 0.5)
    out.append(
        {"claim": "case1: most captures are the leader's", "test": "t, leader share > 0.5", "p": p, "holds": holds}
    )
    p, holds = one_sample(table["case2"]["follower_share_per_seed"], 0.5)
    out.append(
        {"claim": "case2: most captures are the followers'", "test": "t, follower share > 0.5", "p": p, "holds": holds}
    )
    for other in ("case1", "case2"):
        p, holds = welch(table["case3"]["captures_per_100k"], table[other]["captures_per_100k"])
        out.append({"claim": f"case3 captures more than {other}", "test": "Welch t, one-sided", "p": p, "holds": holds})
    for c, p_holm in zip(out, holm([c["p"] for c in out]), strict=True):
        c["p_holm"], c["holds_holm"] = p_holm, bool(p_holm < ALPHA)
    return out


# ---------------------------------------------------------------- figures


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(plt, fig, path: Path, dpi: int) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def fig4(table: dict[str, dict], path: Path) -> None:
    plt = _plt()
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
    _save(plt, fig, path, 120)


def fig5(table: dict[str, dict], path: Path) -> None:
    plt = _plt()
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
    _save(plt, fig, path, 120)


def fig6(runs: list[Run], path: Path) -> None:
    plt = _plt()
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
    _save(plt, fig, path, 110)


def learning_curves(runs: list[Run], path: Path) -> None:
    plt = _plt()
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
    _save(plt, fig, path, 120)


def fig_interventions(runs: list[Run], path: Path) -> dict[str, dict[str, tuple[float, float]]]:
    """Capture change per intervention and setting (mean, 95% CI over seeds); draws and returns it."""
    plt = _plt()
    keys = None
    table: dict[str, dict[str, tuple[float, float]]] = {}
    for setting in SETTINGS:
        found = [r.analysis["intervention_change"] for r in runs if r.reward == setting and r.analysis]
        if not found:
            continue
        keys = [k for k in found[0] if k != "kept/push_kept"]
        table[setting] = {k: mean_ci([f[k] for f in found]) for k in keys}
    if not table:
        return table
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
    _save(plt, fig, path, 120)
    return table


def fig_command_meaning(runs: list[Run], path: Path) -> None:
    """Per COM setting: how often each command is sent, and the followers' mean force on hearing it."""
    plt = _plt()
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
    _save(plt, fig, path, 110)


def analysis_md(runs: list[Run], interventions: dict) -> list[str]:
    """The results.md section of lf-analyze's numbers (empty when no run was analysed)."""
    done = [r for r in runs if r.analysis]
    if not done:
        return []
    lines = ["## What the channel carries (lf-analyze)", ""]
    if interventions:
        keys = list(next(iter(interventions.values())))
        lines += ["Capture change per episode against the unmodified greedy policy (mean ± 95% CI over seeds):", ""]
        lines += ["| setting | " + " | ".join(k.replace("/push_", ", push ") for k in keys) + " |"]
        lines += ["| --- |" + " --- |" * len(keys)]
        for setting, row in interventions.items():
            n = sum(1 for r in done if r.reward == setting)
            cells = (f"{m:+.2f} ± {c:.2f}" if n > 1 else f"{m:+.2f}" for m, c in (row[k] for k in keys))
            lines.append(f"| {setting} ({n} seed{'s' if n > 1 else ''}) | " + " | ".join(cells) + " |")
    lines += ["", "Mutual information (bits, plug-in) and its shuffled-command baseline; confinement; roles:", ""]
    lines += [
        "| setting | speaker | (shuffled) | listener | (shuffled) | prey area trained / random | "
        "leader dist. to prey | leader capture share |",
        "| --- |" + " --- |" * 7,
    ]
    for setting in SETTINGS:
        found = [r.analysis for r in done if r.reward == setting]
        if not found:
            continue
        info = [a["information"] for a in found if a["information"]]
        speaker = f"{np.mean([i['speaker_bits'] for i in info]):.3f}" if info else "-"
        speaker0 = f"{np.mean([i['speaker_bits_shuffled'] for i in info]):.3f}" if info else "-"
        listener = f"{np.mean([np.mean(i['listener_bits_per_follower']) for i in info]):.3f}" if info else "-"
        listener0 = f"{np.mean([np.mean(i['listener_bits_shuffled']) for i in info]):.3f}" if info else "-"
        area = np.mean([a["confinement"]["trained"]["occupied_area"] for a in found])
        area_r = np.mean([a["confinement"]["random"]["occupied_area"] for a in found])
        dist = np.mean([a["roles"]["mean_distance_to_prey"][0] for a in found])
        share = np.mean([a["roles"]["capture_share"][0] for a in found])
        lines.append(
            f"| {setting} | {speaker} | {speaker0} | {listener} | {listener0} | {area:.2f} / {area_r:.2f} | "
            f"{dist:.2f} | {share:.3f} |"
        )
    lines += ["", "Figures: `fig_interventions.png`, `fig_command_meaning.png`.", ""]
    return lines


# ---------------------------------------------------------------- the table


def results_md(
    sweep: Path, runs: list[Run], table: dict[str, dict], tested: list[dict], interventions: dict | None = None
) -> str:
    lines = [
        f"# Results: `{sweep}`",
        "",
        "Greedy evaluation, 100,000 steps per run (2,000 episodes of 50, fixed seed, no curriculum).",
        "Mean over seeds with a 95% t interval; random = random-action predators in the same games.",
        "",
        "| setting | seeds | captures / 100k steps | 95% CI | leader share | random / 100k |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for setting in SETTINGS:
        row = table[setting]
        mean, ci = mean_ci(row["captures_per_100k"])
        rnd, _ = mean_ci(row["random_per_100k"])
        n = len(row["seeds"])
        spread = f"± {ci:.0f}" if n > 1 else "n/a (1 seed)"
        lines.append(
            f"| {setting} | {n} | {mean:.0f} | {spread} | {row['leader_share']:.3f} | {rnd:.0f} |"
            if n
            else f"| {setting} | 0 | - | - | - | - |"
        )
    lines += ["", "Per seed (captures / 100k steps):", ""]
    for setting in SETTINGS:
        row = table[setting]
        values = ", ".join(f"s{s}: {v:.0f}" for s, v in zip(row["seeds"], row["captures_per_100k"], strict=True))
        none = row["seeds_without_captures"]
        lines.append(f"- {setting}: {values or 'none'}" + (f" (no capture, so no share: seeds {none})" if none else ""))
    problems = [r for r in runs if r.problem]
    lines += ["", "## Missing or failed runs (not averaged)", ""]
    lines += [f"- `{r.dir.name}`: {r.problem}" for r in problems] or ["- none"]
    lines += ["", f"## The paper's claims (one-sided tests over seeds, alpha = {ALPHA})", ""]
    lines += ["| claim | test | p | holds here | Holm p (all claims) | holds, Holm |", "|" + " --- |" * 6]
    for c in tested:
        p = "n/a (fewer than 2 seeds)" if math.isnan(c["p"]) else f"{c['p']:.3g}"
        p_holm = "n/a" if math.isnan(c["p_holm"]) else f"{c['p_holm']:.3g}"
        holds, holds_holm = ("yes" if c[k] else "no" for k in ("holds", "holds_holm"))
        lines.append(f"| {c['claim']} | {c['test']} | {p} | {holds} | {p_holm} | {holds_holm} |")
    lines += [
        "",
        "Figures: `fig4_captures.png`, `fig5_capture_share.png`, `fig6_loci.png`, `learning_curves.png`.",
        "",
    ]
    lines += analysis_md(runs, interventions or {})
    lines += compute_md(runs)
    return "\n".join(lines)


def compute_md(runs: list[Run]) -> list[str]:
    """What the averaged runs cost: training-loop seconds per run (summary.json) and evaluation seconds."""
    lines = ["", "## Compute", ""]
    lines += ["| setting | runs | training s per run: min / median / max | total h | eval s per run (median) |"]
    lines += ["| --- | --- | --- | --- | --- |"]
    total = 0.0
    for setting in SETTINGS:
        good = [r for r in runs if r.reward == setting and r.eval is not None]
        walls = [r.wall_s for r in good if r.wall_s is not None]
        evals = [r.eval["eval_wall_s"] for r in good if "eval_wall_s" in r.eval]
        if not walls:
            lines.append(f"| {setting} | {len(good)} | - | - | - |")
            continue
        total += sum(walls)
        ev = f"{np.median(evals):.2f}" if evals else "-"
        lines.append(
            f"| {setting} | {len(good)} | {min(walls):.0f} / {np.median(walls):.0f} / {max(walls):.0f} "
            f"| {sum(walls) / 3600:.2f} | {ev} |"
        )
    lines += ["", f"All settings: {total / 3600:.2f} h of training loop.", ""]
    return lines


def report(sweep: Path, algo: str = "maddpg") -> dict:
    """Write the figures and results.md for `sweep`; returns the table and the tested claims."""
    runs = load_runs(sweep, algo)
    if not runs:
        raise FileNotFoundError(f"sweep={sweep}: no run dir (with a config.yaml) under it")
    table = per_setting(runs)
    tested = claims(table)
    fig4(table, sweep / "fig4_captures.png")
    fig5(table, sweep / "fig5_capture_share.png")
    fig6(runs, sweep / "fig6_loci.png")
    learning_curves(runs, sweep / "learning_curves.png")
    interventions = {}
    if any(r.analysis for r in runs):
        interventions = fig_interventions(runs, sweep / "fig_interventions.png")
        fig_command_meaning(runs, sweep / "fig_command_meaning.png")
    (sweep / "results.md").write_text(results_md(sweep, runs, table, tested, interventions))
    return {"table": table, "claims": tested, "problems": {r.dir.name: r.problem for r in runs if r.problem}}


@user_errors("lf-report")
def main(argv: list[str] | None = None) -> None:
    """`lf-report sweep=<dir> [algo=maddpg]`, or over several readings `lf-report sweep=<dir> [paper=<dir>]`."""
    args = dict(a.split("=", 1) for a in (sys.argv[1:] if argv is None else argv) if "=" in a)
    if "sweep" not in args or set(args) - {"sweep", "algo", "paper", "against"}:
        raise ValueError(
            "usage: lf-report sweep=<sweep dir> [algo=maddpg] [paper=<the paper reading's sweep>] [against=<sweep>]; "
            f"got {sys.argv[1:] if argv is None else argv}"
        )
    sweep = Path(args["sweep"])
    if "against" in args:  # the same settings trained two ways, e.g. bf16 populations against fp32 runs
        from lf_torchrl.sensitivity import compare

        for r in compare(sweep, Path(args["against"])):
            print(
                f"{r['setting']}: {r['diff']:+,.0f} ± {r['ci']:,.0f} captures / 100k (p = {r['p']:.3g})",
                file=sys.stderr,
            )
        return
    nested = any(not p.parent.name.startswith(".") for p in sweep.glob("*/*/config.yaml"))  # <reading>/<run>
    if "paper" in args or nested:
        from lf_torchrl.sensitivity import sensitivity_report

        paper = Path(args["paper"]) if "paper" in args else None
        out = sensitivity_report(sweep, paper)
        cols = list(out["matrix"])
        print(f"{'claim (holds after Holm: Y)':<42}" + "".join(f"{c:>16}" for c in cols), file=sys.stderr)
        for i, claim in enumerate(out["matrix"][cols[0]]["claims"]):
            cells = (
                "n/a"
                if math.isnan(out["matrix"][c]["claims"][i]["p"])
                else "Y"
                if out["matrix"][c]["claims"][i]["holds_holm"]
                else "-"
                for c in cols
            )
            print(f"{claim['claim']:<42}" + "".join(f"{v:>16}" for v in cells), file=sys.stderr)
        for name, problem in out["problems"].items():
            print(f"missing: {name}: {problem}", file=sys.stderr)
        return
    out = report(sweep, args.get("algo", "maddpg"))
    for c in out["claims"]:
        verdict = f"{'HOLDS' if c['holds'] else 'no   '}  {c['claim']}  (p={c['p']:.3g}, Holm {c['p_holm']:.3g})"
        print(verdict, file=sys.stderr)
    for name, problem in out["problems"].items():
        print(f"missing: {name}: {problem}", file=sys.stderr)


if __name__ == "__main__":
    main()
