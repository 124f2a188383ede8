"""`lf-report cards=<folder>`: the channel cards under a folder (`lf-analyze card=...`), one row a setting and
algorithm: each entry's mean over seeds with a 95% bootstrap interval over seeds, and in how many seeds an
information entry is above its permutation null (p < 0.05). Written to `<folder>/channel_cards.md`."""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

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
            mean, low, high = stratified_bootstrap([values], lambda s: float(s[0].mean()))
            above = f"; {sum(c[key]['p'] < 0.05 for c in group)}/{len(group)} above null" if key in INFORMATION else ""
            cells.append(f"{mean:.3f} [{low:.3f}, {high:.3f}]{above}")
        lines.append(f"| {reward} | {algo} | {len(group)} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_cards(folder: Path) -> Path:
    path = folder / "channel_cards.md"
    path.write_text(cards_md(folder))
    return path
