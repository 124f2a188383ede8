"""`lf-report replication=<study>`: the same column trained several times, each training a stratum.

The study's manifest names, per column, its trainings (`trainings: {<column>: [{name, sweep, algo, settings}]}`,
sweeps relative to the repository root or absolute). For each setting: every training's seeds, mean and 95%
interval, the between-training variance against the within-training (seed) variance and the F test that the
trainings differ; over the settings, a test of training x setting. For each claim: each training's own verdict,
and whether it **replicates**: it holds on the pooled seeds with training as a stratum (Holm over the column's
claims) and its effect has the same sign in every training (`inference.replicates`); a claim of who captures, when
it holds in every training of all four settings. Written to `<study>/results.md`.
"""

from __future__ import annotations

import csv
import math
import statistics
from dataclasses import dataclass
from pathlib import Path

import yaml

from lf_torchrl.reporting import inference as inf
from lf_torchrl.reporting.cards import channel_section
from lf_torchrl.reporting.readings import welch_rows
from lf_torchrl.reporting.results import (
    ALPHA,
    FOLLOWERS_CONTRAST,
    SETTINGS,
    claims,
    load_runs,
    mean_ci,
    per_setting,
    welch,
)

SHARE_CLAIMS = ("case1: most captures are the leader's", FOLLOWERS_CONTRAST)
CAPTURE_CLAIMS = [
    ("case1", "noncom"),
    ("case2", "noncom"),
    ("case3", "noncom"),
    ("case3", "case1"),
    ("case3", "case2"),
]


@dataclass
class Training:
    name: str
    table: dict[str, dict]  # per_setting's table of its runs
    settings: tuple[str, ...]  # the settings it trained
    footings: tuple[str, ...] = ()  # what trained its runs (their provenance), each footing once


def load_trainings(study: Path, root: Path) -> dict[str, list[Training]]:
    """The manifest's trainings of each column, their runs loaded (finished and evaluated ones only)."""
    path = study / "manifest.yaml"
    trainings = (yaml.safe_load(path.read_text()) or {}).get("trainings") if path.is_file() else None
    if not trainings:
        raise ValueError(f"{path}: no trainings (trainings: {{<column>: [{{name, sweep, algo}}]}})")
    out: dict[str, list[Training]] = {}
    for column, entries in trainings.items():
        for e in entries:
            try:
                sweeps, algo = e["sweep"], e["algo"]
            except (KeyError, TypeError):
                raise ValueError(f"{path}: trainings.{column}: each needs a sweep and an algo, got {e!r}") from None
            runs = []
            for sweep in [sweeps] if isinstance(sweeps, str) else sweeps:
                where = Path(sweep) if Path(sweep).is_absolute() else root / sweep
                if not where.is_dir():
                    raise FileNotFoundError(f"{path}: trainings.{column}.{e.get('name')}: no dir {where}")
                runs += [r for r in load_runs(where, algo) if r.reading == "paper"]
            table = per_setting([r for r in runs if r.eval is not None])
            wanted = tuple(e.get("settings") or SETTINGS)
            trained = tuple(s for s in wanted if table[s]["seeds"])
            kept = [r for r in runs if r.eval is not None and r.reward in trained]
            footings = tuple(sorted({(r.provenance or {}).get("footing", "unrecorded") for r in kept}))
            out.setdefault(column, []).append(Training(e.get("name", sweep), table, trained, footings))
    return out


def setting_rows(trainings: list[Training], setting: str) -> dict:
    """Each training's captures in `setting`, and their variance components over trainings."""
    groups = [(t.name, t.table[setting]["captures_per_100k"]) for t in trainings if setting in t.settings]
    rows = [{"training": n, "seeds": len(v), "mean_ci": mean_ci(v)} for n, v in groups]
    components = inf.variance_components([v for _, v in groups]) if len(groups) > 1 else None
    return {"rows": rows, "components": components}


