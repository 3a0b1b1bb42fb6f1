"""PNG plots of a closed-loop biped simulation (``simulate/biped_closed_loop.py``).

* ``phase_portrait.png``   -- (theta, theta_dot) of every step, coloured by step number,
* ``joints_simulated.png`` -- q1..q5 over time across the steps,
* ``convergence.png``      -- distance of each post-impact state to the orbit's fixed point,
  and the Poincare eigenvalue moduli.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize

from spacegaits_ocp.plots.style import STYLE, new_figure, save_figure

SIMULATION_PLOT_FILES = ("phase_portrait.png", "joints_simulated.png", "convergence.png")


def _title(result: Mapping, what: str) -> str:
    return f"{what} - {result.get('problem', '?')}, {result.get('transcription', '?')}"


def _save(fig, path) -> Path:
    try:
        return save_figure(fig, path)
    finally:
        fig.clear()


def write_simulation_plots(rows: Sequence[Sequence[float]], header: Sequence[str], result: Mapping,
                           out_dir: str | Path) -> list[Path]:
    """Write :data:`SIMULATION_PLOT_FILES` into out_dir.

    Parameters
    ----------
    rows : sequence of rows of simulation.csv (numbers), columns ``header``
    header : column names (``step``, ``t``, ``t_step``, ``q1``.., ``dq1``.., ``u1``..)
    result : the simulation.json dict
    """
    out_dir = Path(out_dir)
    data = np.asarray(rows, float).reshape(-1, len(header))
    col = {name: data[:, i] for i, name in enumerate(header)}
    files = []
    steps = col["step"].astype(int) if data.size else np.zeros(0, int)
    nsteps = int(steps.max()) + 1 if steps.size else 1
    cmap = STYLE.sequential_cmap if hasattr(STYLE, "sequential_cmap") else "viridis"
    norm = Normalize(0, max(nsteps - 1, 1))
    sm = ScalarMappable(norm=norm, cmap=cmap)

    fig, ax = new_figure(1, 1, squeeze=True)
    for k in range(nsteps):
        m = steps == k
        ax.plot(col["q5"][m], col["dq5"][m], lw=1.0, color=sm.to_rgba(k))
    ax.set_xlabel("theta = q5 [rad]")
    ax.set_ylabel("theta_dot [rad/s]")
    ax.grid(True, alpha=0.3)
    fig.colorbar(sm, ax=ax, label="step")
    fig.suptitle(_title(result, "Phase portrait over the steps"), fontsize=10)
    files.append(_save(fig, out_dir / SIMULATION_PLOT_FILES[0]))

    fig, axes = new_figure(2, 1, sharex=True, squeeze=True)
    for i in (1, 2, 5):
        axes[0].plot(col["t"], col[f"q{i}"], lw=1.0, label=f"q{i}")
    for i in (3, 4):
        axes[1].plot(col["t"], col[f"q{i}"], lw=1.0, label=f"q{i}")
    axes[0].set_ylabel("angle [rad]")
    axes[1].set_ylabel("leg deflection [m]")
    axes[1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    fig.suptitle(_title(result, "Joint trajectories, closed loop"), fontsize=10)
    files.append(_save(fig, out_dir / SIMULATION_PLOT_FILES[1]))

    fig, axes = new_figure(1, 2, squeeze=True)
    d = np.asarray(result.get("distance_to_orbit_per_step", []), float)
    if d.size:
        axes[0].semilogy(np.arange(1, d.size + 1), np.maximum(d, 1e-16), "o-", ms=3)
    axes[0].set_xlabel("step")
    axes[0].set_ylabel("max |x+_k - x*|")
    axes[0].grid(True, alpha=0.3)
    eig = np.asarray(result.get("poincare_eigenvalues_complex", []), float)
    th = np.linspace(0, 2 * np.pi, 200)
    axes[1].plot(np.cos(th), np.sin(th), color="0.6", lw=0.8)
    if eig.size and np.all(np.isfinite(eig)):
        axes[1].plot(eig[:, 0], eig[:, 1], "x", ms=6)
    if "delta_zero_sq" in result:
        axes[1].plot([result["delta_zero_sq"]], [0.0], "o", mfc="none", ms=8, label="delta_zero^2 (analytic)")
        axes[1].legend(fontsize=7)
    axes[1].set_aspect("equal")
    axes[1].set_xlabel("Re")
    axes[1].set_ylabel("Im")
    axes[1].grid(True, alpha=0.3)
    fig.suptitle(_title(result, "Convergence and Poincare eigenvalues"), fontsize=10)
    files.append(_save(fig, out_dir / SIMULATION_PLOT_FILES[2]))
    return files
