"""What the studies share: the costs, reading the project's CSV tables and the Table II optima
of a results directory, and number formatting for the markdown tables.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

from spacegaits_ocp.errors import InputError
from spacegaits_ocp.experiments.compare import SEED_TABLE_II
from spacegaits_ocp.records.common import read_summary

COSTS = ("J1", "J2", "J3")
#: Seed 000 Table II (k = k_opt).
SEED_KOPT = {c: SEED_TABLE_II[(c, "free")] for c in COSTS}


# --------------------------------------------------------------------------- reading
def _value(text: str):
    if text in ("True", "False"):
        return text == "True"
    if text == "":
        return None
    try:
        return float(text)
    except ValueError:
        return text


def read_rows(path: Path) -> list[dict]:
    """Rows of a CSV written by the project (sweep.csv, comparison.csv): numbers as floats,
    ``True``/``False`` as bools, empty cells as None."""
    path = Path(path)
    if not path.is_file():
        raise InputError(str(path), "file", str(path), "an existing CSV (run the study / compare first)")
    with open(path, newline="") as fh:
        return [{k: _value(v) for k, v in row.items()} for row in csv.DictReader(fh)]


@dataclass(frozen=True)
class Optimum:
    """One optimum of ``comparison.csv``: cost, stiffness case, J1/J2/J3 [-], k [N/m], and the
    intervals of its final mesh (None when not recorded)."""

    cost: str
    stiffness: str
    success: bool
    J: dict
    k: float
    intervals: int | None = None


def comparison_optima(rows: list[dict]) -> dict[tuple[str, str], Optimum]:
    """``{(cost, "zero" | "free"): Optimum}`` from the rows of ``comparison.csv``."""
    out = {}
    for r in rows:
        n = r.get("intervals")
        out[(r["cost"], r["stiffness"])] = Optimum(r["cost"], r["stiffness"], bool(r["success"]),
                                                   {c: r[c] for c in COSTS}, float(r["k"]),
                                                   int(n) if isinstance(n, (int, float)) else None)
    return out


#: comparison.csv's stiffness cases and the case directories ``spacegaits compare`` writes.
CASE_DIRS = {"zero": "k0", "free": "kfree"}


def intervals_of(summary: dict) -> int | None:
    """The final mesh's intervals of a solve's summary.json (None when not recorded)."""
    n = summary.get("transcription", {}).get("intervals")
    return int(n) if n is not None else None


def summary_optimum(cost: str, case: str, s: dict) -> Optimum:
    """The :class:`Optimum` of a solve's summary.json ``s``."""
    return Optimum(cost, case, bool(s["success"]), dict(s["costs"]), float(s["design"]["k"]), intervals_of(s))


def known_optima(results: Path) -> dict[tuple[str, str], Optimum]:
    """The Table II optima of ``results``: comparison.csv's rows, completed from the case
    directories ``<cost>_k0`` / ``<cost>_kfree`` (summary.json) that compare writes first."""
    results = Path(results)
    out = {}
    if (results / "comparison.csv").is_file():
        out = comparison_optima(read_rows(results / "comparison.csv"))
    for cost in COSTS:
        for case, suffix in CASE_DIRS.items():
            path = results / f"{cost}_{suffix}" / "summary.json"
            if (cost, case) not in out and path.is_file():
                out[(cost, case)] = summary_optimum(cost, case, read_summary(path.parent))
    return out


# --------------------------------------------------------------------------- markdown and progress
def fmt(v, digits: int = 4) -> str:
    """``v`` to ``digits`` significant digits; ``-`` for None and non-finite numbers."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.{digits}g}"


def say(progress, msg: str) -> None:
    """``msg`` to ``progress`` (a callable, or None for silence)."""
    if progress:
        progress(msg)