def claim_rows(trainings: list[Training]) -> list[dict]:
    """Per capture claim: each training's own one-sided Welch verdict, and the pooled stratified test."""
    out = []
    for a, b in CAPTURE_CLAIMS:
        having = [t for t in trainings if a in t.settings and b in t.settings]
        own = [(t.name, *welch(t.table[a]["captures_per_100k"], t.table[b]["captures_per_100k"])) for t in having]
        pairs = [(t.table[a]["captures_per_100k"], t.table[b]["captures_per_100k"]) for t in having]
        pooled = inf.stratified_difference(pairs) if pairs else None
        out.append({"claim": f"{a} captures more than {b.replace('noncom', 'non-COM')}", "own": own, "pooled": pooled})
    adjusted = inf.corrected([c["pooled"]["p"] if c["pooled"] else math.nan for c in out], "holm")
    for c, p in zip(out, adjusted, strict=True):
        c["p_holm"] = p
        c["replicates"] = bool(c["pooled"] and len(c["own"]) > 1 and p < ALPHA and c["pooled"]["same_sign"])
    return out


def share_rows(trainings: list[Training]) -> list[dict]:
    """Per share claim (who captures): each training's own verdict, its test as `results.claims` runs it (unadjusted);
    it replicates when it holds in every training of all four settings, and there are two or more."""
    full = [t for t in trainings if set(t.settings) == set(SETTINGS)]
    out = []
    for name in SHARE_CLAIMS:
        own = []
        for t in full:
            c = next(c for c in claims(t.table) if c["claim"] == name)
            own.append((t.name, c["p"], c["holds"]))
        out.append({"claim": name, "own": own, "replicates": len(own) > 1 and all(h for _, _, h in own)})
    return out


def pairs_of(trainings: list[Training], setting: str) -> list[tuple[Training, Training]]:
    """Every pair of the trainings that trained `setting`, in the manifest's order."""
    having = [t for t in trainings if setting in t.settings]
    return [(x, y) for i, x in enumerate(having) for y in having[i + 1 :]]


def interaction(trainings: list[Training]) -> dict | None:
    """Training x setting over the trainings that trained every setting (None with fewer than two)."""
    full = [t for t in trainings if set(t.settings) == set(SETTINGS)]
    if len(full) < 2:
        return None
    return inf.interaction_test({(t.name, s): t.table[s]["captures_per_100k"] for t in full for s in SETTINGS})


def gap_reading(trainings: list[Training]) -> list[dict]:
    """Where the first two trainings of a column differ in a setting (two-sided Welch p < alpha): each later training
    against both, and which of the two it is like (differs from one at alpha and not from the other)."""
    if len(trainings) < 3:
        return []
    first, second, *later = trainings
    out = []
    for s in SETTINGS:
        gap = welch_rows(first.table, second.table, (s,))
        if not gap or not gap[0]["p"] < ALPHA:
            continue
        seen = []
        for t in later:
            if s not in t.settings:
                continue
            (a,), (b,) = welch_rows(t.table, first.table, (s,)), welch_rows(t.table, second.table, (s,))
            if a["p"] < ALPHA <= b["p"]:
                side = f"like {second.name}, unlike {first.name}"
            elif b["p"] < ALPHA <= a["p"]:
                side = f"like {first.name}, unlike {second.name}"
            elif a["p"] >= ALPHA and b["p"] >= ALPHA:
                side = "unlike neither"
            else:
                side = "unlike both"
            seen.append({"training": t.name, "against_first": a, "against_second": b, "side": side})
        involved = [first, second, *(t for t in later if s in t.settings)]
        footings = {t.name: t.footings for t in involved}
        out.append(
            {
                "setting": s,
                "first": first.name,
                "second": second.name,
                "gap": gap[0],
                "later": seen,
                "footings": footings,
            }
        )
    return out


def _curves(run_dir: Path) -> list[tuple[int, float, float]]:
    """(frames a seed, wall s, greedy captures per episode) of every in-training evaluation of a run."""
    with (run_dir / "metrics.csv").open() as f:
        rows = list(csv.DictReader(f))
    return [(int(r["frames"]), float(r["wall_s"]), float(r["eval_captures_per_episode"])) for r in rows
            if r.get("eval_captures_per_episode")]  # fmt: skip


