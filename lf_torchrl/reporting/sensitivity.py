"""`lf-report sweep=<dir> paper=studies/paper_grid`: the paper's claims under each reading (docs/spec.md#readings).

A sweep with several readings (`<reading>/<reward>_<algo>_seed<s>`) and algorithms is split into
columns: one per reading of MADDPG, plus one per other algorithm under the paper reading: `iddpg`
(decentralised critics), `mappo` and `ippo` (the on-policy family).
The paper column comes from the sweep's own paper runs or, if it has none, from `paper=`. Each
column gets `report.claims` (Holm-adjusted within the column) and each claim's effect with its 95%
CI; written to `<sweep>/results.md` with `fig_readings.png` (captures and the leader's share per
setting and reading), each column's captures against its base column's per setting (the paper
column's, or respawn's for respawn_narrow: what a reading, or IDDPG, changes) and the channel per
reading from lf-analyze. Missing runs are named, never averaged. A reading of one reward setting
(prose_case3: case 3) borrows the paper column's other settings, which its keys leave unchanged.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from lf_torchrl.algorithms import ALGORITHMS
from lf_torchrl.reporting.inference import iqm, probability_of_improvement, stratified_bootstrap
from lf_torchrl.reporting.manifest import Manifest, counts_events, load
from lf_torchrl.reporting.readings import (
    against_base,
    channel,
    grid_against_itself,
    load_columns,
    matrix,
    matrix_wide,
    own_tests,
    welch_rows,
)
from lf_torchrl.reporting.results import SETTINGS, Run, load_runs, mean_ci, per_setting, side_claims


def _cell(c: dict) -> str:
    if math.isnan(c["p"]):
        return "n/a"
    if c["repeat"]:
        return "repeat (the paper column's)"
    verdict = "**yes**" if c["holds_holm"] else "no"
    if c["unit"] == "captures / 100k":  # one-sided claims: the one-sided bound
        effect = f"{c['effect']:+,.0f}" + ("" if math.isnan(c["effect_ci"]) else f", ≥ {c['effect_ci']:+,.0f}")
    elif c["unit"] == "follower share difference":
        low = c["effect_ci"][0]
        effect = f"{c['effect']:+.3f}" + ("" if math.isnan(low) else f", ≥ {low:+.3f}")
    else:
        low, high = c["effect_ci"]
        effect = f"{c['effect']:.3f}" + ("" if math.isnan(low) else f" [{low:.3f}, {high:.3f}]")
    matrix_wide = "yes" if c["holds_matrix"] else "no"
    return f"{verdict} (p {c['p_holm']:.2g}; {effect}; matrix-wide: {matrix_wide}, p {c['p_holm_matrix']:.2g})"


def _row(column: str) -> str:
    return f"{column} (events)" if counts_events(column) else column


def results_md(
    sweep: Path, columns: dict[str, list[Run]], tested: dict[str, dict], vs_base: dict[str, dict], m: Manifest
) -> str:
    """results.md but its last section (`grid_md`): one section a function, in the order they appear."""
    cols = list(tested)
    lines = _intro(sweep, cols, m) + _claims_matrix(tested, cols, m) + _families(tested, cols)
    lines += _by_rank(tested, cols)
    lines += _aggregates(tested, cols) + _footing(tested, cols)
    lines += _captures(tested, cols) + _against_base(vs_base) + _channel(columns, cols)
    lines += _missing(columns, tested, cols)
    return "\n".join(lines)


def _intro(sweep: Path, cols: list[str], m: Manifest) -> list[str]:
    others = "; ".join(f"`{c}` is {m.describe[c]}" for c in cols if c in m.describe)
    head = m.intro or "Each column is a reading or an algorithm"
    events = [f"`{c}`" for c in cols if counts_events(c)]
    lines = [
        f"# Which readings reproduce the paper: `{sweep}`",
        "",
        f"{head}{'; ' + others if others else ''}. "
        "A cell: the verdict after Holm's correction, the Holm-adjusted one-sided p, and the effect with its "
        "95% interval: a difference in captures per 100k steps (Welch), or the mean of the seeds' shares "
        "(bootstrap over seeds). Capture claims are tested with Welch's t, one-sided (a rank test beside it "
        "below); share claims with an exact sign test over seeds (is the share above one half in most seeds?), "
        "since a seed's share is bounded and across seeds often bimodal.",
        "",
        "Each column is its own Holm family of its own tests. A claim whose settings have no runs is n/a; a "
        "claim that reads only settings a column borrows from the paper column is the paper column's test "
        "again: marked a repeat, outside the family and not counted as a reproduction.",
        "",
    ]
    if events:
        lines += [
            f"Under {' and '.join(events)} a capture moves the prey to a random point, so captures are "
            "**events**; elsewhere they are touching steps (MPE counting). Compare verdicts across that line, "
            "not capture counts.",
            "",
        ]
    return lines


def _claims_matrix(tested: dict[str, dict], cols: list[str], m: Manifest) -> list[str]:
    lines = [
        "## The claims matrix",
        "",
        "| claim | " + " | ".join(cols) + " |",
        "| --- |" + " --- |" * len(cols),
    ]
    for i, claim in enumerate(tested[cols[0]]["claims"]):
        lines.append(f"| {claim['claim']} | " + " | ".join(_cell(tested[c]["claims"][i]) for c in cols) + " |")
    counts = (own_tests(tested[c]) for c in cols)
    lines.append(
        "| own claims that hold / own tests (Holm within the column) | "
        + " | ".join(f"{h} / {n}" for h, n in counts)
        + " |"
    )
    wide = [own_tests(tested[c], key="holds_matrix") for c in cols]
    lines.append("| **own claims that hold, matrix-wide Holm** | " + " | ".join(f"{h} / {n}" for h, n in wide) + " |")
    bh = [own_tests(tested[c], key="holds_bh") for c in cols]
    lines.append(
        "| own claims that hold, matrix-wide Benjamini-Hochberg (FDR) | "
        + " | ".join(f"{h} / {n}" for h, n in bh)
        + " |"
    )
    total = sum(n for _, n in wide)
    lines += [
        "",
        f"The headline counts are the matrix-wide Holm's, over all {total} own tests of the matrix: "
        f"{sum(h for h, _ in wide)} hold (within each column: {sum(own_tests(tested[c])[0] for c in cols)}; "
        f"with Benjamini-Hochberg's false discovery rate over the matrix: {sum(h for h, _ in bh)}).",
        "Capture effects: the difference with the lower bound of its one-sided 95% Welch interval (the claims are "
        "one-sided); the followers' contrast: the smaller of the two share differences with its one-sided bound. "
        "The followers' claim in case 2 is tested as a contrast that can fail (their share in case 2 above their "
        "share in non-COM and in case 1, exact rank tests over seeds); their majority is a side figure below.",
    ]
    side = [side_claims(tested[c]["table"])[0] for c in cols]
    lines += [
        "",
        f"| side figure: {side[0]['claim']} (sign test) | "
        + " | ".join("n/a" if math.isnan(s["p"]) else f"{'yes' if s['holds'] else 'no'} (p {s['p']:.2g})" for s in side)
        + " |",
    ]
    lines += ["", "Seeds per setting (case1 / case2 / case3 / non-COM):", ""]
    for c in cols:
        seeds = " / ".join(str(len(tested[c]["table"][s]["seeds"])) for s in SETTINGS)
        borrowed = tested[c]["borrowed"]
        note = f" ({', '.join(borrowed)} from the paper column: this reading does not change them)" if borrowed else ""
        lines.append(f"- {c}: {seeds}{note}")
    lines += ["", *_history(m)]
    return lines


def _families(tested: dict[str, dict], cols: list[str]) -> list[str]:
    """The paper reading's columns by family, and per family what its columns change in the verdicts."""
    fams: dict[str, list[str]] = {}
    for c in cols:
        if (f := family_of(c)) is not None:
            fams.setdefault(f, []).append(c)
    if len(fams) < 2:
        return []
    claims = [c["claim"] for c in tested[cols[0]]["claims"]]

    def verdict(col: str, i: int) -> bool | None:  # None: not tested in this column (no runs, or a repeat)
        c = tested[col]["claims"][i]
        return None if math.isnan(c["p"]) or c["repeat"] else bool(c["holds_matrix"])

    def cell(members: list[str], i: int) -> str:
        said = [(m, verdict(m, i)) for m in members]
        return ", ".join(f"{m}: {'n/a' if v is None else 'yes' if v else 'no'}" for m, v in said)

    lines = [
        "",
        "## By family (the paper reading)",
        "",
        "The paper reading's columns grouped by family (an algorithm and its decentralised twin, as the registry "
        "pairs them), each claim's matrix-wide Holm verdict.",
        "",
        "| claim | " + " | ".join(fams) + " |",
        "| --- |" + " --- |" * len(fams),
    ]
    lines += [
        f"| {claim} | " + " | ".join(cell(ms, i) for ms in fams.values()) + " |" for i, claim in enumerate(claims)
    ]
    lines.append("")
    for f, members in fams.items():
        others = [c for g, ms in fams.items() if g != f for c in ms]
        agreed, sides, split, against = 0, [], [], []
        for i, claim in enumerate(claims):
            theirs = {v for c in others if (v := verdict(c, i)) is not None}
            mine = {v for c in members if (v := verdict(c, i)) is not None}
            if len(theirs) != 1 or not mine:
                continue
            agreed += 1
            (sides if mine == theirs else split if len(mine) > 1 else against).append(claim)
        if not any(verdict(c, i) is not None for c in members for i in range(len(claims))):
            lines.append(f"- {f}: no claim tested yet in its columns (seeds per setting above).")
        else:

            def named(found: list[str]) -> str:
                return f"{len(found)}" + (f" ({'; '.join(found)})" if found else "")

            lines.append(
                f"- {f}: of the {agreed} claims its columns test on which every other family's columns agree, "
                f"its columns side with them on {len(sides)}, are split on {named(split)} and go against them on "
                f"{named(against)}."
            )
    return lines


