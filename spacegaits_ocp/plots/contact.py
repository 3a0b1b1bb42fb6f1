"""PNG plots of the falling-mass impact experiment (seed 001 Fig. 9 and 11).

* ``force_depth.png``   -- Fig. 9: contact force against depth,
* ``velocity_time.png`` -- Fig. 11: velocity against time since touchdown.

Each function takes one :class:`~spacegaits_ocp.simulate.impact.ImpactResult`
or several (one curve each, e.g. several lambda or B).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from spacegaits_ocp.plots.style import STYLE, new_figure, save_figure

#: File names written by :func:`write_contact_plots`, in order.
CONTACT_PLOT_FILES: tuple[str, ...] = ("force_depth.png", "velocity_time.png")


def _as_list(results, labels):
    if not isinstance(results, (list, tuple)):
        results = [results]
    if labels is None:
        labels = [default_label(r) for r in results]
    return list(results), list(labels)


def default_label(result) -> str:
    """Curve label from the law and its soil, e.g. ``"shape-deformation, lambda_r/lambda_c = 2"``."""
    s = result.soil
    if result.law == "shape-deformation":
        return f"{result.law}, lambda_c = {s.lambda_c:g}, lambda_r = {s.lambda_r:g}"
    return f"{result.law}, B = {s.B:g}"


def plot_force_depth(results, path: str | Path, labels: Sequence[str] | None = None) -> Path:
    """Contact force [N] against depth [mm] (seed Fig. 9); writes ``path``."""
    results, labels = _as_list(results, labels)
    fig, axes = new_figure(1, 1)
    ax = axes[0, 0]
    for r, label in zip(results, labels):
        ax.plot(1e3 * r.depth, r.force, lw=STYLE.line_width, label=label)
        ax.plot([1e3 * r.final_depth], [r.force[-1]], "o", ms=4, color=ax.lines[-1].get_color())
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_xlabel("depth x [mm] (into the ground)")
    ax.set_ylabel("contact force F [N]")
    ax.set_title("impact curve (force vs depth)")
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    return save_figure(fig, path)


def plot_velocity_time(results, path: str | Path, labels: Sequence[str] | None = None) -> Path:
    """Velocity [m/s] (positive into the ground) against time since touchdown [ms] (Fig. 11)."""
    results, labels = _as_list(results, labels)
    fig, axes = new_figure(1, 1)
    ax = axes[0, 0]
    for r, label in zip(results, labels):
        ax.plot(1e3 * r.t, r.velocity, lw=STYLE.line_width, label=label)
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_xlabel("time since touchdown [ms]")
    ax.set_ylabel("velocity [m/s] (into the ground)")
    ax.set_title("velocity during impact")
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    return save_figure(fig, path)


def write_contact_plots(results, out_dir: str | Path,
                        labels: Sequence[str] | None = None) -> list[Path]:
    """Write :data:`CONTACT_PLOT_FILES` into ``out_dir``; returns the paths."""
    out_dir = Path(out_dir)
    return [plot_force_depth(results, out_dir / CONTACT_PLOT_FILES[0], labels),
            plot_velocity_time(results, out_dir / CONTACT_PLOT_FILES[1], labels)]
