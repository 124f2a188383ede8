"""`lf-report sweep=<dir> paper=outputs/paper`: the paper's claims under each reading (SPEC §8).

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
from scipy import stats

from lf_torchrl.config import READINGS_FOR_ONE_REWARD
from lf_torchrl.results import SETTINGS, Run, claims, holm_over, load_runs, mean_ci, per_setting, share_interval

COLUMNS = ("paper", "respawn", "narrow_view", "respawn_narrow", "prose_case3", "iddpg", "mappo", "ippo")
OTHER_ALGORITHMS = {  # columns of another algorithm under the paper reading, as results.md describes them
    "iddpg": "the paper reading with decentralised critics",
    "mappo": "the paper reading trained by MAPPO (on-policy, centralised values; its own protocol, README)",
    "ippo": "the paper reading trained by IPPO (MAPPO with each value seeing its own agent only)",
}
COUNTED_AS_EVENTS = ("respawn", "respawn_narrow")  # a capture moves the prey: captures are events, not steps
BASE = {"respawn_narrow": "respawn"}  # the column a column's captures are compared with; the rest: paper
# Cells topped up from 5 to 10 seeds because a verdict's p fell between 0.01 and 0.2 (optional stopping: their
# p values are optimistic). From issue 22 on, n = 10 a cell is fixed in advance and nothing is topped up by p.
TOPPED_UP_BY_P = (
    "narrow_view x case1",
    "narrow_view x case3",
    "respawn x case1",
    "respawn x case2",
    "respawn x case3",
    "respawn x noncom",
    "respawn_narrow x case1",
    "respawn_narrow x case2",
    "respawn_narrow x case3",
    "respawn_narrow x noncom",
    "iddpg x case1",
    "iddpg x noncom",
)


def column_of(run: Run) -> str:
    """The matrix column of a run: its reading (MADDPG), or its algorithm (under the paper reading)."""
    if run.algo == "maddpg":
        return run.reading
    return run.algo if run.reading == "paper" else f"{run.reading}+{run.algo}"


def welch_diff(a: list[float], b: list[float]) -> tuple[float, float]:
    """mean(a) - mean(b) and the half-width of its 95% Welch interval (NaN with fewer than 2 each)."""
    if len(a) < 2 or len(b) < 2:
        return (float(np.mean(a) - np.mean(b)) if a and b else math.nan), math.nan
    va, vb = np.var(a, ddof=1) / len(a), np.var(b, ddof=1) / len(b)
    df = (va + vb) ** 2 / (va**2 / (len(a) - 1) + vb**2 / (len(b) - 1)) if va + vb > 0 else 1.0
    return float(np.mean(a) - np.mean(b)), float(stats.t.ppf(0.975, df) * math.sqrt(va + vb))


def effects(table: dict[str, dict]) -> list[tuple[float, float | tuple[float, float], str]]:
    """Each claim's effect, in `report.claims` order: a capture difference with its 95% Welch half-width, or
    the mean of the seeds' shares with its 95% bootstrap interval (low, high)."""
    cap = {s: table[s]["captures_per_100k"] for s in SETTINGS}

    def share(setting: str, who: str) -> tuple[float, tuple[float, float], str]:
        mean, low, high = share_interval(table[setting][f"{who}_share_per_seed"])
        return mean, (low, high), f"{who} share"

    out = [(*welch_diff(cap[c], cap["noncom"]), "captures / 100k") for c in ("case1", "case2", "case3")]
    out += [share("case1", "leader"), share("case2", "follower")]
    out += [(*welch_diff(cap["case3"], cap[o]), "captures / 100k") for o in ("case1", "case2")]
    return out


def load_columns(sweep: Path, paper: Path | None = None) -> dict[str, list[Run]]:
    """Runs per column, in COLUMNS order (then any other); the paper column from `paper` if the sweep has none."""
    runs = load_runs(sweep, algo=None, nested=True)
    if paper is not None and not any(column_of(r) == "paper" for r in runs):
        runs += [r for r in load_runs(paper, "maddpg") if r.reading == "paper"]
    found: dict[str, list[Run]] = {}
    for r in runs:
        found.setdefault(column_of(r), []).append(r)
    order = [c for c in COLUMNS if c in found] + sorted(set(found) - set(COLUMNS))
    return {c: found[c] for c in order}


