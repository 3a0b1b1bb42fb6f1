"""Result directories of the biped (free collocation and HZD): ``summary.json``,
``trajectory.csv`` and the plots.

By default a result directory keeps two figures (:data:`DEFAULT_PLOTS`): ``stick_figure.png``
(the step at a glance: poses, CoM, hip and swing-foot paths) and ``leg_forces.png`` (the
seed's Fig. 4: motor, spring and total axial force of each leg, i.e. what the spring takes
over from the motor, the question the stiffness design answers).  ``plots="all"`` adds
``joints.png``, ``com.png`` and ``grf.png`` (:mod:`spacegaits_ocp.plots.biped`).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from spacegaits_ocp.analysis.gait_metrics import biped_metrics
from spacegaits_ocp.analysis.hildebrand import classify
from spacegaits_ocp.records.common import (
    json_safe,
    plot_names,
    solve_extras,
    summary_head,
    write_json,
    write_search_plot,
)
from spacegaits_ocp.solve.result import SolveResult
from spacegaits_ocp.transcription.solution import Solution

#: The figures a result directory keeps (``plots="default"``).
DEFAULT_PLOTS = ("stick_figure.png", "leg_forces.png")
#: Every figure of a biped result (``plots="all"``), in the order they are written.
ALL_PLOTS = ("stick_figure.png", "joints.png", "leg_forces.png", "com.png", "grf.png")

#: Columns of trajectory.csv, in order, with units (docs/results.md).
TRAJECTORY_COLUMNS = [
    ("t", "s", "time from just after an impact"),
    ("phase", "-", "contact phase (single_support)"),
    *[(f"q{i}", "rad" if i in (1, 2, 5) else "m", d) for i, d in zip(range(1, 6), [
        "stance-leg angle relative to the torso", "swing-leg angle relative to the torso",
        "stance-leg deflection l_st - l0", "swing-leg deflection l_sw - l0",
        "stance-leg absolute angle theta"])],
    *[(f"dq{i}", "rad/s" if i in (1, 2, 5) else "m/s", f"rate of q{i}") for i in range(1, 6)],
    ("u1", "N m", "hip torque torso <-> stance leg"),
    ("u2", "N m", "hip torque torso <-> swing leg"),
    ("u3", "N", "stance-leg motor force"),
    ("u4", "N", "swing-leg motor force"),
    ("spring_stance", "N", "stance-leg spring force -k q3 (positive extends the leg)"),
    ("spring_swing", "N", "swing-leg spring force -k q4"),
    ("leg_force_stance", "N", "total stance-leg axial force u3 - k q3"),
    ("leg_force_swing", "N", "total swing-leg axial force u4 - k q4"),
    ("grf_x", "N", "ground reaction force on the stance foot, horizontal"),
    ("grf_y", "N", "ground reaction force on the stance foot, vertical"),
    ("swing_foot_x", "m", "swing foot position (stance foot at the origin)"),
    ("swing_foot_y", "m", ""),
    ("hip_x", "m", "hip position"),
    ("hip_y", "m", ""),
    ("torso_x", "m", "torso mass position"),
    ("torso_y", "m", ""),
    ("com_x", "m", "centre of mass"),
    ("com_y", "m", ""),
    *[(f"power{i}", "W", f"actuator power u{i} dq{i}") for i in range(1, 5)],
]


def trajectory_times(sol: Solution, per_interval: int = 6) -> np.ndarray:
    """Sample times of trajectory.csv: every mesh and collocation point and a uniform
    subdivision of each interval, from 0 to T."""
    edges = sol.mesh_times
    parts = [np.linspace(edges[k], edges[k + 1], per_interval, endpoint=False) for k in range(sol.N)]
    t = np.unique(np.concatenate(parts + [sol.collocation_times, [edges[-1]]]))
    return t


def write_trajectory(sol: Solution, path: Path) -> dict[str, np.ndarray]:
    """Write trajectory.csv; returns the table."""
    table = sol.sample(trajectory_times(sol))
    names = [c for c, _, _ in TRAJECTORY_COLUMNS]
    n = table["t"].size
    table["phase"] = np.array([sol.model.stance.name] * n)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        for i in range(n):
            w.writerow([table[c][i] if c == "phase" else f"{table[c][i]:.10g}" for c in names])
    return table


def hildebrand_of_biped(sol: Solution, steps: int = 8) -> dict:
    """Hildebrand duty factors and phase relationship of the periodic walk (legs
    alternate each step; the CoM height repeats every step, so all of it is steady)."""
    T = sol.step_time
    t = np.linspace(0.0, steps * T, steps * 200 + 1)
    step = np.minimum((t // T).astype(int), steps - 1)
    left = (step % 2 == 0).astype(int)
    right = 1 - left
    out = classify(t, {"left": left, "right": right}).summary()
    # The classifier names left/right alternation of a quadruped side pair a pace; for a
    # biped the same footfall pattern is a walk with instantaneous double support.
    out["gait"] = "walk" if out["gait"] == "pace" else out["gait"]
    out["label"] = "biped walk (legs alternate, instantaneous double support)"
    return out


def summary_dict(report: SolveResult) -> dict:
    sol = report.solution
    pr = report.problem
    metrics = biped_metrics(sol)
    return json_safe({
        **summary_head(pr, report.success, report.reason),
        "status": sol.solver.status,
        "costs": sol.costs,
        "design": {"k": sol.stiffness, "k_mode": pr["design"]["k_mode"]},
        "gait": {
            "step_length": metrics["step_length"],
            "step_time": metrics["step_time"],
            "speed": metrics["speed"],
            "clearance": bool(pr["gait"]["clearance"]),
        },
        "metrics": metrics,
        "model_parameters": sol.params.to_dict(),
        "transcription": {
            "method": "collocation",
            "scheme": sol.scheme.scheme,
            "degree": sol.scheme.degree,
            "intervals": sol.N,
            "intervals_initial": pr["transcription"]["intervals"],
        },
        "solver": sol.solver.to_dict(),
        "checks": report.checks.to_dict(),
        "impact": {
            "impulse": sol.impulse,
            "lifted_foot_velocity": sol.lifted_foot_velocity,
        },
        "hildebrand": hildebrand_of_biped(sol),
        "history": report.history,
        "starts": report.starts,
        **solve_extras(report),
    })


def write_results(report: SolveResult, out_dir: Path, plots: bool | str = True) -> dict:
    """Write summary.json, trajectory.csv and the PNG plots into out_dir (``plots``:
    :data:`~spacegaits_ocp.records.common.PLOTS`; the default figures are :data:`DEFAULT_PLOTS`)."""
    names = plot_names(plots, DEFAULT_PLOTS, ALL_PLOTS)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    table = write_trajectory(report.solution, out_dir / "trajectory.csv")
    summary = summary_dict(report)
    files = ["summary.json", "trajectory.csv"]
    if names:
        # matplotlib is imported only when plots are written
        from spacegaits_ocp.plots.biped import write_biped_plots

        files += [p.name for p in write_biped_plots(table, summary, out_dir, names)]
        files += write_search_plot(report, out_dir)
    summary["files"] = files
    write_json(out_dir / "summary.json", summary)
    return summary
