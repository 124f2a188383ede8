"""`lf-report sweep=<dir> [algo=maddpg]`: a sweep's runs -> the paper's figures and a results table
(docs/spec.md#protocol).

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

import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lf_torchrl.cli.errors import parse_args, user_errors
from lf_torchrl.reporting.figures import fig4, fig5, fig6, fig_command_meaning, fig_interventions, learning_curves
from lf_torchrl.reporting.results import (
    ALPHA,
    SETTINGS,
    Run,
    claims,
    intervention_table,
    load_runs,
    mean_ci,
    per_setting,
)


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
        "| setting | seeds | captures / 100k steps | 95% CI | leader share (mean of seeds') | random / 100k |",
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
        interventions = intervention_table(runs)
        if interventions:
            fig_interventions(interventions, sweep / "fig_interventions.png")
        fig_command_meaning(runs, sweep / "fig_command_meaning.png")
    (sweep / "results.md").write_text(results_md(sweep, runs, table, tested, interventions))
    return {"table": table, "claims": tested, "problems": {r.dir.name: r.problem for r in runs if r.problem}}


@dataclass
class ReportArgs:
    """lf-report's arguments."""

    sweep: str | None = None  # a sweep dir (or a study of readings: <reading>/<run>)
    algo: str = "maddpg"  # the algorithm a one-reading report is of
    paper: str | None = None  # the paper reading's sweep, where a study of readings has no paper column
    against: str | None = None  # the same settings trained another way: per-setting differences
    replication: str | None = None  # a study whose manifest names trainings of the same columns
    cards: str | None = None  # a folder of channel cards (lf-analyze card=...): their summary per setting
    emergence: str | None = None  # a folder of runs trained with experiment.channel_curves=true: when a language forms
    policies: str | None = None  # a folder of policy files: the table of them in its README.md
    readme: str | None = None  # a README's generated blocks: results from grid (and replication=, cards= if given)
    grid: str = "studies/paper_grid"  # with readme: the grid the block reports


@user_errors("lf-report")
def main(argv: list[str] | None = None) -> None:
    """`lf-report sweep=<dir> [algo=maddpg]`, or over several readings `lf-report sweep=<dir> [paper=<dir>]`."""
    a, _ = parse_args(argv, ReportArgs, "lf-report")
    if a.policies is not None:
        from lf_torchrl.reporting.readme import TEAMS_END, TEAMS_START, policies_block, write_block

        folder = Path(a.policies)
        changed = write_block(folder / "README.md", TEAMS_START, TEAMS_END, policies_block(folder))
        print(f"lf-report: {folder / 'README.md'}'s teams {'written' if changed else 'unchanged'}", file=sys.stderr)
        return
    if a.readme is not None:
        from lf_torchrl.reporting.readme import write_readme

        study = None if a.replication is None else Path(a.replication)
        cards = None if a.cards is None else Path(a.cards)
        changed = write_readme(Path(a.readme), Path(a.grid), study, cards)
        print(f"lf-report: {a.readme}'s generated blocks {'written' if changed else 'unchanged'}", file=sys.stderr)
        return
    if a.cards is not None:
        from lf_torchrl.reporting.cards import write_cards

        print(f"lf-report: {write_cards(Path(a.cards))}", file=sys.stderr)
        return
    if a.emergence is not None:
        from lf_torchrl.reporting.emergence import write_emergence

        for (reward, algo), s in sorted(write_emergence(Path(a.emergence)).items()):
            print(f"{reward} x {algo}: a protocol formed in {s['formed']} of {len(s['seeds'])} seeds", file=sys.stderr)
        print(f"lf-report: {Path(a.emergence) / 'emergence.md'}", file=sys.stderr)
        return
    if a.replication is not None:
        from lf_torchrl.reporting.replication import replication_report

        for column, out in replication_report(Path(a.replication)).items():
            told = [c for c in out["claims"] if len(c["own"]) > 1]
            print(
                f"{column}: {sum(c['replicates'] for c in told)} of {len(told)} capture claims replicate",
                file=sys.stderr,
            )
        return
    if a.sweep is None:
        raise ValueError(
            "usage: lf-report sweep=<sweep dir> [algo=maddpg] [paper=<the paper reading's sweep>] [against=<sweep>]; "
            f"got {' '.join(sys.argv[1:] if argv is None else argv)}"
        )
    args = {k: a[k] for k in a if a[k] is not None}
    sweep = Path(args["sweep"])
    if "against" in args:  # the same settings trained two ways, e.g. bf16 populations against fp32 runs
        from lf_torchrl.reporting.sensitivity import compare

        for r in compare(sweep, Path(args["against"])):
            print(
                f"{r['setting']}: {r['diff']:+,.0f} ± {r['ci']:,.0f} captures / 100k (p = {r['p']:.3g})",
                file=sys.stderr,
            )
        return
    nested = any(not p.parent.name.startswith(".") for p in sweep.glob("*/*/config.yaml"))  # <reading>/<run>
    if "paper" in args or nested:
        from lf_torchrl.reporting.sensitivity import sensitivity_report

        paper = Path(args["paper"]) if "paper" in args else None
        out = sensitivity_report(sweep, paper)
        cols = list(out["matrix"])
        print(f"{'claim (holds after Holm: Y; rep: repeat)':<42}" + "".join(f"{c:>16}" for c in cols), file=sys.stderr)
        for i, claim in enumerate(out["matrix"][cols[0]]["claims"]):
            found = [out["matrix"][c]["claims"][i] for c in cols]
            cells = (
                "n/a" if math.isnan(x["p"]) else "rep" if x["repeat"] else "Y" if x["holds_holm"] else "-"
                for x in found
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
