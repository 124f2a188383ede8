"""The README's generated blocks: `lf-report readme=README.md grid=<sweep>` (the results block: captures per
setting, the leader's share, each of the paper's claims with its test), `lf-report readme=README.md
replication=<study>` (which claims replicate in each column, and what the replicates say about a gap between the
first two trainings) and `lf-report readme=README.md cards=<folder>` (the channel: what the leaders' commands carry,
how far a command moves a follower, and what a team keeps with another seed's followers); `lf-report
policies=<folder>` writes the table of a folder's policy files into its README.md (each team's evaluation).

Each block sits between two markers; everything between them is written here from the runs, sentences included, so
no number or count in it is typed by hand. `tests/test_readme.py` regenerates both and fails where the README
differs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lf_torchrl.reporting.results import ALPHA, SETTINGS, claims, load_runs, mean_ci, per_setting

START = "<!-- results: written by `lf-report readme=README.md grid=studies/paper_grid`; edit the runs, not this -->"
END = "<!-- results: end -->"
REPLICATION_START = (
    "<!-- replication: written by `lf-report readme=README.md replication=studies/replication`; "
    "edit the runs, not this -->"
)
REPLICATION_END = "<!-- replication: end -->"
CHANNEL_START = (
    "<!-- channel: written by `lf-report readme=README.md cards=studies/replication/runs`; edit the runs, not this -->"
)
CHANNEL_END = "<!-- channel: end -->"
TEAMS_START = "<!-- teams: written by `lf-report policies=<this folder>`; edit the files, not this -->"
TEAMS_END = "<!-- teams: end -->"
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


def replication_block(study: Path) -> str:
    """The replication block's text (markers included) for the study at `study` (its manifest's trainings)."""
    from lf_torchrl.reporting.replication import claim_rows, gap_reading, load_trainings, share_rows

    columns = load_trainings(study, Path.cwd())
    lines = [
        REPLICATION_START,
        f"The replication ({study.as_posix()}): each column trained again from new seeds. A claim replicates when it "
        "holds on the pooled seeds with training as a stratum (Holm over the column's capture claims) and its "
        "effect has the same sign in every training.",
        "",
        "| column | trainings (settings trained, if not all four) | capture claims that replicate | "
        "who-captures claims that hold in every training |",
        "| --- | --- | --- | --- |",
    ]
    notes = []
    for column, trainings in columns.items():
        claims = [c for c in claim_rows(trainings) if len(c["own"]) > 1]
        held = [c["claim"] for c in claims if c["replicates"]]
        named = ", ".join(
            t.name if len(t.settings) == len(SETTINGS) else f"{t.name} ({', '.join(t.settings)})" for t in trainings
        )
        shares = [c for c in share_rows(trainings) if len(c["own"]) > 1]
        kept = [c["claim"] for c in shares if c["replicates"]]
        lines.append(
            f"| {column} | {named} | {len(held)} of {len(claims)}{': ' if held else ''}{'; '.join(held)} | "
            f"{len(kept)} of {len(shares)}{': ' if kept else ''}{'; '.join(kept)} |"
        )
        for g in gap_reading(trainings):
            sides = "; ".join(f"the {t['training']}: {t['side']}" for t in g["later"])
            notes.append(
                f"- {column}, {g['setting']}: {g['first']} and {g['second']} differ by {g['gap']['diff']:+,.0f} "
                f"captures per 100k steps (p {g['gap']['p']:.2g}); {sides or 'no later training of it yet'}."
            )
    lines += ["", *notes] if notes else []
    lines.append(REPLICATION_END)
    return "\n".join(lines)


def channel_block(folder: Path) -> str:
    """The channel block's text (markers included) from the channel cards and cross-play results under `folder`."""
    from lf_torchrl.reporting.cards import load_cards, load_crossplay

    cards, crossplay = load_cards(folder), load_crossplay(folder)
    if not cards:
        raise FileNotFoundError(f"cards={folder}: no channel_card.json under it (lf-analyze run=<...> card=only)")
    lines = [
        CHANNEL_START,
        f"Does a command mean anything, does anyone listen, and is the meaning shared ({folder.as_posix()}: each COM "
        "team's channel card, and each setting's teams played with one another's; means over the teams)?",
        "",
        "| algorithm | setting | teams | I(command; prey's bearing), bits: teams above their null | a follower's force "
        "moved by the command it hears | captures an episode: self-play / another seed's followers / relabelled |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    kept: dict[str, list[tuple[float, float]]] = {}
    above = total = 0
    for (reward, algo), group in sorted(cards.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        bits = np.mean([c["signalling_bearing"]["bits"] for c in group])
        n_above = sum(c["signalling_bearing"]["p"] < 0.05 for c in group)
        above, total = above + n_above, total + len(group)
        x = crossplay.get((reward, algo))
        played = "-"
        if x is not None:
            played = f"{x['self_play_mean']:.1f} / {x['cross_play_mean']:.1f} / {x['relabelled_cross_play_mean']:.1f}"
            kept.setdefault(algo, []).append(
                (x["cross_play_mean"] / x["self_play_mean"], x["relabelled_cross_play_mean"] / x["self_play_mean"])
            )
        influence = np.mean([c["influence"] for c in group])
        lines.append(
            f"| {algo} | {reward} | {len(group)} | {bits:.3f}: {n_above} of {len(group)} | {influence:.3f} | {played} |"
        )
    lines += [
        "",
        f"- The leader's commands carry the prey's bearing above their permutation null in {above} of {total} teams.",
    ]

    def span(values: list[float]) -> str:
        low, high = round(100 * min(values)), round(100 * max(values))
        return f"{low}%" if low == high else f"{low}-{high}%"

    for algo, ratios in kept.items():
        lines.append(
            f"- {algo}: with another seed's followers the teams capture {span([r[0] for r in ratios])} of what they "
            f"capture in self-play, and {span([r[1] for r in ratios])} with the leader's commands relabelled onto "
            f"the followers' meanings (the mean over the pairs of a setting's teams, against the mean self-play; "
            f"{len(ratios)} setting{'s' if len(ratios) > 1 else ''})."
        )
    lines.append(CHANNEL_END)
    return "\n".join(lines)


def policies_block(folder: Path) -> str:
    """The teams block (markers included): each policy file under `folder` with its evaluation (`<name>.eval.json`,
    written by `lf-evaluate run=<name>.pt`), its size, and the other files made from it."""
    import json

    rows = []
    for pt in sorted(folder.glob("*.pt")):
        path = pt.with_suffix(".eval.json")
        if not path.is_file():
            raise FileNotFoundError(f"policies={folder}: {pt.name} has no {path.name} (lf-evaluate run={pt})")
        e = json.loads(path.read_text())
        t = e["trained"]
        made = [f.name.removeprefix(pt.stem + ".") for f in sorted(folder.glob(f"{pt.stem}.*")) if f != pt]
        rows.append(
            f"| `{pt.name}` | {e['algo']} | {e['reward']} | {e['seed']} | {e['trained_episodes']:,} | "
            f"{pt.stat().st_size / 1000:.0f} KB | {t['captures'] * 100_000 / t['steps']:,.0f} | "
            f"{t['leader_share']:.3f} | {e['random']['captures'] * 100_000 / e['random']['steps']:,.0f} | "
            f"{', '.join(made)} |"
        )
    if not rows:
        raise FileNotFoundError(f"policies={folder}: no policy file (*.pt) in it (lf-evaluate run=<run> export=<file>)")
    return "\n".join(
        [
            TEAMS_START,
            "| file | algorithm | setting | seed | trained episodes | size | captures per 100k greedy steps | "
            "leader's share | random predators | beside it |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
            *rows,
            TEAMS_END,
        ]
    )


def write_block(readme: Path, start: str, end: str, block: str) -> bool:
    """Replace the block between `start` and `end` in `readme` with `block`; whether the file changed."""
    text = readme.read_text()
    if start not in text or end not in text:
        raise ValueError(f"{readme}: no generated block (a line '{start}' ... '{end}')")
    head, rest = text.split(start, 1)
    _, tail = rest.split(end, 1)
    new = head + block + tail
    if new != text:
        readme.write_text(new)
    return new != text


def write_readme(
    readme: Path, grid: Path | None = None, replication: Path | None = None, cards: Path | None = None
) -> bool:
    """Write the results block from `grid`, the replication block from `replication` and the channel block from
    `cards`, those given; whether the README changed."""
    blocks = []  # every block built before any is written: one that fails leaves the README as it was
    if grid is not None:
        blocks.append((START, END, results_block(grid)))
    if replication is not None:
        blocks.append((REPLICATION_START, REPLICATION_END, replication_block(replication)))
    if cards is not None:
        blocks.append((CHANNEL_START, CHANNEL_END, channel_block(cards)))
    changed = False
    for start, end, block in blocks:
        changed |= write_block(readme, start, end, block)
    return changed