def matrix(columns: dict[str, list[Run]]) -> dict[str, dict]:
    """Per column: the table, the tested claims with their effects, the seeds per setting and any borrowed settings."""
    out = {}
    paper = [r for r in columns.get("paper", []) if r.eval is not None]
    for col, runs in columns.items():
        good = [r for r in runs if r.eval is not None]
        borrowed = []
        if col in READINGS_FOR_ONE_REWARD:
            own = READINGS_FOR_ONE_REWARD[col]
            borrowed = sorted({r.reward for r in paper if r.reward != own})
            good = [r for r in good if r.reward == own] + [r for r in paper if r.reward != own]
        table = per_setting(good)
        tested = claims(table)
        for c, (value, ci, unit) in zip(tested, effects(table), strict=True):
            c["effect"], c["effect_ci"], c["unit"] = value, ci, unit
            c["repeat"] = set(c["settings"]) <= set(borrowed)  # only borrowed runs: the paper column's test again
        holm_over(tested, [not c["repeat"] for c in tested])  # each column its own family of its own tests
        out[col] = {"table": table, "claims": tested, "borrowed": borrowed, "footing": footings(good)}
    return out


def footings(runs: list[Run]) -> dict[str, list[str]]:
    """What trained a column's runs: footing -> the runs' names (`unrecorded` where a summary has none)."""
    found: dict[str, list[str]] = {}
    for r in runs:
        label = (r.provenance or {}).get("footing", "unrecorded")
        found.setdefault(label, []).append(r.dir.name)
    return dict(sorted(found.items()))


def own_tests(col: dict) -> tuple[int, int]:
    """(claims that hold after Holm, claims tested) among a column's own tests: repeats are not counted."""
    own = [c for c in col["claims"] if not c["repeat"] and not math.isnan(c["p"])]
    return sum(c["holds_holm"] for c in own), len(own)


def _cell(c: dict) -> str:
    if math.isnan(c["p"]):
        return "n/a"
    if c["repeat"]:
        return "repeat (the paper column's)"
    verdict = "**yes**" if c["holds_holm"] else "no"
    if c["unit"] == "captures / 100k":
        effect = f"{c['effect']:+,.0f}" + ("" if math.isnan(c["effect_ci"]) else f" ± {c['effect_ci']:,.0f}")
    else:
        low, high = c["effect_ci"]
        effect = f"{c['effect']:.3f}" + ("" if math.isnan(low) else f" [{low:.3f}, {high:.3f}]")
    return f"{verdict} (p {c['p_holm']:.2g}; {effect})"


def channel(runs: list[Run]) -> dict[str, dict[str, tuple[float, float] | None]]:
    """Per COM setting, from analysis.json: the cost of forcing "free" (captures/episode), speaker and listener bits."""
    out = {}
    for setting in ("case1", "case2", "case3"):
        found = [r.analysis for r in runs if r.reward == setting and r.analysis]
        info = [a["information"] for a in found if a.get("information")]
        out[setting] = {
            "free_cost": mean_ci([-a["intervention_change"]["free/push_kept"] for a in found]) if found else None,
            "speaker_bits": mean_ci([i["speaker_bits"] for i in info]) if info else None,
            "listener_bits": mean_ci([float(np.mean(i["listener_bits_per_follower"])) for i in info]) if info else None,
            "seeds": len(found),
        }
    return out


def _row(column: str) -> str:
    return f"{column} (events)" if column in COUNTED_AS_EVENTS else column