def family_of(column: str) -> str | None:
    """A paper-reading column's family: the registered algorithms that share its config's schema (an algorithm and
    its decentralised twin), named in registry order ("maddpg/iddpg"); None for another reading's column."""
    algo = "maddpg" if column == "paper" else column
    if algo not in ALGORITHMS:
        return None
    return "/".join(n for n, a in ALGORITHMS.items() if a.schema is ALGORITHMS[algo].schema)


def _history(m: Manifest) -> list[str]:
    """The cells' real history, from the manifest's interim looks: which were read before all their seeds were in."""
    if not m.interim_looks:
        return ["No interim look at any cell's results is recorded in the study's manifest."]
    by_p, other = m.topped_up(by_p=True), m.topped_up(by_p=False)
    lines = []
    if by_p:
        lines.append(
            f"Trained in two parts with the results read between, and topped up because a p fell between 0.01 and "
            f"0.2 (optional stopping, so their p values are optimistic): {', '.join(by_p)}."
        )
    if other:
        lines.append(
            f"Trained in two parts with the results read between, topped up whatever the p: {', '.join(other)}."
        )
    told = set(by_p) | set(other)
    lines.append(
        f"Every other cell was trained in one run of its seeds ({len(by_p)} + {len(other)} cells had a look between "
        "parts)."
        if told
        else "Every cell was trained in one run of its seeds."
    )
    return lines


