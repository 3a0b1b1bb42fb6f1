"""Plots of a solved 3D quadruped stride (from the ``trajectory.csv`` table).

``stride_perspective.png``: a perspective stick figure of the stride (the body as a box through
its four hips, the four legs, the stance feet and the ground) at evenly spaced instants, the
frames spread along x; ``footfall.png``: the four feet's footfall (Hildebrand) diagram over two
strides (:func:`spacegaits_ocp.plots.quadruped.plot_footfall`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from mpl_toolkits.mplot3d import Axes3D  # noqa: F401  (registers the 3d projection)

from spacegaits_ocp.plots.quadruped import plot_footfall
from spacegaits_ocp.plots.style import new_figure, save_figure

LEGS = ("LH", "LF", "RH", "RF")
#: One colour per foot, shared with the footfall diagram.
FOOT_COLOURS = {"LH": "tab:blue", "LF": "tab:cyan", "RH": "tab:red", "RF": "tab:orange"}
#: Height of the drawn body box [m] (a picture only: the model's body is a point mass with inertia).
BOX_HEIGHT = 0.06


def _points(table: dict, what: str, leg: str, k: int) -> np.ndarray:
    """(3,) position ``what`` (``hip`` or ``foot``) of ``leg`` at sample ``k``."""
    return np.array([table[f"{what}_{leg}_{a}"][k] for a in "xyz"])


def body_box(hips: dict) -> np.ndarray:
    """(8, 3) corners of the body box through the hips (LH, LF, RF, RH below, then above).

    Parameters
    ----------
    hips : dict
        {leg: (3,) hip position [m]}.
    """
    ring = np.array([hips["LH"], hips["LF"], hips["RF"], hips["RH"]])
    normal = np.cross(hips["LF"] - hips["LH"], hips["RH"] - hips["LH"])
    normal = -normal / max(np.linalg.norm(normal), 1e-12)  # body up
    return np.vstack([ring - 0.5 * BOX_HEIGHT * normal, ring + 0.5 * BOX_HEIGHT * normal])


def plot_stride_perspective(table: dict, path: Path, frames: int = 5) -> Path:
    """Perspective stick figures of the stride at ``frames`` evenly spaced instants.

    Parameters
    ----------
    table : dict
        The trajectory table (``QuadrupedSolution.sample()``, columns of trajectory.csv):
        ``t``, ``x``, ``hip_<leg>_{x,y,z}``, ``foot_<leg>_{x,y,z}``, ``contact_<leg>`` of every leg.
    path : pathlib.Path
        PNG to write.
    frames : int
        Instants drawn, each shifted along x by about a body length beyond its own advance so
        that the figures do not overlap (the axes keep true proportions).
    """
    t = table["t"]
    fig, _ = new_figure(1, 1, width=9.0, height=4.0)
    fig.clear()
    ax = fig.add_subplot(projection="3d")
    times = np.linspace(t[0], t[-1], frames, endpoint=False)
    hip_x = np.array([table[f"hip_{leg}_x"] for leg in LEGS])
    length = float(np.ptp(hip_x, axis=0).max())
    advance = float(table["x"][-1] - table["x"][0])
    spacing = max(0.0, 1.35 * length - advance / frames)
    xs, ys, zs = [], [], []
    edges = [(0, 1), (1, 2), (2, 3), (3, 0)]
    for i, ti in enumerate(times):
        k = int(np.argmin(np.abs(t - ti)))
        off = np.array([i * spacing, 0.0, 0.0])
        hips = {leg: _points(table, "hip", leg, k) + off for leg in LEGS}
        box = body_box(hips)
        for a, b in edges:
            for lo in (0, 4):
                ax.plot(*zip(box[lo + a], box[lo + b]), color="k", lw=1.4)
        for a in range(4):
            ax.plot(*zip(box[a], box[a + 4]), color="k", lw=0.8)
        for leg in LEGS:
            foot = _points(table, "foot", leg, k) + off
            on = table[f"contact_{leg}"][k] > 0.5
            ax.plot(*zip(hips[leg], foot), color=FOOT_COLOURS[leg], lw=2.4 if on else 1.3, alpha=1.0 if on else 0.7)
            if on:
                ax.scatter(*foot, color=FOOT_COLOURS[leg], marker="o", s=16, depthshade=False)
            xs += [hips[leg][0], foot[0]]
            ys += [hips[leg][1], foot[1]]
            zs += [hips[leg][2], foot[2]]
        ax.text(float(np.mean(box[:, 0])), 0.0, float(box[:, 2].max()) + 0.06, f"{ti:.3f} s", fontsize=7,
                ha="center")
    x_lo, x_hi = min(xs) - 0.05, max(xs) + 0.05
    y_lo, y_hi = min(ys) - 0.1, max(ys) + 0.1
    z_hi = max(zs) + 0.1
    gx, gy = np.meshgrid(np.linspace(x_lo, x_hi, 2), np.linspace(y_lo, y_hi, 2))
    ax.plot_surface(gx, gy, np.zeros_like(gx), color="0.8", alpha=0.45, linewidth=0)
    ax.set_xlim(x_lo, x_hi)
    ax.set_ylim(y_lo, y_hi)
    ax.set_zlim(0.0, z_hi)
    ax.set_box_aspect((x_hi - x_lo, y_hi - y_lo, z_hi), zoom=1.2)
    ax.view_init(elev=22.0, azim=-58.0)
    ax.set_yticks([round(y_lo + 0.1, 2), 0.0, round(y_hi - 0.1, 2)])
    ax.set_zticks([0.0, round(z_hi - 0.1, 1)])
    ax.set_xlabel("x [m] (frames shifted)", fontsize=8, labelpad=8)
    ax.set_ylabel("y [m]", fontsize=8)
    ax.set_zlabel("z [m]", fontsize=8)
    ax.tick_params(labelsize=6, pad=0)
    ax.set_title("stride (" + ", ".join(f"{leg} {c[4:]}" for leg, c in FOOT_COLOURS.items())
                 + "; thick legs and dots: stance)", fontsize=9)
    return save_figure(fig, path)


#: File names written by :func:`write_quadruped_3d_plots`, in order.
QUADRUPED_3D_PLOT_FILES: tuple[str, ...] = ("stride_perspective.png", "footfall.png")


def write_quadruped_3d_plots(table: dict, summary: dict, out_dir: Path,
                             names=QUADRUPED_3D_PLOT_FILES) -> list[Path]:
    """The 3D stride's figures into ``out_dir`` (``names``: which of :data:`QUADRUPED_3D_PLOT_FILES`);
    returns the paths written, in that order."""
    unknown = sorted(set(names) - set(QUADRUPED_3D_PLOT_FILES))
    if unknown:
        raise ValueError(f"unknown 3D quadruped plots {unknown}; allowed: {', '.join(QUADRUPED_3D_PLOT_FILES)}")
    out_dir = Path(out_dir)
    writers = {
        "stride_perspective.png": lambda path: plot_stride_perspective(table, path),
        "footfall.png": lambda path: plot_footfall(table, LEGS, summary["hildebrand"], path,
                                                   colours=[FOOT_COLOURS[leg] for leg in LEGS]),
    }
    return [writers[name](out_dir / name) for name in QUADRUPED_3D_PLOT_FILES if name in names]
