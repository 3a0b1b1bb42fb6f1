"""Plots of a hybrid quadruped simulation (``spacegaits simulate``).

``sim_com_pitch.png``  CoM height and body angle over time, the optimal stride's
                       values repeated as reference, terrain under the CoM;
``sim_footfall.png``   footfall diagram of the simulated run (Hildebrand);
``sim_forces.png``     axial leg forces, normal ground reactions and hip torques;
``sim_drift.png``      per-stride drift from the optimal orbit (log scale) and
                       energy per stride.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from spacegaits_ocp.models.quadruped_reference import HILDEBRAND_FEET
from spacegaits_ocp.plots.style import new_figure, save_figure

LEG_COLOURS = ("tab:blue", "tab:red")


def _title(res) -> str:
    return (f"{res.terrain}: {res.strides_completed}/{res.strides_requested} strides, "
            f"stopped: {res.stopped_because}")


def plot_com_pitch(res, reference, path: Path) -> Path:
    lay = reference.model.layout
    tab = res.samples
    t = tab["t"]
    fig, axes = new_figure(2, 1, width=9.0, height=5.0, sharex=True)
    ax = axes[0, 0]
    ax.plot(t, tab[f"com_{lay.vertical}"], lw=1.2, label="system CoM")
    ax.plot(t, tab[lay.vertical], lw=0.8, alpha=0.7, label="body CoM")
    ax.set_ylabel(f"{lay.vertical} [m]")
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title(_title(res), fontsize=10)
    ax = axes[1, 0]
    ax.plot(t, tab[lay.angle], lw=1.2, color="tab:green")
    ax.set_ylabel(f"{lay.angle} [rad]")
    ax.set_xlabel("t [s]")
    for a in axes[:, 0]:
        for s in res.strides:
            a.axvline(s.t_end, color="0.85", lw=0.5, zorder=0)
    return save_figure(fig, path)


def plot_footfall(res, reference, path: Path) -> Path:
    tab = res.samples
    t = tab["t"]
    fig, axes = new_figure(1, 1, width=9.0, height=2.2)
    ax = axes[0, 0]
    feet = [HILDEBRAND_FEET[leg] for leg in reference.model.layout.legs][::-1]
    for row, foot in enumerate(feet):
        c = np.asarray(tab[f"contact_{foot}"])
        edges = np.flatnonzero(np.diff(np.r_[0, c, 0]))
        bars = [(t[a], t[min(b, len(t) - 1)] - t[a]) for a, b in zip(edges[::2], edges[1::2])]
        ax.broken_barh(bars, (row - 0.35, 0.7), facecolors="0.15")
    ax.set_yticks(range(len(feet)))
    ax.set_yticklabels(feet)
    ax.set_xlabel("t [s]")
    sim, opt = res.simulated, res.optimal
    df = sim.get("duty_factor") or {}
    text = ", ".join(f"{f}: DF {df[f]:.3f} (opt {opt['duty_factor'][f]:.3f})" for f in df if df[f] is not None)
    pr = sim.get("phase_relationship")
    if pr is not None and opt.get("phase_relationship") is not None:
        text += f", PR {pr:.3f} (opt {opt['phase_relationship']:.3f})"
    ax.set_title(f"footfall diagram, {sim.get('gait') or 'undetermined'}\n{text}", fontsize=9)
    return save_figure(fig, path)


def plot_forces(res, reference, path: Path) -> Path:
    lay = reference.model.layout
    tab = res.samples
    t = tab["t"]
    fig, axes = new_figure(3, 1, width=9.0, height=7.0, sharex=True)
    for leg, col in zip(lay.legs, LEG_COLOURS):
        axes[0, 0].plot(t, tab[f"leg_force_{leg}"], color=col, lw=1.0, label=leg)
        axes[1, 0].plot(t, tab[f"grf_{leg}_{lay.vertical}"], color=col, lw=1.0, label=f"{leg} normal")
        axes[1, 0].plot(t, tab[f"grf_{leg}_{lay.horizontal}"], color=col, lw=0.8, ls="--",
                        label=f"{leg} tangential")
        axes[2, 0].plot(t, tab[f"tau_{leg}"], color=col, lw=1.0, label=leg)
    axes[0, 0].set_ylabel("axial leg force [N]")
    axes[1, 0].set_ylabel("ground reaction [N]")
    axes[2, 0].set_ylabel("hip torque [N m]")
    axes[2, 0].set_xlabel("t [s]")
    for a in axes[:, 0]:
        a.legend(fontsize=7, loc="upper right")
    axes[0, 0].set_title(_title(res), fontsize=10)
    return save_figure(fig, path)


def plot_drift(res, path: Path) -> Path:
    fig, axes = new_figure(2, 1, width=7.0, height=5.0, sharex=True)
    idx = [s.index for s in res.strides]
    drift = [max(s.drift["max_abs"], 1e-16) for s in res.strides]
    axes[0, 0].semilogy(idx, drift, "o-", ms=3)
    axes[0, 0].set_ylabel("drift from the optimal orbit\n(max |state error|)")
    if res.return_map is not None:
        axes[0, 0].set_title(f"largest return-map multiplier |lambda| = {res.return_map.moduli[0]:.4g}", fontsize=9)
    axes[1, 0].plot(idx, [s.actuator_abs_work for s in res.strides], "o-", ms=3, label="actuator |work|")
    axes[1, 0].plot(idx, [-s.damper_work for s in res.strides], "s-", ms=3, label="damper loss")
    axes[1, 0].plot(idx, [s.impact_loss for s in res.strides], "^-", ms=3, label="impact loss")
    axes[1, 0].set_ylabel("energy per stride [J]")
    axes[1, 0].set_xlabel("stride")
    axes[1, 0].legend(fontsize=7)
    return save_figure(fig, path)


def write_simulation_plots(res, reference, out_dir) -> dict:
    """All plots of a run; returns {name: path}."""
    out = Path(out_dir)
    files = {"com_pitch": plot_com_pitch(res, reference, out / "sim_com_pitch.png"),
             "footfall": plot_footfall(res, reference, out / "sim_footfall.png"),
             "forces": plot_forces(res, reference, out / "sim_forces.png")}
    if res.strides:
        files["drift"] = plot_drift(res, out / "sim_drift.png")
    return files


__all__ = ["plot_com_pitch", "plot_drift", "plot_footfall", "plot_forces", "write_simulation_plots"]