def _by_rank(tested: dict[str, dict], cols: list[str]) -> list[str]:
    lines = ["", "## The capture claims by rank (robustness)", ""]
    lines += [
        "One-sided Mann-Whitney U p over seeds, exact (by enumeration where seeds tie), raw, with Welch's raw p in "
        "brackets: a verdict that rests on one far seed shows here as a rank p well above Welch's.",
        "",
        "| claim | " + " | ".join(cols) + " |",
        "| --- |" + " --- |" * len(cols),
    ]
    for i, claim in enumerate(tested[cols[0]]["claims"]):
        if claim["unit"] != "captures / 100k":
            continue
        cells = []
        for c in cols:
            x = tested[c]["claims"][i]
            cells.append("n/a" if math.isnan(x["p"]) else f"{x['p_rank']:.2g} ({x['p']:.2g})")
        lines.append(f"| {claim['claim']} | " + " | ".join(cells) + " |")
    return lines


def _aggregates(tested: dict[str, dict], cols: list[str]) -> list[str]:
    """Per column, as Agarwal et al. (2021) report: the interquartile mean of captures per setting, with a 95%
    bootstrap interval over seeds, and for each capture claim the probability that a seed of the first setting
    out-captures a seed of the second, with a stratified bootstrap interval."""
    lines = ["", "## Aggregates (interquartile mean, probability of improvement)", ""]
    lines += [
        "Interquartile mean of captures per 100k steps over seeds [95% bootstrap interval], and for each capture "
        "claim P(a seed of the first setting captures more than a seed of the second) [95% stratified bootstrap "
        "interval, seeds resampled within each setting].",
        "",
        "| | " + " | ".join(cols) + " |",
        "| --- |" + " --- |" * len(cols),
    ]
    for s in SETTINGS:
        cells = []
        for c in cols:
            values = tested[c]["table"][s]["captures_per_100k"]
            if len(values) < 2:
                cells.append("n/a")
                continue
            point, low, high = stratified_bootstrap([values], lambda x: iqm(x[0]))
            cells.append(f"{point:,.0f} [{low:,.0f}, {high:,.0f}]")
        lines.append(f"| IQM {s} | " + " | ".join(cells) + " |")
    for claim in tested[cols[0]]["claims"]:
        if claim["unit"] != "captures / 100k":
            continue
        a, b = claim["settings"]
        cells = []
        for c in cols:
            x, y = (tested[c]["table"][k]["captures_per_100k"] for k in (a, b))
            if len(x) < 2 or len(y) < 2:
                cells.append("n/a")
                continue
            point, low, high = stratified_bootstrap([x, y], lambda s: probability_of_improvement(s[0], s[1]))
            cells.append(f"{point:.2f} [{low:.2f}, {high:.2f}]")
        lines.append(f"| P({a} > {b}) | " + " | ".join(cells) + " |")
    return lines


