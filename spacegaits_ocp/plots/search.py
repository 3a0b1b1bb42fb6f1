"""The design search's profile: cost against the stiffness held fixed, the joint optimum marked."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from spacegaits_ocp.plots.style import new_figure, save_figure


def plot_profile(search: dict, reported: dict, cost: str, path: Path) -> Path:
    """``profile.png``: the profile's objective at each k (filled: IPOPT success, hollow: failed),
    the joint solves' optima on the profile mesh and the reported optimum (on its own final mesh).

    Parameters
    ----------
    search : dict
        summary.json's ``search`` (``profile``, ``joint``, ``profile_mesh``, ``final_mesh``).
    reported : dict
        ``k`` [N/m] and ``objective`` of the reported optimum.
    cost : str
        The cost's name (axis label).
    path : pathlib.Path
    """
    fig, axes = new_figure(1, 1)
    ax = axes[0][0]
    pts = search["profile"]
    k = np.array([p["k"] for p in pts], float)
    J = np.array([p["objective"] for p in pts], float)
    ok = np.array([p["success"] for p in pts], bool)
    positive = k > 0
    log_x = search["grid"]["spacing"] == "log" and positive.sum() >= 2
    x = np.where(positive, k, k[positive].min() / 2 if positive.any() else 1.0) if log_x else k
    ax.plot(x, J, "-", color="0.6", lw=1.0)
    ax.plot(x[ok], J[ok], "o", color="C0", label=f"profile (k held), mesh {search['profile_mesh']}")
    ax.plot(x[~ok], J[~ok], "o", mfc="none", color="C0")
    joint = [j for j in search["joint"] if j["success"]]
    if joint:
        ax.plot([j["k"] for j in joint], [j["objective"] for j in joint], "s", mfc="none", color="C1",
                label="joint solves (k free), profile mesh")
    ax.plot([reported["k"]], [reported["objective"]], "*", ms=14, color="C3",
            label=f"reported optimum, mesh {search.get('final_mesh')}")
    if log_x:
        ax.set_xscale("log")
        if not positive.all():
            ax.annotate("k = 0", (x[~positive][0], J[~positive][0]), textcoords="offset points", xytext=(4, 4))
    if np.all(J[ok] > 0) and J[ok].size and J[ok].max() / J[ok].min() > 30:
        ax.set_yscale("log")
    ax.set_xlabel("leg stiffness k [N/m]")
    ax.set_ylabel(cost)
    holds = search["certificate"]["holds"]
    ax.set_title(f"design search: certificate {'holds' if holds else 'does not hold'}", fontsize=10)
    ax.legend(fontsize=8)
    return save_figure(fig, Path(path))
