"""The README's results block, generated from the committed runs: `lf-report readme=README.md grid=<sweep>`.

The block sits between two markers; everything between them is written here from the grid's runs (captures per
setting, the leader's share, each of the paper's claims with its test), sentences included, so no number or
count in it is typed by hand. `tests/test_readme.py` regenerates it and fails where the README differs.
"""

from __future__ import annotations

from pathlib import Path

from lf_torchrl.reporting.results import ALPHA, SETTINGS, claims, load_runs, mean_ci, per_setting

START = "<!-- results: written by `lf-report readme=README.md grid=studies/paper_grid`; edit the runs, not this -->"
END = "<!-- results: end -->"
NAMES = {"case1": "Case 1", "case2": "Case 2", "case3": "Case 3", "noncom": "non-COM"}


def results_block(grid: Path) -> str:
    """The block's text (markers included) for the grid at `grid`."""
    runs = load_runs(grid, "maddpg")
    missing = [r for r in runs if r.problem]
    if missing:
        first = missing[0]
        raise ValueError(f"grid={grid}: {len(missing)} runs not usable, e.g. {first.dir.name}: {first.problem}")
    table = per_setting(runs)
    tested = claims(table)
    seeds = sorted({len(table[s]["seeds"]) for s in SETTINGS})
    lines = [
        START,
        f"The paper's grid ({grid.as_posix()}): MADDPG, 4 settings x {'/'.join(map(str, seeds))} seeds of the paper's "
        "protocol, each team evaluated for 100,000 greedy steps.",
        "",
        "| setting | captures per 100k steps, mean ± 95% CI | leader's share | random predators |",
        "| --- | --- | --- | --- |",
    ]
    for s in SETTINGS:
        mean, ci = mean_ci(table[s]["captures_per_100k"])
        rnd, _ = mean_ci(table[s]["random_per_100k"])
        lines.append(f"| {NAMES[s]} | {mean:,.0f} ± {ci:,.0f} | {table[s]['leader_share']:.3f} | {rnd:,.0f} |")
    held = [c for c in tested if c["holds_holm"]]
    lines += [
        "",
        f"The paper's claims, one-sided tests over seeds at alpha {ALPHA}, Holm-adjusted over the {len(tested)}: "
        f"{len(held)} of {len(tested)} hold in this grid.",
        "",
    ]
    for c in tested:
        verdict = "holds" if c["holds_holm"] else "does not hold"
        lines.append(f"- {c['claim']}: **{verdict}** ({c['test']}, Holm p = {c['p_holm']:.2g})")
    lines.append(END)
    return "\n".join(lines)


def write_readme(readme: Path, grid: Path) -> bool:
    """Replace the block in `readme` with one generated from `grid`; whether the file changed."""
    text = readme.read_text()
    if START not in text or END not in text:
        raise ValueError(f"{readme}: no results block (a line '{START}' ... '{END}')")
    head, rest = text.split(START, 1)
    _, tail = rest.split(END, 1)
    new = head + results_block(grid) + tail
    if new != text:
        readme.write_text(new)
    return new != text