def _footing(tested: dict[str, dict], cols: list[str]) -> list[str]:
    lines = ["", "## What trained each column (footing)", ""]
    lines += [
        "A footing is the numerics version of the algorithm's training code, the precision and the machine's "
        "matmul kind (`summary.json` -> `provenance`; `lf_torchrl/training/provenance.py`): runs on one footing "
        "differ only by "
        "their config. A column whose runs stand on more than one is named **mixed**.",
        "",
        "| column | footing: runs |",
        "| --- | --- |",
    ]
    for c in cols:
        found = tested[c]["footing"]
        cell = "; ".join(f"{label}: {len(names)}" for label, names in found.items())
        lines.append(f"| {c} | {'**mixed**: ' if len(found) > 1 else ''}{cell} |")
    return lines


def _captures(tested: dict[str, dict], cols: list[str]) -> list[str]:
    lines = [
        "",
        "## Captures per setting (mean ± 95% CI over seeds, per 100k steps; leader share: the mean of the seeds')",
        "",
    ]
    lines += ["| reading | " + " | ".join(SETTINGS) + " |", "| --- |" + " --- |" * len(SETTINGS)]
    for c in cols:
        cells = []
        for s in SETTINGS:
            row = tested[c]["table"][s]
            if not row["seeds"]:
                cells.append("-")
                continue
            mean, ci = mean_ci(row["captures_per_100k"])
            cells.append(f"{mean:,.0f} ± {ci:,.0f} ({row['leader_share']:.3f})")  # the mean of the seeds' shares
        lines.append(f"| {_row(c)} | " + " | ".join(cells) + " |")
    return lines


def _against_base(vs_base: dict[str, dict]) -> list[str]:
    if not vs_base:
        return []
    lines = ["", "## Each column against its base column, per setting", ""]
    lines += [
        "What a reading (or IDDPG) changes: its own runs' captures per 100k minus its base column's (the "
        "paper column; respawn for respawn_narrow, so that events meet events), with the 95% Welch interval "
        "and the two-sided Welch p (each comparison alone, not corrected). Settings a reading borrows are "
        "left out.",
        "",
        "| column | against | " + " | ".join(SETTINGS) + " |",
        "| --- | --- |" + " --- |" * len(SETTINGS),
    ]
    for c, against in vs_base.items():
        found = {r["setting"]: f"{r['diff']:+,.0f} ± {r['ci']:,.0f} (p {r['p']:.2g})" for r in against["rows"]}
        cells = " | ".join(found.get(s, "-") for s in SETTINGS)
        lines.append(f"| {_row(c)} | {_row(against['base'])} | {cells} |")
    return lines


