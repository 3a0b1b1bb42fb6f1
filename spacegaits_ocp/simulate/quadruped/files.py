"""The files of a hybrid quadruped run: simulation.csv, simulation.json and the plots.

Files written by :func:`write_simulation` into the output directory:

``simulation.csv``   one row per sample (``sample_rate`` Hz, every event twice:
                     pre and post); columns in :func:`simulation_columns`.
``simulation.json``  :meth:`~spacegaits_ocp.simulate.quadruped.records.HybridSimulationResult.summary`
                     plus ``model``, ``result_dir``, ``success``.
PNG plots            :mod:`spacegaits_ocp.plots.quadruped_simulation`.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

from spacegaits_ocp.json_values import json_safe
from spacegaits_ocp.models.quadruped_reference import HILDEBRAND_FEET, GaitReference
from spacegaits_ocp.simulate.quadruped.records import HybridSimulationResult


def simulation_columns(layout) -> list[tuple[str, str, str]]:
    """(name, unit, meaning) of the columns of simulation.csv for a model layout."""
    h, v, a = layout.horizontal, layout.vertical, layout.angle
    cols = [("t", "s", "time"), ("phase", "-", "contact phase"),
            ("phase_indicator", "-", "the seed's indicator: 1 flight, 2 leg-a stance, 3 double, 4 leg-b stance"),
            (h, "m", "body CoM along the slope"), (v, "m", "body CoM normal to the slope"),
            (a, "rad", "body angle"), (f"{h}_dot", "m/s", ""), (f"{v}_dot", "m/s", ""), (f"{a}_dot", "rad/s", "")]
    for leg in layout.legs:
        cols.append((f"tau_{leg}", "N m", f"hip torque of the {leg} leg"))
    for leg in layout.legs:
        cols += [(f"leg_force_{leg}", "N", "axial leg force k (l0 - l) - c ldot (stance)"),
                 (f"grf_{leg}_{h}", "N", "ground reaction along the slope"),
                 (f"grf_{leg}_{v}", "N", "ground reaction normal to the slope"),
                 (f"foot_{leg}_{h}", "m", "foot position"), (f"foot_{leg}_{v}", "m", ""),
                 (f"soil_force_{leg}", "N", "soil normal force (0 on rigid ground)"),
                 (f"soil_depth_{leg}", "m", "foot depth below the surface it landed on (soil)")]
    cols += [(f"com_{h}", "m", "system CoM"), (f"com_{v}", "m", ""), ("energy", "J", "total mechanical energy")]
    for leg in layout.legs:
        cols.append((f"contact_{HILDEBRAND_FEET[leg]}", "-", f"1 while the {leg} foot is in stance"))
    return cols


def write_simulation(res: HybridSimulationResult, reference: GaitReference, out: Path, extra: dict | None = None,
                     plots: bool = True) -> dict:
    """Write simulation.csv, simulation.json and the plots; returns the JSON dict."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    layout = reference.model.layout
    cols = [c for c, _, _ in simulation_columns(layout)]
    table = res.samples
    if table:
        n = len(table["t"])
        with open(out / "simulation.csv", "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(cols)
            for i in range(n):
                w.writerow([table[c][i] if c == "phase" else
                            (int(table[c][i]) if c.startswith("contact_") or c == "phase_indicator"
                             else f"{table[c][i]:.15g}" if c == "t" else f"{table[c][i]:.10g}") for c in cols])
    summary = res.summary()
    summary["success"] = bool(res.survived)
    summary["model"] = f"quadruped_{layout.model}"
    if extra:
        summary.update(extra)
    plot_files = {}
    if plots and table:
        # lazy: matplotlib (the plots) only when plots are asked for
        from spacegaits_ocp.plots.quadruped_simulation import write_simulation_plots

        plot_files = write_simulation_plots(res, reference, out)
    summary["plots"] = {k: str(v) for k, v in plot_files.items()}
    summary = json_safe(summary)
    with open(out / "simulation.json", "w") as fh:
        json.dump(summary, fh, indent=2)
        fh.write("\n")
    return summary


__all__ = ["simulation_columns", "write_simulation"]
