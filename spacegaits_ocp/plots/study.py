"""Plots of the seed's biped study (:mod:`spacegaits_ocp.experiments.studies`): Fig. 2 (cost at fixed k,
normalised by k = 0, joint optima as triangles; by free collocation or by HZD), the J3 weight
gamma, the fixed pose."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from spacegaits_ocp.plots.style import new_figure, save_figure

COLOURS = {"J1": "tab:blue", "J2": "tab:orange", "J3": "tab:green"}


def plot_fig2(curves, path: Path, title: str | None = None) -> Path:
    """J / J(k = 0) against the fixed k [N/m] for each cost (log y); failed cases hollow;
    the jointly optimised k and its cost as a triangle (the seed's Fig. 2).  ``title``
    replaces the default one (e.g. naming the transcription)."""
    fig, axes = new_figure(1, 1, width=6.5, height=4.0)
    ax = axes[0, 0]
    for c in curves:
        col = COLOURS.get(c.cost, "k")
        ok = c.success & np.isfinite(c.J)
        ax.plot(c.k[ok], c.normalised[ok], "o-", color=col, ms=4, lw=1.2, label=f"{c.cost} at fixed k")
        bad = ~c.success & np.isfinite(c.J)
        if bad.any():
            ax.plot(c.k[bad], c.normalised[bad], "o", mfc="none", color=col, ms=6)
        if c.joint_k is not None:
            ax.plot([c.joint_k], [c.joint_normalised], "^", color=col, mec="k", ms=9,
                    label=f"{c.cost} joint optimum (k = {c.joint_k:.0f} N/m)")
    ax.set_yscale("log")
    ax.set_xlabel("fixed leg stiffness k [N/m]")
    ax.set_ylabel("J / J(k = 0)")
    ax.set_title(title or "Optimal cost at fixed stiffness (seed 000, Fig. 2); hollow: failed case", fontsize=9)
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=7)
    return save_figure(fig, path)


def plot_gamma(points, cold, optima, path: Path) -> Path:
    """J1, J2, the share gamma J1 / J3 and k_opt against gamma (log x); cold-start solves
    hollow; the J1- and J2-optimal gaits as horizontal references."""
    fig, axes = new_figure(2, 2, width=10.0, height=6.0, sharex=True)
    pts = sorted((p for p in points if p.success), key=lambda p: p.gamma)
    g = np.array([p.gamma for p in pts])
    panels = [("J1", axes[0, 0], lambda p: p.J1, True), ("J2", axes[0, 1], lambda p: p.J2, True),
              ("share gamma J1 / J3", axes[1, 0], lambda p: p.share_J1, False),
              ("k_opt [N/m]", axes[1, 1], lambda p: p.k, False)]
    for name, ax, f, log in panels:
        ax.plot(g, [f(p) for p in pts], "o-", color="tab:green", label="J3 optimum (continuation)")
        cg = sorted(cold, key=lambda p: p.gamma)
        if cg:
            ax.plot([p.gamma for p in cg], [f(p) for p in cg], "s", mfc="none", color="0.4",
                    label="cold starts only")
        ref = {"J1": "J1", "J2": "J2"}.get(name)
        for cost, ls in (("J1", "--"), ("J2", ":")):
            o = optima.get((cost, "free"))
            if o is None:
                continue
            val = o.J[ref] if ref else (o.k if name.startswith("k_opt") else None)
            if val is not None:
                ax.axhline(val, ls=ls, color="0.3", lw=0.9, label=f"{cost}-optimal gait")
        if log:
            ax.set_yscale("log")
        if name.startswith("share"):
            ax.axhline(0.5, color="0.7", lw=0.8)
        ax.axvline(0.0032, color="tab:red", lw=0.8, alpha=0.6)
        ax.set_xscale("log")
        ax.set_ylabel(name)
        ax.grid(True, which="both", lw=0.3)
    axes[0, 0].legend(fontsize=7)
    for ax in axes[1]:
        ax.set_xlabel("gamma (red: the seed's 0.0032)")
    return save_figure(fig, path)


def plot_pose(rows, path: Path) -> Path:
    """Cost with the fixed double-support pose over the unconstrained k-free cost, beside the seed's."""
    fig, axes = new_figure(1, 1, width=5.0, height=3.5)
    ax = axes[0, 0]
    x = np.arange(len(rows))
    ax.bar(x - 0.18, [1 + r.increase for r in rows], 0.36, color="tab:blue", label="this project")
    ax.bar(x + 0.18, [1 + (r.seed_increase or 0.0) for r in rows], 0.36, color="0.6", label="seed 000")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.axhspan(1.5, 1.8, color="tab:red", alpha=0.1, label="seed: +50 to +80 %")
    ax.set_xticks(x, [r.cost for r in rows])
    ax.set_ylabel("J(fixed pose) / J(k free)")
    ax.set_title("Fixed double-support pose, k free", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(True, axis="y", lw=0.3)
    return save_figure(fig, path)


#: Colours of the contact sequences in the gait map.
SEQUENCE_COLOURS = {"bound": "tab:blue", "bound_double": "tab:green", "pronk": "tab:orange"}


def plot_gait_map(cells: dict, bodies: list, sequences: tuple, path: Path) -> Path:
    """The gait-selection map: bodies (rows) against speed (columns, every speed of any body),
    each cell coloured by its winning sequence and annotated with its J2.

    ``cells``: ``{(body, speed): (winner or None, J2 or None, failed sequences, any solved)}``;
    a cell without a winner is white: "none converged" (or "not solved"); a speed that is not
    in a body's grid is left grey."""
    speeds = sorted({v for _, v in cells})
    fig, axes = new_figure(1, 1, width=max(6.0, 1.05 * len(speeds) + 2.0), height=0.62 * len(bodies) + 1.6)
    ax = axes[0, 0]
    for i, body in enumerate(bodies):
        for j, v in enumerate(speeds):
            y = len(bodies) - 1 - i
            if (body, v) not in cells:
                ax.add_patch(_rect(j, y, "0.88", hatch="//"))
                continue
            winner, J2, failed, solved = cells[(body, v)]
            if winner is None:
                ax.add_patch(_rect(j, y, "white"))
                ax.text(j + 0.5, y + 0.5, "none\nconverged" if solved else "not\nsolved", ha="center",
                        va="center", fontsize=7, color="tab:red" if solved else "0.4")
                continue
            ax.add_patch(_rect(j, y, SEQUENCE_COLOURS.get(winner, "0.6")))
            note = f"\n({failed} failed)" if failed else ""
            ax.text(j + 0.5, y + 0.5, f"{J2:.3g}{note}", ha="center", va="center", fontsize=7.5,
                    color="white" if winner != "pronk" else "black")
    ax.set_xlim(0, len(speeds))
    ax.set_ylim(0, len(bodies))
    ax.set_xticks(np.arange(len(speeds)) + 0.5, [f"{v:g}" for v in speeds])
    ax.set_yticks(np.arange(len(bodies)) + 0.5, list(reversed(bodies)))
    ax.set_xlabel("speed [m/s] (hatched: not in that body's grid)")
    ax.set_title("Gait-selection map: the sequence of least J2 (mechanical cost of transport, in the cells)",
                 fontsize=9)
    from matplotlib.patches import Patch

    handles = [Patch(color=SEQUENCE_COLOURS.get(s, "0.6"), label=s) for s in sequences]
    handles.append(Patch(facecolor="white", edgecolor="0.3", label="none converged / not solved"))
    ax.legend(handles=handles, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.1),
              ncol=len(handles), frameon=False)
    ax.tick_params(length=0)
    for spine in ax.spines.values():
        spine.set_visible(False)
    return save_figure(fig, path)


def _rect(x: float, y: float, colour, hatch: str | None = None):
    from matplotlib.patches import Rectangle

    return Rectangle((x, y), 1.0, 1.0, facecolor=colour, edgecolor="white", lw=1.5, hatch=hatch)