def families_on_one_basis(runs: Path, off: str, on: str) -> list[dict]:
    """Two algorithms trained by one commit on one machine as 10-seed populations (`runs`: <setting>_<algo>_seed*),
    per setting: the greedy captures per episode of the in-training evaluation, `off`'s at the end and at `on`'s
    final env-steps, `on`'s at its end; and the wall time `on` takes to reach `off`'s final captures (each seed's
    first evaluation at or above the mean of `off`'s final ones) over `off`'s whole run, a median over seeds."""
    out = []
    for s in SETTINGS:
        a = {d.name: _curves(d) for d in sorted(runs.glob(f"{s}_{off}_seed*")) if (d / "summary.json").is_file()}
        b = {d.name: _curves(d) for d in sorted(runs.glob(f"{s}_{on}_seed*")) if (d / "summary.json").is_file()}
        a, b = {k: v for k, v in a.items() if v}, {k: v for k, v in b.items() if v}
        if not a or not b:
            continue
        final_a = statistics.fmean(c[-1][2] for c in a.values())
        end_b = min(c[-1][0] for c in b.values())
        at_b = [next((e for f, _, e in reversed(c) if f <= end_b), math.nan) for c in a.values()]
        wall_a = statistics.median(c[-1][1] for c in a.values())
        reach = [next((w for _, w, e in c if e >= final_a), None) for c in b.values()]
        reached = [w / wall_a for w in reach if w is not None]
        out.append(
            {
                "setting": s,
                "seeds": (len(a), len(b)),
                "frames": (max(c[-1][0] for c in a.values()), end_b),
                "off_final": final_a,
                "off_at_on_frames": statistics.fmean(at_b),
                "on_final": statistics.fmean(c[-1][2] for c in b.values()),
                "off_wall_s": wall_a,
                "time_fraction": statistics.median(reached) if reached else None,
                "never": len(reach) - len(reached),
            }
        )
    return out


