"""Plots of a solved quadruped stride (from the ``trajectory.csv`` table).

``stride_snapshots.png`` stick figures of the body and both VLegs at evenly spaced
instants of the stride; ``com_and_body_angle.png`` CoM height and body pitch / roll;
``leg_forces.png`` axial leg forces, ground reaction forces and hip torques;
``footfall.png`` the footfall (contact) diagram of each leg over two strides with the
Hildebrand duty factors and phase relationship.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from spacegaits_ocp.plots.style import new_figure, save_figure

LEG_COLOURS = ("tab:blue", "tab:red")


def _phase_bands(ax, t, phase):
    """Shade the stance-free (flight) parts of the stride."""
    flight = np.array([p == "flight" for p in phase])
    if not flight.any():
        return
    edges = np.flatnonzero(np.diff(np.r_[0, flight.astype(int), 0]))
    for a, b in zip(edges[::2], edges[1::2]):
        ax.axvspan(t[a], t[min(b, len(t) - 1)], color="0.92", lw=0)


def plot_snapshots(table: dict, layout, path: Path, n: int = 8) -> Path:
    """Stick figures of the stride at ``n`` evenly spaced instants, drawn side by side."""
    h, v = layout.horizontal, layout.vertical
    t = table["t"]
    fig, axes = new_figure(1, 1, width=10.0, height=3.2)
    ax = axes[0, 0]
    times = np.linspace(t[0], t[-1], n, endpoint=False)
    span = np.ptp(table[h])
    # spread the frames along the ground so that consecutive figures do not overlap
    spacing = max(0.0, 2.6 * max(np.max(np.abs(table[f"hip_{layout.legs[1]}_{h}"] - table[h])), 0.05) - span / n)
    for i, ti in enumerate(times):
        k = int(np.argmin(np.abs(t - ti)))
        off = i * spacing
        ha = [table[f"hip_{leg}_{h}"][k] + off for leg in layout.legs]
        va = [table[f"hip_{leg}_{v}"][k] for leg in layout.legs]
        ax.plot(ha, va, "k-", lw=4, solid_capstyle="round")
        ax.plot(table[h][k] + off, table[v][k], "ko", ms=4)
        for leg, col in zip(layout.legs, LEG_COLOURS):
            fx, fy = table[f"foot_{leg}_{h}"][k] + off, table[f"foot_{leg}_{v}"][k]
            hx, hy = table[f"hip_{leg}_{h}"][k] + off, table[f"hip_{leg}_{v}"][k]
            on = table[f"contact_{leg}"][k] > 0.5
            ax.plot([hx, fx], [hy, fy], "-", color=col, lw=2.0 if on else 1.2, alpha=1.0 if on else 0.6)
            if on:
                ax.plot(fx, fy, "^", color=col, ms=5)
        ax.text(table[h][k] + off, max(va) + 0.03, f"{ti:.3f} s", ha="center", fontsize=7)
    top = max(np.max(table[f"hip_{leg}_{v}"]) for leg in layout.legs)
    ax.set_ylim(min(-0.02, float(np.min([table[f"foot_{leg}_{v}"] for leg in layout.legs]))), top + 0.08)
    ax.axhline(0.0, color="0.4", lw=1)
    ax.set_aspect("equal")
    ax.set_xlabel(f"{h} [m] (frames shifted for legibility)")
    ax.set_ylabel(f"{v} [m]")
    ax.set_title("stride snapshots (" + " / ".join(f"{leg}: {c[4:]}" for leg, c in zip(layout.legs, LEG_COLOURS))
                 + "; thick: stance)", pad=12)
    return save_figure(fig, path)


def plot_com_and_angle(table: dict, layout, path: Path) -> Path:
    t, ph = table["t"], table["phase"]
    fig, axes = new_figure(2, 1, sharex=True, height=5.0)
    ax = axes[0, 0]
    _phase_bands(ax, t, ph)
    ax.plot(t, table["com_" + layout.vertical], label="system CoM")
    ax.plot(t, table[layout.vertical], "--", label="body CoM")
    ax.set_ylabel(f"height {layout.vertical} [m]")
    ax.legend(fontsize=8)
    ax = axes[1, 0]
    _phase_bands(ax, t, ph)
    ax.plot(t, np.degrees(table[layout.angle]), color="tab:green")
    ax.set_ylabel(f"{layout.angle} [deg]")
    ax.set_xlabel("t [s] (grey: flight)")
    return save_figure(fig, path)


def plot_leg_forces(table: dict, layout, path: Path) -> Path:
    t, ph = table["t"], table["phase"]
    h, v = layout.horizontal, layout.vertical
    fig, axes = new_figure(3, 1, sharex=True, height=7.0)
    for leg, col in zip(layout.legs, LEG_COLOURS):
        axes[0, 0].plot(t, table[f"leg_force_{leg}"], color=col, label=leg)
        axes[1, 0].plot(t, table[f"grf_{leg}_{v}"], color=col, label=f"{leg} normal")
        axes[1, 0].plot(t, table[f"grf_{leg}_{h}"], ":", color=col, label=f"{leg} tangential")
        axes[2, 0].step(t, table[f"tau_{leg}"], where="post", color=col, label=leg)
    for ax in axes[:, 0]:
        _phase_bands(ax, t, ph)
        ax.legend(fontsize=7)
    axes[0, 0].set_ylabel("axial leg force [N]")
    axes[1, 0].set_ylabel("ground reaction [N]")
    axes[2, 0].set_ylabel("hip torque [N m]")
    axes[2, 0].set_xlabel("t [s] (grey: flight)")
    return save_figure(fig, path)


def plot_footfall(table: dict, legs, hildebrand: dict, path: Path, strides: int = 2, colours=LEG_COLOURS) -> Path:
    """Contact bars of each leg (``legs``: their names, one ``contact_<leg>`` column each) over
    ``strides`` strides (Hildebrand's footfall diagram), one colour of ``colours`` per leg."""
    t = table["t"]
    T = t[-1] - t[0]
    fig, axes = new_figure(1, 1, width=7.0, height=1.2 + 0.5 * len(legs))
    ax = axes[0, 0]
    for i, (leg, col) in enumerate(zip(legs, colours)):
        c = table[f"contact_{leg}"] > 0.5
        edges = np.flatnonzero(np.diff(np.r_[0, c.astype(int), 0]))
        for s in range(strides):
            for a, b in zip(edges[::2], edges[1::2]):
                ax.broken_barh([(t[a] + s * T, t[min(b, len(t) - 1)] - t[a])], (i - 0.35, 0.7), color=col)
    ax.set_yticks(range(len(legs)), legs)
    ax.set_xlim(t[0], t[0] + strides * T)
    ax.set_xlabel("t [s]")
    duty = hildebrand.get("duty_factor", {})
    pr = hildebrand.get("phase_relationship")
    ax.set_title(f"{hildebrand.get('label')}: duty factors "
                 + ", ".join(f"{k} {v:.2f}" for k, v in duty.items() if v is not None)
                 + (f"; phase relationship {pr:.2f}" if pr is not None else ""), fontsize=9)
    return save_figure(fig, path)


#: File names written by :func:`write_quadruped_plots`, in order.
QUADRUPED_PLOT_FILES: tuple[str, ...] = ("stride_snapshots.png", "com_and_body_angle.png", "leg_forces.png",
                                         "footfall.png")


def write_quadruped_plots(table: dict, summary: dict, layout, out_dir: Path,
                          names=QUADRUPED_PLOT_FILES) -> list[Path]:
    """Plots of a solved stride into ``out_dir`` (``names``: which of :data:`QUADRUPED_PLOT_FILES`,
    default all); returns the paths written, in that order."""
    unknown = sorted(set(names) - set(QUADRUPED_PLOT_FILES))
    if unknown:
        raise ValueError(f"unknown quadruped plots {unknown}; allowed: {', '.join(QUADRUPED_PLOT_FILES)}")
    out_dir = Path(out_dir)
    writers = {
        "stride_snapshots.png": lambda path: plot_snapshots(table, layout, path),
        "com_and_body_angle.png": lambda path: plot_com_and_angle(table, layout, path),
        "leg_forces.png": lambda path: plot_leg_forces(table, layout, path),
        "footfall.png": lambda path: plot_footfall(table, layout.legs, summary["hildebrand"], path),
    }
    return [writers[name](out_dir / name) for name in QUADRUPED_PLOT_FILES if name in names]
