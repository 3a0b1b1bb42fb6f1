"""Footfall diagrams and (multiple) Hildebrand graphs.

Uses matplotlib's object API with the Agg canvas (no pyplot, no global backend state), so it
is safe in worker processes.  Values come in as fractions of a stride and are drawn in percent,
as in the seed's figures.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

from matplotlib.figure import Figure

from spacegaits_ocp.analysis.hildebrand import (
    DEFAULT_BOUNDARIES,
    SYMMETRICAL_CLASSES,
    GaitBoundaries,
    HildebrandPoint,
    HildebrandResult,
)
from spacegaits_ocp.plots.style import save_figure

#: Vertical order of the feet in a footfall diagram (top to bottom), Hildebrand's usual one.
_FOOT_ORDER = ("LF", "RF", "LH", "RH", "fore", "hind", "left", "right")


def _save(fig: Figure, path) -> str:
    return str(save_figure(fig, path))


def plot_footfall(
    result_or_intervals: HildebrandResult | Mapping[str, Sequence[tuple[float, float]]],
    path,
    *,
    t_range: tuple[float, float] | None = None,
    steady_from: float | None = None,
    title: str | None = None,
) -> str:
    """Footfall (gait) diagram: one row per foot, a bar for every stance interval.

    Parameters
    ----------
    result_or_intervals : HildebrandResult or dict of str to list of (float, float)
        A classification result, or stance intervals (start, end) in s per foot.
    path : str or path-like
        PNG file to write.
    t_range : (float, float), optional
        Time axis limits, s (default: the record, or the intervals' span).
    steady_from : float, optional
        Start of the steady state, s; the transient before it is shaded.  Taken from the
        result when one is given.
    title : str, optional

    Returns
    -------
    str
        The path written.
    """
    if isinstance(result_or_intervals, HildebrandResult):
        res = result_or_intervals
        intervals = res.stance_intervals
        if t_range is None:
            t_range = (res.t_start, res.t_end)
        if steady_from is None:
            steady_from = res.steady_from
        if title is None:
            title = res.label
        subtitle = _subtitle(res)
    else:
        intervals = {k: list(v) for k, v in result_or_intervals.items()}
        subtitle = ""
    feet = sorted(intervals, key=lambda f: _FOOT_ORDER.index(f) if f in _FOOT_ORDER else 99)
    if t_range is None:
        ends = [x for v in intervals.values() for iv in v for x in iv]
        t_range = (min(ends), max(ends)) if ends else (0.0, 1.0)

    fig = Figure(figsize=(8.0, 1.2 + 0.55 * max(len(feet), 1)))
    ax = fig.add_subplot(1, 1, 1)
    for row, foot in enumerate(feet):
        bars = [(a, b - a) for a, b in intervals[foot]]
        ax.broken_barh(bars, (row - 0.35, 0.7), facecolors="0.15", zorder=2)
    if steady_from is not None and steady_from > t_range[0]:
        ax.axvspan(t_range[0], steady_from, color="tab:orange", alpha=0.15, lw=0,
                   label="transient", zorder=0)
        ax.axvline(steady_from, color="tab:orange", lw=1.0)
        ax.legend(loc="upper right", fontsize=8)
    ax.set_yticks(range(len(feet)))
    ax.set_yticklabels(feet)
    ax.set_ylim(len(feet) - 0.5, -0.5)
    ax.set_xlim(*t_range)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("foot (bar = stance)")
    heading = title or "footfall diagram"
    ax.set_title(f"{heading}\n{subtitle}" if subtitle else heading, fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def _subtitle(res: HildebrandResult) -> str:
    parts = []
    if res.mean_duty_factor is not None:
        parts.append(f"mean duty factor {100 * res.mean_duty_factor:.1f} %")
    if res.phase_relationship is not None:
        parts.append(f"phase relationship {100 * res.phase_relationship:.1f} %")
    return ", ".join(parts)


def _as_point(p) -> HildebrandPoint | None:
    if p is None:
        return None
    if isinstance(p, HildebrandPoint):
        return p
    if isinstance(p, HildebrandResult):
        return p.point()
    if isinstance(p, Mapping):
        return HildebrandPoint(float(p["duty_factor"]), float(p["phase_relationship"]),
                               str(p.get("label", "")), str(p.get("group", "")))
    seq = list(p)
    return HildebrandPoint(float(seq[0]), float(seq[1]), *(str(s) for s in seq[2:4]))


def plot_hildebrand_graph(
    points: Iterable,
    path,
    *,
    title: str | None = None,
    boundaries: GaitBoundaries = DEFAULT_BOUNDARIES,
    show_symmetrical: bool = False,
) -> str:
    """(Multiple) Hildebrand graph: mean duty factor (x) vs phase relationship (y), one dot per run.

    Parameters
    ----------
    points : iterable
        Each a :class:`HildebrandPoint`, a :class:`HildebrandResult`, a mapping with keys
        ``duty_factor``, ``phase_relationship`` (fractions) and optional ``label``, ``group``,
        or a tuple ``(duty_factor, phase_relationship[, label[, group]])``.  Undetermined runs
        (None) are skipped.  Dots of one ``group`` share a colour and a legend entry.
    path : str or path-like
        PNG file to write.
    title : str, optional
    boundaries : GaitBoundaries
        The pronk/bound border line (``pronk_border``) and the walk/run line
        (``walk_run_duty_factor``) are drawn from it.
    show_symmetrical : bool
        Also draw faint lines at Hildebrand's symmetrical classes (25, 50, 75 %) and show the
        whole 0-100 % range (for four-foot gaits); otherwise the y range fits the dots.

    Returns
    -------
    str
        The path written.
    """
    pts = [q for q in (_as_point(p) for p in points) if q is not None]
    fig = Figure(figsize=(6.4, 5.0))
    ax = fig.add_subplot(1, 1, 1)

    groups: dict[str, list[HildebrandPoint]] = {}
    for q in pts:
        groups.setdefault(q.group, []).append(q)
    for group, members in groups.items():
        ax.plot([100 * q.duty_factor for q in members],
                [100 * q.phase_relationship for q in members],
                "o", ms=6, label=group or None)
        for q in members:
            if q.label:
                ax.annotate(q.label, (100 * q.duty_factor, 100 * q.phase_relationship),
                            textcoords="offset points", xytext=(4, 4), fontsize=7)

    border = 100 * boundaries.pronk_border
    ax.axhline(border, color="tab:red", lw=1.0, ls="--",
               label=f"pronk / bound border ({border:g} %)")
    ax.axvline(100 * boundaries.walk_run_duty_factor, color="0.5", lw=0.8, ls=":",
               label="walk / run (duty factor)")
    if show_symmetrical:
        for value, name in SYMMETRICAL_CLASSES:
            if value == 0.0:
                continue
            ax.axhline(100 * value, color="0.75", lw=0.6)
            ax.text(1, 100 * value + 1, name, fontsize=7, color="0.4")

    ys = [100 * q.phase_relationship for q in pts]
    ax.set_xlim(0, 100)
    top = 100.0
    if not show_symmetrical:
        top = min(100.0, max(2.0 * border, 1.15 * max(ys, default=0.0) + 2.0))
    ax.set_ylim(0, top)
    ax.text(99, border, "bound \u2191\npronk \u2193", ha="right", va="center", fontsize=7,
            color="tab:red")
    ax.set_xlabel("mean duty factor [% of stride]")
    ax.set_ylabel("phase relationship [% of stride]")
    ax.set_title(title or f"Hildebrand graph ({len(pts)} run{'s' if len(pts) != 1 else ''})",
                 fontsize=10)
    ax.grid(True, lw=0.3)
    ax.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    return _save(fig, path)