def results_md(sweep: Path, columns: dict[str, list[Run]], tested: dict[str, dict], vs_base: dict[str, dict]) -> str:
    cols = list(tested)
    others = "; ".join(f"`{c}` is {OTHER_ALGORITHMS[c]}" for c in cols if c in OTHER_ALGORITHMS)
    lines = [
        f"# Which readings reproduce the paper: `{sweep}`",
        "",
        "Each column is one reading of what the paper leaves open (SPEC §8), MADDPG, the full protocol "
        f"(45,000 episodes, 100,000 greedy steps){'; ' + others if others else ''}. "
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
        "Under `respawn` and `respawn_narrow` a capture moves the prey to a random point, so captures are "
        "**events**; elsewhere they are touching steps (MPE counting). Compare verdicts across that line, "
        "not capture counts.",
        "",
        "## The claims matrix",
        "",
        "| claim | " + " | ".join(cols) + " |",
        "| --- |" + " --- |" * len(cols),
    ]
    for i, claim in enumerate(tested[cols[0]]["claims"]):
        lines.append(f"| {claim['claim']} | " + " | ".join(_cell(tested[c]["claims"][i]) for c in cols) + " |")
    counts = (own_tests(tested[c]) for c in cols)
    lines.append(
        "| own claims that hold / own tests (Holm family) | " + " | ".join(f"{h} / {n}" for h, n in counts) + " |"
    )
    lines += ["", "Seeds per setting (case1 / case2 / case3 / non-COM):", ""]
    for c in cols:
        seeds = " / ".join(str(len(tested[c]["table"][s]["seeds"])) for s in SETTINGS)
        borrowed = tested[c]["borrowed"]
        note = f" ({', '.join(borrowed)} from the paper column: this reading does not change them)" if borrowed else ""
        lines.append(f"- {c}: {seeds}{note}")
    lines += [
        "",
        "Topped up from 5 to 10 seeds because a p fell between 0.01 and 0.2 (optional stopping, so their p "
        "values are optimistic): " + ", ".join(TOPPED_UP_BY_P) + ". Every other cell's n was fixed before it ran.",
    ]
    lines += ["", "## The capture claims by rank (robustness)", ""]
    lines += [
        "One-sided Mann-Whitney U p over seeds (exact), raw, with Welch's raw p in brackets: a verdict that "
        "rests on one far seed shows here as a rank p well above Welch's.",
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
    lines += ["", "## What trained each column (footing)", ""]
    lines += [
        "A footing is the training code's numerics version, the precision and the machine's matmul kind "
        "(`summary.json` -> `provenance`; `lf_torchrl/provenance.py`): runs on one footing differ only by "
        "their config. A column whose runs stand on more than one is named **mixed**.",
        "",
        "| column | footing: runs |",
        "| --- | --- |",
    ]
    for c in cols:
        found = tested[c]["footing"]
        cell = "; ".join(f"{label}: {len(names)}" for label, names in found.items())
        lines.append(f"| {c} | {'**mixed**: ' if len(found) > 1 else ''}{cell} |")
    lines += [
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
    if vs_base:
        lines += ["", "## Each column against its base column, per setting", ""]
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
    lines += ["", "## The channel per reading (lf-analyze; mean ± 95% CI over seeds)", ""]
    lines += ['Cost of forcing every command to "free" (captures per episode lost), speaker and listener bits.', ""]
    lines += ['| reading | setting | seeds | cost of "free" | speaker bits | listener bits |', "|" + " --- |" * 6]
    for c in cols:
        for setting, ch in channel([r for r in columns[c] if r.eval is not None]).items():
            if not ch["seeds"]:
                continue
            fmt = ["-" if v is None else f"{v[0]:.3f} ± {v[1]:.3f}" for v in (ch["speaker_bits"], ch["listener_bits"])]
            free = "-" if ch["free_cost"] is None else f"{ch['free_cost'][0]:.2f} ± {ch['free_cost'][1]:.2f}"
            lines.append(f"| {_row(c)} | {setting} | {ch['seeds']} | {free} | {fmt[0]} | {fmt[1]} |")
    problems = [(c, r) for c, runs in columns.items() for r in runs if r.problem]
    missing = [f"{c} x {s}" for c in cols for s in SETTINGS if not tested[c]["table"][s]["seeds"]]
    lines += ["", "## Missing or unfinished runs (not averaged)", ""]
    lines += [f"- {c}: `{r.dir}`: {r.problem}" for c, r in problems] or ["- none"]
    lines += ["", "Cells with no finished run: " + (", ".join(missing) if missing else "none"), ""]
    lines += ["Figure: `fig_readings.png`.", ""]
    return "\n".join(lines)


def fig_readings(tested: dict[str, dict], path: Path) -> None:
    """Captures per setting for each reading (grouped bars, 95% CI, seed dots) and the leader's share.
    Readings that count captures as events (respawn) get their own axis: their counts are ~7x smaller."""
    from lf_torchrl.figures import pyplot, save_figure

    plt = pyplot()
    cols = list(tested)
    colours = {c: plt.get_cmap("tab10").colors[j % 10] for j, c in enumerate(cols)}
    steps = [c for c in cols if c not in COUNTED_AS_EVENTS]
    groups = [g for g in (steps, [c for c in cols if c in COUNTED_AS_EVENTS]) if g]
    fig, axes = plt.subplots(1, len(groups) + 1, figsize=(6.5 * (len(groups) + 1), 4.5))
    width = 0.8 / len(cols)
    for ax, group in zip(axes[:-1], groups, strict=True):
        events = group[0] in COUNTED_AS_EVENTS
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


def sensitivity_report(sweep: Path, paper: Path | None = None) -> dict[str, dict]:
    """Write `<sweep>/results.md` and `fig_readings.png`; returns the matrix by column."""
    columns = load_columns(sweep, paper)
    if not columns:
        raise FileNotFoundError(f"sweep={sweep}: no run dir (with a config.yaml) under it")
    tested = matrix(columns)
    fig_readings(tested, sweep / "fig_readings.png")
    vs_base = against_base(tested)
    vs_grid = grid_against_itself(tested, columns, paper)
    (sweep / "results.md").write_text(results_md(sweep, columns, tested, vs_base) + grid_md(vs_grid, paper))
    return {
        "matrix": tested,
        "against_base": vs_base,
        "grid_against_itself": vs_grid,
        "problems": {str(r.dir): r.problem for rs in columns.values() for r in rs if r.problem},
    }


def welch_rows(a: dict[str, dict], b: dict[str, dict], settings: tuple[str, ...] = SETTINGS) -> list[dict]:
    """Captures per 100k of table `a` against table `b` (`per_setting`), per setting with runs on both
    sides: the means, the difference with its 95% Welch interval and the two-sided Welch p."""
    rows = []
    for s in settings:
        x, y = a[s]["captures_per_100k"], b[s]["captures_per_100k"]
        if not x or not y:
            continue
        diff, ci = welch_diff(x, y)
        p = float(stats.ttest_ind(x, y, equal_var=False).pvalue) if len(x) > 1 and len(y) > 1 else math.nan
        rows.append(
            {
                "setting": s,
                "n": (len(x), len(y)),
                "means": (float(np.mean(x)), float(np.mean(y))),
                "diff": diff,
                "ci": ci,
                "p": p,
            }
        )
    return rows


def against_base(tested: dict[str, dict]) -> dict[str, dict]:
    """Each column's own runs against its base column's (`BASE`: the paper column, or respawn for
    respawn_narrow, so that events meet events), per setting (`welch_rows`). Left out: settings a column
    borrows from the paper column, columns whose base has no runs, and respawn (events against steps)."""
    out = {}
    for c, t in tested.items():
        base = BASE.get(c, "paper")
        events_meet_steps = (c in COUNTED_AS_EVENTS) != (base in COUNTED_AS_EVENTS)  # respawn: no base
        if c == "paper" or base not in tested or events_meet_steps:
            continue
        settings = tuple(s for s in SETTINGS if s not in t["borrowed"])
        out[c] = {"base": base, "rows": welch_rows(t["table"], tested[base]["table"], settings)}
    return out


def grid_against_itself(tested: dict[str, dict], columns: dict[str, list[Run]], paper: Path | None) -> dict | None:
    """The same configs trained twice: the sweep's own paper column (the study's footing) against the grid
    in `paper` (another code version and precision), per setting (`welch_rows`); None unless both exist.
    (`load_columns` takes the paper column from `paper` only when the sweep has none of its own.)"""
    if paper is None or "paper" not in tested:
        return None
    if any(paper.resolve() in r.dir.resolve().parents for r in columns["paper"]):
        return None  # the paper column is the grid itself
    grid = [r for r in load_runs(paper, "maddpg") if r.reading == "paper" and r.eval is not None]
    return {
        "rows": welch_rows(tested["paper"]["table"], per_setting(grid)),
        "footings": (tested["paper"]["footing"], footings(grid)),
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
