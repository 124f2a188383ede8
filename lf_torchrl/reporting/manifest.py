"""What a report needs to know about a study that its runs cannot say: `<study>/manifest.yaml`.

A study's facts (the order and wording of its columns, its intro, every interim look at its data) live in its
manifest, not in the package; what the package itself defines (what a reading changes: whether captures are
events, which reading another one extends) is read from its reading configs. A sweep without a manifest gets a
plain report: columns in the order found, no descriptions, no interim looks recorded.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import yaml

from lf_torchrl.env.config import CONF_DIR

KEYS = (
    "name",
    "question",
    "columns",
    "describe",
    "intro",
    "interim_looks",
    "also",
)  # what a report reads of a manifest


@dataclass
class Look:
    """An interim look: these cells' results were read before all their seeds were in."""

    cells: list[str]  # "<column> x <setting>"
    what: str
    by_p: bool = False  # the look decided, from a p value, to train more seeds (optional stopping)


@dataclass
class Manifest:
    name: str = ""
    question: str = ""
    columns: list[str] = field(default_factory=list)  # the report's column order; columns not named follow
    describe: dict[str, str] = field(default_factory=dict)  # column -> what it is, for the report's intro
    intro: str = ""  # the study's own words at the head of its report
    interim_looks: list[Look] = field(default_factory=list)
    also: list[str] = field(default_factory=list)  # other studies whose runs join these columns, their looks too

    def topped_up(self, by_p: bool) -> list[str]:
        """The cells trained in two parts with a look between, whose top-up was (`by_p`) or was not decided by p."""
        return [cell for look in self.interim_looks if look.by_p == by_p for cell in look.cells if " x " in cell]


def load(study: Path) -> Manifest:
    """`study`'s manifest.yaml, or a plain one where it has none; a bad key is refused naming the file."""
    path = study / "manifest.yaml"
    if not path.is_file():
        return Manifest()
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as err:
        raise ValueError(f"{path}: not readable YAML ({' '.join(str(err).split())})") from None
    report = {k: data[k] for k in KEYS if k in data}
    also = report.get("also", [])
    if not isinstance(also, list) or not all(isinstance(a, str) for a in also):
        raise ValueError(f"{path}: also: a list of study dirs, not {also!r}")
    report["also"] = list(dict.fromkeys(also))  # a study named twice joins once
    try:
        looks = [Look(**look) for look in report.pop("interim_looks", None) or []]
        return Manifest(**report, interim_looks=looks)
    except TypeError as err:
        raise ValueError(f"{path}: {err} (interim_looks take cells, what, by_p)") from None


def reading_keys(reading: str) -> dict:
    """The keys a reading sets (lf_torchrl/conf/reading/<name>.yaml), flattened: {"env.capture.respawn": True}."""
    path = CONF_DIR / "reading" / f"{reading}.yaml"
    if not path.is_file():
        return {}
    flat: dict = {}

    def walk(node: dict, prefix: str) -> None:
        for k, v in node.items():
            if isinstance(v, dict):
                walk(v, f"{prefix}{k}.")
            elif f"{prefix}{k}" != "reading.name":
                flat[f"{prefix}{k}"] = v

    walk(yaml.safe_load(path.read_text()) or {}, "")
    return flat


def counts_events(column: str) -> bool:
    """Whether a column's captures are events (a capture moves the prey: `env.capture.respawn`), not touching steps."""
    return bool(reading_keys(column).get("env.capture.respawn", False))


def base_of(column: str, columns: list[str]) -> str:
    """The column a column's captures are compared with: among `columns`, a reading whose keys it extends, counting
    captures as it does (events meet events: respawn for respawn_narrow), the one it extends by the fewest keys;
    else the paper column."""
    mine = reading_keys(column).items()
    below = [c for c in columns if c not in (column, "paper") and reading_keys(c) and reading_keys(c).items() < mine]
    alike = [c for c in below if counts_events(c) == counts_events(column)]
    return max(alike, key=lambda c: len(reading_keys(c))) if alike else "paper"
