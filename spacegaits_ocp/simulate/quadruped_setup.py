"""Set up a hybrid run of a stored quadruped gait on a terrain, and write its files.

Glue between a result directory (``load_result``), a terrain file
(:mod:`spacegaits_ocp.terrain.files`) and the simulator
(:mod:`spacegaits_ocp.simulate.quadruped_hybrid`).

Files written by :func:`write_simulation` into the output directory:

``simulation.csv``   one row per sample (``sample_rate`` Hz, every event twice:
                     pre and post); columns in :data:`SIMULATION_COLUMNS`.
``simulation.json``  :meth:`HybridSimulationResult.summary` plus ``model``,
                     ``result_dir``, ``success``.
PNG plots            :mod:`spacegaits_ocp.plots.quadruped_simulation`.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from spacegaits_ocp.json_values import json_safe
from spacegaits_ocp.models.virtual_leg import PARAM_ROLES
from spacegaits_ocp.simulate.quadruped_hybrid import (
    HybridSimulationResult,
    SimulationSettings,
    simulate_gait,
)
from spacegaits_ocp.simulate.quadruped_reference import GaitReference
from spacegaits_ocp.terrain.path import GroundProfile, TerrainArea, TerrainPath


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
    from spacegaits_ocp.simulate.quadruped_reference import HILDEBRAND_FEET

    for leg in layout.legs:
        cols.append((f"contact_{HILDEBRAND_FEET[leg]}", "-", f"1 while the {leg} foot is in stance"))
    return cols


def terrain_profile(reference: GaitReference, terrain) -> GroundProfile:
    """The terrain in the model's slope axes, anchored under the first stance foot.

    A path runs along the model's horizontal coordinate; an area gives its
    centre line along x (sagittal) or its first row across (coronal: the
    lateral ground under the left and right feet).
    """
    p = reference.params
    phi = float(p[PARAM_ROLES.index("incline")])
    ph0 = reference.model.phase(reference.start_phase)
    if ph0.stance_legs:
        leg = ph0.stance_legs[0]
        j = reference.model.layout.legs.index(leg)
        anchor = float(p[PARAM_ROLES.index("foot_" + "ab"[j] + "_h")])
    else:
        anchor = float(reference.start_state[0])
    if isinstance(terrain, TerrainArea):
        if reference.model.layout.model == "coronal":
            angles = np.asarray(terrain.roll[0])
            gidx = np.asarray(terrain.ground_index[0])
            seg = terrain.cell_width
            start = -0.5 * angles.size * seg
        else:
            mid = terrain.pitch.shape[1] // 2
            angles = np.asarray(terrain.pitch[:, mid])
            gidx = np.asarray(terrain.ground_index[:, mid])
            seg, start = terrain.cell_length, terrain.start
        terrain = TerrainPath(name=terrain.name, segment_length=seg, angles=angles, global_angles=angles,
                              ground_index=gidx, grounds=terrain.grounds, start=start, body=terrain.body,
                              gravity=terrain.gravity)
    return terrain.profile(phi, anchor)


def simulate_reference(reference: GaitReference, terrain=None, settings: SimulationSettings | None = None,
                       progress=None, feedback=None) -> HybridSimulationResult:
    """Simulate a reference stride on a terrain (None: the optimiser's flat rigid ground).

    The terrain's gravity (from its body or ``gravity`` key) replaces the gait's
    when it is given and differs (noted in the result).  ``feedback``: a stride
    feedback designed before (else designed on the optimiser's ground).
    """
    params = reference.params.copy()
    notes = []
    profile = None
    name = "flat rigid (the optimiser's ground)"
    if terrain is not None:
        profile = terrain_profile(reference, terrain)
        name = terrain.name
        g_gait = float(params[PARAM_ROLES.index("gravity")])
        k_leg = reference.design.get("k_leg")
        k_used = float(params[PARAM_ROLES.index("stiffness")])
        if not profile.rigid and k_leg is not None and not math.isclose(k_leg, k_used, rel_tol=1e-9):
            # the optimiser lumped leg and soil into a series spring; here the soil is modelled
            params[PARAM_ROLES.index("stiffness")] = k_leg
            notes.append(f"compliant terrain: the leg's own stiffness k_leg = {k_leg:.6g} N/m used instead of the "
                         f"optimiser's leg-soil series equivalent {k_used:.6g} N/m")
        if terrain.gravity is not None and not math.isclose(terrain.gravity, g_gait, rel_tol=1e-9):
            params[PARAM_ROLES.index("gravity")] = terrain.gravity
            notes.append(f"gravity of the terrain ({terrain.gravity:.5g} m/s^2) used instead of the gait's "
                         f"({g_gait:.5g} m/s^2)")
    if progress:
        progress(f"simulating {settings.strides if settings else 65} strides on {name}")
    res = simulate_gait(reference, settings, profile, params, terrain_name=name, feedback=feedback)
    res.notes = notes + res.notes
    return res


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
        from spacegaits_ocp.plots.quadruped_simulation import write_simulation_plots

        plot_files = write_simulation_plots(res, reference, out)
    summary["plots"] = {k: str(v) for k, v in plot_files.items()}
    summary = json_safe(summary)
    with open(out / "simulation.json", "w") as fh:
        json.dump(summary, fh, indent=2)
        fh.write("\n")
    return summary


__all__ = ["simulate_reference", "simulation_columns", "terrain_profile", "write_simulation"]