def replication_report(study: Path, root: Path | None = None) -> dict:
    """Write `<study>/results.md` from the manifest's trainings; returns what it wrote, by column."""
    root = root or Path.cwd()
    columns = load_trainings(study, root)
    out = {}
    lines = [
        f"# Replication: `{study}`",
        "",
        "Each column's trainings are the same configs trained again (new seeds, another commit, precision or "
        "machine: each training's footing is in its runs). A claim **replicates** when it holds on the pooled "
        f"seeds with training as a stratum (inverse-variance weighted, one-sided z, Holm over the column's claims, "
        f"alpha {ALPHA}) and its effect has the same sign in every training; each training's own verdict (Welch, "
        "one-sided) is beside it. Captures per 100,000 greedy steps.",
        "",
    ]
    for column, trainings in columns.items():
        per_setting_rows = {s: setting_rows(trainings, s) for s in SETTINGS}
        claims = claim_rows(trainings)
        crossed = interaction(trainings)
        out[column] = {"settings": per_setting_rows, "claims": claims, "interaction": crossed}
        lines += [f"## {column}", "", "| setting | training | seeds | mean ± 95% CI |", "| --- | --- | --- | --- |"]
        for s in SETTINGS:
            for r in per_setting_rows[s]["rows"]:
                mean, ci = r["mean_ci"]
                lines.append(f"| {s} | {r['training']} | {r['seeds']} | {mean:,.0f} ± {ci:,.0f} |")
        lines += [
            "",
            "Each pair of trainings, per setting: the difference of means with its 95% Welch interval, two-sided p.",
        ]
        lines += ["", "| setting | trainings | difference | p |", "| --- | --- | --- | --- |"]
        for s in SETTINGS:
            for x, y in pairs_of(trainings, s):
                (row,) = welch_rows(x.table, y.table, (s,))
                lines.append(f"| {s} | {x.name} - {y.name} | {row['diff']:+,.0f} ± {row['ci']:,.0f} | {row['p']:.2g} |")
        lines += [
            "",
            "| setting | between-training variance | within-training (seed) variance | trainings differ (F, p) |",
        ]
        lines += ["| --- | --- | --- | --- |"]
        for s in SETTINGS:
            c = per_setting_rows[s]["components"]
            if c is None:
                lines.append(f"| {s} | - | - | one training |")
                continue
            lines.append(f"| {s} | {c['between']:,.0f} | {c['within']:,.0f} | F {c['f']:.2f}, p {c['p']:.2g} |")
        if crossed is None:
            lines += ["", "Training x setting: fewer than two trainings of every setting."]
        else:
            lines += [
                "",
                f"Training x setting (trainings of all four settings): F {crossed['f']:.2f} on {crossed['df'][0]} and "
                f"{crossed['df'][1]} df, p {crossed['p']:.2g}.",
            ]
        head = "| claim | each training's own verdict (one-sided p) | pooled difference (one-sided z p, Holm) |"
        lines += ["", head + " replicates |"]
        lines += ["| --- | --- | --- | --- |"]
        for c in claims:
            own = "; ".join(f"{n}: {'yes' if h else 'no'} ({p:.2g})" for n, p, h in c["own"]) or "-"
            pooled = c["pooled"]
            pooled_txt = (
                "-" if pooled is None else f"{pooled['diff']:+,.0f} (p {pooled['p']:.2g}, Holm {c['p_holm']:.2g})"
            )
            verdict = "**yes**" if c["replicates"] else "no" if len(c["own"]) > 1 else "one training"
            lines.append(f"| {c['claim']} | {own} | {pooled_txt} | {verdict} |")
        counted = [c for c in claims if len(c["own"]) > 1]
        lines += [
            "",
            f"{sum(c['replicates'] for c in counted)} of the {len(counted)} capture claims tested in more than one "
            f"training replicate in the {column} column.",
            "",
        ]
        shares = share_rows(trainings)
        out[column]["shares"] = shares
        lines += [
            "Who captures: each training of all four settings with its own verdict (the test the paper's claims use, "
            "unadjusted); a claim replicates when it holds in every one of them.",
            "",
            "| claim | each training's own verdict (one-sided p) | replicates |",
            "| --- | --- | --- |",
        ]
        for c in shares:
            own = "; ".join(f"{n}: {'yes' if h else 'no'} ({p:.2g})" for n, p, h in c["own"]) or "-"
            verdict = "**yes**" if c["replicates"] else "no" if len(c["own"]) > 1 else "one training"
            lines.append(f"| {c['claim']} | {own} | {verdict} |")
        lines.append("")
        gaps = gap_reading(trainings)
        out[column]["gaps"] = gaps
        if gaps:
            lines += [f"Where the first two trainings of the {column} column differ (two-sided p < {ALPHA}):", ""]
        for g in gaps:
            d = g["gap"]
            lines.append(
                f"- {g['setting']}: {g['first']} - {g['second']} {d['diff']:+,.0f} ± {d['ci']:,.0f} (p {d['p']:.2g}). "
                + " ".join(
                    f"The {t['training']} ({t['against_first']['means'][0]:,.0f}) against {g['first']} "
                    f"{t['against_first']['diff']:+,.0f} (p {t['against_first']['p']:.2g}), against {g['second']} "
                    f"{t['against_second']['diff']:+,.0f} (p {t['against_second']['p']:.2g}): {t['side']}."
                    for t in g["later"]
                )
                + " Footings: "
                + "; ".join(f"{n}: {', '.join(f) or 'unrecorded'}" for n, f in g["footings"].items())
                + "."
            )
        if gaps:
            lines.append("")
    basis = (yaml.safe_load((study / "manifest.yaml").read_text()) or {}).get("basis")
    if basis:
        where = Path(basis["runs"]) if Path(basis["runs"]).is_absolute() else root / basis["runs"]
        rows = families_on_one_basis(where, basis["off_policy"], basis["on_policy"])
        off, on = basis["off_policy"], basis["on_policy"]
        lines += [
            f"## {off} and {on} on one basis",
            "",
            f"Both trained by the commit and on the machine the manifest names, as populations in one process each; "
            f"greedy captures per episode of the in-training evaluation (seed means), and the wall time {on} takes to "
            f"reach {off}'s final captures over {off}'s whole run (median over the seeds that reach it), wall times "
            "as the runs record them (their provenance has the threads and the footing).",
            "",
            f"| setting | env-steps a seed ({off}, {on}) | {off} final | {off} at {on}'s env-steps | {on} final | "
            f"{on}'s time to {off}'s final / {off}'s time | seeds that never reach it |",
            "| --- | --- | --- | --- | --- | --- | --- |",
        ]
        for r in rows:
            frac = "-" if r["time_fraction"] is None else f"{r['time_fraction']:.2f}"
            lines.append(
                f"| {r['setting']} | {r['frames'][0]:,}, {r['frames'][1]:,} | {r['off_final']:.1f} | "
                f"{r['off_at_on_frames']:.1f} | {r['on_final']:.1f} | {frac} | {r['never']} of {r['seeds'][1]} |"
            )
        lines.append("")
    lines += channel_section(study)
    (study / "results.md").write_text("\n".join(lines))
    return out
