"""Plots of a parameter study: costs against the swept value, and the multiple
Hildebrand graph of the cases."""

from __future__ import annotations

from pathlib import Path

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


def plot_study_hildebrand(rows: list[dict], keys: list[str], path: Path) -> str:
    """Multiple Hildebrand graph: one dot per case with a duty factor and a phase relationship."""
    points = [{"duty_factor": r["mean_duty_factor"], "phase_relationship": r["phase_relationship"],
               "label": ", ".join(f"{k.rpartition('.')[2]}={r[k]:g}" if isinstance(r[k], float)
                                  else f"{k.rpartition('.')[2]}={r[k]}" for k in keys),
               "group": str(r.get("gait_class") or "")}
              for r in rows if isinstance(r.get("mean_duty_factor"), (int, float))
              and isinstance(r.get("phase_relationship"), (int, float))]
    return plot_hildebrand_graph(points, path, title=f"Hildebrand graph of the study ({len(points)} cases)")