def _channel(columns: dict[str, list[Run]], cols: list[str]) -> list[str]:
    lines = ["", "## The channel per reading (lf-analyze; mean ± 95% CI over seeds)", ""]
    lines += ['Cost of forcing every command to "free" (captures per episode lost), speaker and listener bits.', ""]
    lines += ['| reading | setting | seeds | cost of "free" | speaker bits | listener bits |', "|" + " --- |" * 6]
    for c in cols:
        for setting, ch in channel([r for r in columns[c] if r.eval is not None]).items():
            if not ch["seeds"]:
                continue
            fmt = ["-" if v is None else f"{v[0]:.3f} ± {v[1]:.3f}" for v in (ch["speaker_bits"], ch["listener_bits"])]
            free = "-" if ch["free_cost"] is None else f"{ch['free_cost'][0]:.2f} ± {ch['free_cost'][1]:.2f}"
            lines.append(f"| {_row(c)} | {setting} | {ch['seeds']} | {free} | {fmt[0]} | {fmt[1]} |")
    return lines


def _missing(columns: dict[str, list[Run]], tested: dict[str, dict], cols: list[str]) -> list[str]:
    problems = [(c, r) for c, runs in columns.items() for r in runs if r.problem]
    missing = [f"{c} x {s}" for c in cols for s in SETTINGS if not tested[c]["table"][s]["seeds"]]
    lines = ["", "## Missing or unfinished runs (not averaged)", ""]
    lines += [f"- {c}: `{r.dir}`: {r.problem}" for c, r in problems] or ["- none"]
    lines += ["", "Cells with no finished run: " + (", ".join(missing) if missing else "none"), ""]
    lines += ["Figure: `fig_readings.png`.", ""]
    return lines


def fig_readings(tested: dict[str, dict], path: Path) -> None:
    """Captures per setting for each reading (grouped bars, 95% CI, seed dots) and the leader's share.
    Readings that count captures as events (respawn) get their own axis: their counts are ~7x smaller."""
    from lf_torchrl.reporting.figures import pyplot, save_figure

    plt = pyplot()
    cols = list(tested)
    colours = {c: plt.get_cmap("tab10").colors[j % 10] for j, c in enumerate(cols)}
    steps = [c for c in cols if not counts_events(c)]
    groups = [g for g in (steps, [c for c in cols if counts_events(c)]) if g]
    fig, axes = plt.subplots(1, len(groups) + 1, figsize=(6.5 * (len(groups) + 1), 4.5))
    width = 0.8 / len(cols)
    for ax, group in zip(axes[:-1], groups, strict=True):
        events = counts_events(group[0])
        gw = 0.8 / len(group)
        for j, c in enumerate(group):
            label = c
            for i, s in enumerate(SETTINGS):
                values = tested[c]["table"][s]["captures_per_100k"]
                if not values:
                    continue
                x = i - 0.4 + gw * (j + 0.5)
                mean, ci = mean_ci(values)
                ax.bar(x, mean, gw, yerr=ci, capsize=2, color=colours[c], label=label)
                label = None  # one legend entry per reading
                ax.scatter(np.full(len(values), x), values, color="black", s=4, zorder=3)
        ax.legend(fontsize=8)
        ax.set_ylabel("capture events per 100,000 steps" if events else "captures (touching steps) per 100,000 steps")
        ax.set_title("Captures, prey respawns (events)" if events else "Captures per setting and reading")
    ax2 = axes[-1]
    for j, c in enumerate(cols):
        label = c
        for i, s in enumerate(SETTINGS):
            if tested[c]["table"][s]["captures_per_100k"]:
                share = tested[c]["table"][s]["leader_share"]
                x = i - 0.4 + width * (j + 0.5)
                ax2.bar(x, 0.0 if math.isnan(share) else share, width, color=colours[c], label=label)
                label = None  # one legend entry per reading
    for a in axes:
        a.set_xticks(range(len(SETTINGS)), ["Case 1", "Case 2", "Case 3", "non-COM"])
    ax2.legend(fontsize=8)
    ax2.set_ylabel("leader's share of captures")
    ax2.set_title("Who captures: the leader's share")
    fig.suptitle("mean over seeds, 95% CI, one dot a seed", fontsize=9)
    save_figure(plt, fig, path, 110)


