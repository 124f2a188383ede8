"""`lf-report cards=<folder>`: the channel cards under a folder (`lf-analyze card=...`), one row a setting and
algorithm: each entry's mean over seeds with a 95% bootstrap interval over seeds, and in how many seeds an
information entry is above its permutation null (p < 0.05). Written to `<folder>/channel_cards.md`."""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from lf_torchrl.reporting.inference import stratified_bootstrap

INFORMATION = ("speaker_consistency", "signalling_bearing", "signalling_sight", "coordination")
POLICY_LEVEL = ("listening", "influence")


def load_cards(folder: Path) -> dict[tuple[str, str], list[dict]]:
    """Every channel card under `folder`, by (setting, algorithm), in path order."""
    found: dict[tuple[str, str], list[dict]] = defaultdict(list)
    for path in sorted(folder.rglob("*channel_card.json")):
        try:
            card = json.loads(path.read_text())
            found[(card["reward"], card["algo"])].append(card)
        except (json.JSONDecodeError, KeyError) as err:
            raise ValueError(f"{path}: not a channel card ({type(err).__name__}: {err})") from None
    return dict(found)


def cards_md(folder: Path) -> str:
    cards = load_cards(folder)
    if not cards:
        raise FileNotFoundError(f"cards={folder}: no channel_card.json under it (lf-analyze run=<...> card=only)")
    entries = [*INFORMATION, *POLICY_LEVEL]
    lines = [
        f"# Channel cards: `{folder}`",
        "",
        "Mean over seeds [95% bootstrap interval over seeds]; information in bits (Miller-Madow), with the seeds "
        "whose estimate is above its permutation null (p < 0.05) counted; listening and influence in force units.",
        "",
        "| setting | algo | seeds | " + " | ".join(entries) + " |",
        "| --- | --- | --- |" + " --- |" * len(entries),
    ]
    for (reward, algo), group in sorted(cards.items()):
        cells = []
        for key in entries:
            values = [c[key]["bits"] if key in INFORMATION else c[key] for c in group]
            mean, low, high = stratified_bootstrap([values], lambda s: s[0].mean(axis=-1))
            above = f"; {sum(c[key]['p'] < 0.05 for c in group)}/{len(group)} above null" if key in INFORMATION else ""
            cells.append(f"{mean:.3f} [{low:.3f}, {high:.3f}]{above}")
        lines.append(f"| {reward} | {algo} | {len(group)} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def load_crossplay(folder: Path) -> dict[tuple[str, str], dict]:
    """Every cross-play result under `folder` (`lf-analyze crossplay=`: crossplay_<setting>_<algo>.json), by
    (setting, algorithm)."""
    found = {}
    for path in sorted(folder.rglob("crossplay_*.json")):
        reward, algo = path.stem.removeprefix("crossplay_").split("_", 1)
        found[(reward, algo)] = json.loads(path.read_text())
    return found


def write_cards(folder: Path) -> Path:
    path = folder / "channel_cards.md"
    path.write_text(cards_md(folder))
    return path


def channel_section(folder: Path) -> list[str]:
    """The channel per column (algorithm) and setting, from the cards, cross-play matrices and lexicons under
    `folder` (`lf-analyze card=`, `crossplay=`, `lexicon=`): the study report's section; empty without cards."""
    cards = load_cards(folder)
    if not cards:
        return []
    crossplay = load_crossplay(folder)
    agreement = {}
    for path in sorted(folder.rglob("lexicon_*.json")):
        got = json.loads(path.read_text())
        for reward, setting in got["settings"].items():
            agreement[(reward, got["algo"])] = setting["agreement"]
    lines = [
        "## The channel, per column",
        "",
        "Each seed's channel card (`lf-analyze card=`; mean over seeds [95% bootstrap interval], and the seeds "
        "above the permutation null for information), the cross-play of a column's teams (greedy captures per "
        "episode: self-play, leader and followers of different seeds, and the same relabelled), and how far the "
        "seeds agree on what each command means (the mean over commands sent by two seeds or more of the resultant "
        "length of their meanings: 1 when all mean the same direction), as labelled and relabelled onto one seed's, "
        "each beside the same for directions drawn at random (its mean and 95th percentile).",
        "",
        "| column | setting | seeds | signalling (bits) | coordination (bits) | listening | influence | "
        "influence (bits) | cross-play: self / cross / relabelled | agreement: labelled / relabelled |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]

    def cell(values: list[float], above: int | None = None) -> str:
        mean, low, high = stratified_bootstrap([values], lambda s: s[0].mean(axis=-1))
        return f"{mean:.3f} [{low:.3f}, {high:.3f}]" + ("" if above is None else f"; {above}/{len(values)}")

    for (reward, algo), group in sorted(cards.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        row = [algo, reward, str(len(group))]
        for key in ("signalling_bearing", "coordination"):
            row.append(cell([c[key]["bits"] for c in group], sum(c[key]["p"] < 0.05 for c in group)))
        row += [cell([c["listening"] for c in group]), cell([c["influence"] for c in group])]
        kl = [c["influence_kl"] for c in group if "influence_kl" in c]
        row.append(cell(kl) if len(kl) == len(group) else "-")
        x = crossplay.get((reward, algo))
        row.append(
            "-"
            if x is None
            else f"{x['self_play_mean']:.1f} / {x['cross_play_mean']:.1f} / {x['relabelled_cross_play_mean']:.1f}"
        )
        a = agreement.get((reward, algo))
        if a is None:
            row.append("-")
        else:
            means = [
                float(np.mean([v for v in a[k] if v is not None] or [np.nan]))
                for k in ("meaning", "meaning_relabelled")
            ]
            null = a.get("null") or {}
            said = [
                f"{m:.2f}" + (f" (null {null[k]['mean']:.2f}, 95% {null[k]['p95']:.2f})" if k in null else "")
                for m, k in zip(means, ("meaning", "meaning_relabelled"), strict=True)
            ]
            row.append(" / ".join(said))
        lines.append("| " + " | ".join(row) + " |")
    return [*lines, ""]
