"""Plots of a parameter study: costs against the swept value, and the multiple
Hildebrand graph of the cases."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.cm import ScalarMappable
from matplotlib.colors import LogNorm, Normalize

from spacegaits_ocp.analysis.hildebrand import DEFAULT_BOUNDARIES
from spacegaits_ocp.plots.hildebrand import plot_hildebrand_graph
from spacegaits_ocp.plots.style import new_figure, save_figure


def plot_costs(rows: list[dict], key: str, costs: list[str], path: Path) -> Path:
    """Each cost (log scale) against the numeric study key ``key``; failed cases hollow.

    Parameters
    ----------
    rows : list of dict
        Rows of sweep.csv (``key``, the costs, ``success``).
    key : str
        The swept problem key (x axis).
    costs : list of str
        Columns to plot, one panel each.
    path : pathlib.Path
    """
    fig, axes = new_figure(len(costs), 1, sharex=True)
    for ax, cost in zip(axes[:, 0], costs):
        pts = [(r[key], r[cost], bool(r.get("success"))) for r in rows
               if isinstance(r.get(cost), (int, float)) and isinstance(r.get(key), (int, float))]
        pts.sort()
        if pts:
            ax.plot([p[0] for p in pts], [p[1] for p in pts], "-", color="0.6", lw=0.8)
            ok = [p for p in pts if p[2]]
            bad = [p for p in pts if not p[2]]
            ax.plot([p[0] for p in ok], [p[1] for p in ok], "o", color="tab:blue", ms=4, label="converged")
            if bad:
                ax.plot([p[0] for p in bad], [p[1] for p in bad], "o", mfc="none", color="tab:red", ms=5,
                        label="failed")
            if all(p[1] > 0 for p in pts):
                ax.set_yscale("log")
        ax.set_ylabel(cost)
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=7)
    axes[-1, 0].set_xlabel(key)
    return save_figure(fig, path)


def plot_study_hildebrand(rows: list[dict], keys: list[str], path: Path, panels: list[dict] | None = None,
                          title: str | None = None) -> str:
    """Multiple Hildebrand graph: one dot per case with a duty factor and a phase relationship,
    labelled by ``keys``; with ``panels`` (:func:`plot_hildebrand_colour`) one graph per panel,
    its dots coloured by the swept value with a colour bar instead."""
    if panels is not None:
        return str(plot_hildebrand_colour(panels, path, title=title))
    points = [{"duty_factor": r["mean_duty_factor"], "phase_relationship": r["phase_relationship"],
               "label": ", ".join(f"{k.rpartition('.')[2]}={r[k]:g}" if isinstance(r[k], float)
                                  else f"{k.rpartition('.')[2]}={r[k]}" for k in keys),
               "group": str(r.get("gait_class") or "")}
              for r in rows if isinstance(r.get("mean_duty_factor"), (int, float))
              and isinstance(r.get("phase_relationship"), (int, float))]
    return plot_hildebrand_graph(points, path, title=f"Hildebrand graph of the study ({len(points)} cases)")


_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")


def _num(v) -> bool:
    return isinstance(v, (int, float)) and math.isfinite(v)


def _hildebrand_axes(ax, ys: list[float]) -> None:
    border = 100 * DEFAULT_BOUNDARIES.pronk_border
    ax.axhline(border, color="tab:red", lw=1.0, ls="--", label=f"pronk / bound ({border:g} %)")
    ax.set_ylim(0, min(100.0, max(2.0 * border, 1.15 * max(ys, default=0.0) + 2.0)))
    ax.set_xlabel("mean duty factor [% of stride]")
    ax.set_ylabel("phase relationship [% of stride]")
    ax.grid(True, lw=0.3)


def plot_hildebrand_colour(panels: list[dict], path: Path, title: str | None = None) -> Path:
    """Multiple Hildebrand graphs, one per panel, each dot coloured by its swept value (a colour
    bar per panel; one marker shape per ``group``).

    Parameters
    ----------
    panels : list of dict
        ``title``, ``colour_label``, ``log`` (log colour scale), ``group_label`` and ``points``:
        dicts with ``duty_factor``, ``phase_relationship`` (fractions), ``value`` (the colour),
        ``group``, ``success`` and optionally ``sim_duty_factor``, ``sim_phase_relationship``
        (the simulated run: a hollow marker joined to the optimised dot).  Failed cases: grey x.
    path : pathlib.Path
    title : str, optional
    """
    n = len(panels)
    ncols = 1 if n == 1 else 2
    nrows = math.ceil(n / ncols)
    fig, axes = new_figure(nrows, ncols, width=5.6 * ncols, height=4.2 * nrows)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    for ax, panel in zip(axes.flat, panels):
        pts = [p for p in panel["points"] if _num(p.get("duty_factor")) and _num(p.get("phase_relationship"))]
        vals = [p["value"] for p in panel["points"] if _num(p.get("value"))]
        lo, hi = (min(vals), max(vals)) if vals else (0.0, 1.0)
        if hi <= lo:
            hi = lo + 1.0
        norm = LogNorm(lo, hi) if panel.get("log") and lo > 0 else Normalize(lo, hi)
        cmap = colormaps["viridis"]
        groups = list(dict.fromkeys(str(p.get("group") or "") for p in panel["points"]))
        ys = []
        for gi, group in enumerate(groups):
            marker = _MARKERS[gi % len(_MARKERS)]
            ok = [p for p in pts if str(p.get("group") or "") == group and p.get("success")]
            bad = [p for p in pts if str(p.get("group") or "") == group and not p.get("success")]
            if ok:
                ax.scatter([100 * p["duty_factor"] for p in ok], [100 * p["phase_relationship"] for p in ok],
                           c=[cmap(norm(p["value"])) for p in ok], marker=marker, s=36, edgecolors="k",
                           linewidths=0.4, label=(f"{group} (optimised)" if group else "optimised"), zorder=3)
            if bad:
                ax.scatter([100 * p["duty_factor"] for p in bad], [100 * p["phase_relationship"] for p in bad],
                           color="0.5", marker="x", s=30, label=f"{group} failed".strip(), zorder=2)
            sim = [p for p in ok if _num(p.get("sim_duty_factor")) and _num(p.get("sim_phase_relationship"))]
            for p in sim:
                ax.plot([100 * p["duty_factor"], 100 * p["sim_duty_factor"]],
                        [100 * p["phase_relationship"], 100 * p["sim_phase_relationship"]], "-", color="0.6",
                        lw=0.6, zorder=1)
            if sim:
                ax.scatter([100 * p["sim_duty_factor"] for p in sim], [100 * p["sim_phase_relationship"] for p in sim],
                           facecolors="none", edgecolors=[cmap(norm(p["value"])) for p in sim], marker=marker,
                           s=36, linewidths=1.0, label=(f"{group} (simulated)" if group else "simulated"), zorder=3)
            ys += [100 * p["phase_relationship"] for p in ok + bad] + [100 * p["sim_phase_relationship"] for p in sim]
        _hildebrand_axes(ax, ys)
        xs = [100 * p["duty_factor"] for p in pts] + [100 * p["sim_duty_factor"] for p in pts
                                                      if _num(p.get("sim_duty_factor"))]
        if xs:
            pad = max(2.0, 0.1 * (max(xs) - min(xs)))
            ax.set_xlim(max(0.0, min(xs) - pad), min(100.0, max(xs) + pad))
        bar = fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=ax)
        bar.set_label(panel.get("colour_label", ""))
        ax.set_title(f"{panel.get('title', '')} ({sum(bool(p.get('success')) for p in panel['points'])}"
                     f"/{len(panel['points'])} converged)", fontsize=9)
        ax.legend(fontsize=6, loc="best")
    if title:
        fig.suptitle(title, fontsize=10)
    return save_figure(fig, path)


def plot_relative_stiffness_contour(rows: list[dict], path: Path, edges=(2.5, 5, 10, 20, 40, 80, 160, 320)) -> Path:
    """The seed's contour view of r (Figs. 15-16): the Hildebrand graph with the contour areas of
    r = k l0 / (M g) as coloured vertical bands, their borders (dotted, labelled with r) where a
    least-squares fit of the mean duty factor on log r crosses ``edges``; the dots coloured by r.
    Right: the duty factor against r, one marker per body, with the fit."""
    ok = [r for r in rows if r.get("success") and _num(r.get("duty_factor")) and _num(r.get("r"))
          and _num(r.get("phase_relationship"))]
    fig, axes = new_figure(1, 2, width=11.5, height=4.6)
    ax, bx = axes[0, 0], axes[0, 1]
    if len(ok) >= 2:
        lr = np.log([r["r"] for r in ok])
        df = np.array([r["duty_factor"] for r in ok])
        slope, icpt = np.polyfit(lr, df, 1)
        rs = [e for e in edges if min(lr) - 0.7 <= math.log(e) <= max(lr) + 0.7]
        norm = LogNorm(min(r["r"] for r in ok), max(r["r"] for r in ok))
        cmap = colormaps["viridis"]
        bounds = [100 * (slope * math.log(e) + icpt) for e in rs]
        for (e0, e1), (b0, b1) in zip(itertools.pairwise(rs), itertools.pairwise(bounds)):
            ax.axvspan(min(b0, b1), max(b0, b1), color=cmap(norm(math.sqrt(e0 * e1))), alpha=0.25, lw=0)
        for e, b in zip(rs, bounds):
            ax.axvline(b, color="0.3", ls=":", lw=0.8)
            ax.text(b, 0.97, f"r={e:g}", transform=ax.get_xaxis_transform(), rotation=90, fontsize=7,
                    ha="right", va="top")
        ax.scatter([100 * r["duty_factor"] for r in ok], [100 * r["phase_relationship"] for r in ok],
                   c=[cmap(norm(r["r"])) for r in ok], s=30, edgecolors="k", linewidths=0.4, zorder=3)
        bar = fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=ax)
        bar.set_label("r = k l0 / (M g)")
        xs = [100 * r["duty_factor"] for r in ok]
        ax.set_xlim(min(xs) - 3, max(xs) + 3)
        for gi, body in enumerate(dict.fromkeys(str(r.get("environment.body")) for r in ok)):
            mine = [r for r in ok if str(r.get("environment.body")) == body]
            bx.plot([r["r"] for r in mine], [100 * r["duty_factor"] for r in mine], _MARKERS[gi % len(_MARKERS)],
                    label=body, ms=5)
        grid = np.linspace(min(lr), max(lr), 50)
        bx.plot(np.exp(grid), 100 * (slope * grid + icpt), "-", color="0.4", lw=0.8,
                label=f"fit: {100 * slope:+.1f} % per e-fold of r")
        bx.set_xscale("log")
        bx.legend(fontsize=7)
    _hildebrand_axes(ax, [100 * r["phase_relationship"] for r in ok])
    ax.set_title("contour areas of r on the Hildebrand graph", fontsize=9)
    bx.set_xlabel("r = k l0 / (M g)")
    bx.set_ylabel("mean duty factor [% of stride]")
    bx.grid(True, lw=0.3)
    bx.set_title("duty factor against r", fontsize=9)
    return save_figure(fig, path)