def sensitivity_report(sweep: Path, paper: Path | None = None, root: Path | None = None) -> dict[str, dict]:
    """Write `<sweep>/results.md` and `fig_readings.png`; returns the matrix by column. The study's own facts (its
    column order and wording, its interim looks, other studies' runs it takes in: `also`, relative to `root`, the
    working directory by default) come from `<sweep>/manifest.yaml` (`reporting/manifest.py`)."""
    root = root or Path.cwd()
    m = load(sweep)
    also = [Path(f) if Path(f).is_absolute() else root / f for f in m.also]
    columns = load_columns(sweep, paper, m.columns, also)
    m.interim_looks += [look for study in also for look in load(study).interim_looks]  # their cells' looks too
    if not columns:
        raise FileNotFoundError(f"sweep={sweep}: no run dir (with a config.yaml) under it")
    tested = matrix_wide(matrix(columns))
    fig_readings(tested, sweep / "fig_readings.png")
    vs_base = against_base(tested)
    vs_grid = grid_against_itself(tested, columns, paper)
    (sweep / "results.md").write_text(results_md(sweep, columns, tested, vs_base, m) + grid_md(vs_grid, paper))
    return {
        "matrix": tested,
        "against_base": vs_base,
        "grid_against_itself": vs_grid,
        "problems": {str(r.dir): r.problem for rs in columns.values() for r in rs if r.problem},
    }


def grid_md(vs_grid: dict | None, paper: Path | None) -> str:
    """results.md's section on how well this project's numbers reproduce across code versions and precision."""
    if vs_grid is None:
        return ""
    now, then = ("; ".join(f"{k} ({len(v)} runs)" for k, v in f.items()) for f in vs_grid["footings"])
    lines = [
        "## The grid against itself",
        "",
        f"The paper column trained now ({now}) against the same configs in `{paper}` ({then}): captures per "
        "100k, the difference with its 95% Welch interval and the two-sided Welch p. How well this project's "
        "own numbers reproduce across code versions and precision.",
        "",
        "| setting | seeds (now vs grid) | now | grid | difference (95% CI) | p, two-sided |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    lines += [
        f"| {r['setting']} | {r['n'][0]} vs {r['n'][1]} | {r['means'][0]:,.0f} | {r['means'][1]:,.0f} | "
        f"{r['diff']:+,.0f} ± {r['ci']:,.0f} | {r['p']:.2g} |"
        for r in vs_grid["rows"]
    ]
    return "\n".join(["", *lines, ""])


def compare(sweep: Path, against: Path) -> list[dict]:
    """Captures per 100k steps of `sweep`'s runs against `against`'s, per setting: two-sided Welch
    test and the difference with its 95% CI; written to `<sweep>/comparison.md`."""
    a = per_setting([r for r in load_runs(sweep, algo=None, nested=True) if r.eval is not None])
    b = per_setting([r for r in load_runs(against, algo=None, nested=True) if r.eval is not None])
    rows = welch_rows(a, b)
    lines = [
        f"# `{sweep}` against `{against}`",
        "",
        "Captures per 100,000 greedy steps, mean over seeds; the difference with its 95% Welch interval and "
        "the two-sided Welch p.",
        "",
        f"| setting | seeds | `{sweep.name}` | `{against.name}` | difference (95% CI) | p, two-sided |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    lines += [
        f"| {r['setting']} | {r['n'][0]} vs {r['n'][1]} | {r['means'][0]:,.0f} | {r['means'][1]:,.0f} | "
        f"{r['diff']:+,.0f} ± {r['ci']:,.0f} | {r['p']:.3g} |"
        for r in rows
    ]
    (sweep / "comparison.md").write_text("\n".join([*lines, ""]))
    return rows
