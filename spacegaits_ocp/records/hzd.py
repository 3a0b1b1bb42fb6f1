"""Result directories of the biped by HZD: the biped's files plus ``delta_zero_sq``, the
Bezier coefficients and the zero-dynamics data in ``summary.json``.
"""

from __future__ import annotations

from pathlib import Path

from spacegaits_ocp.records.biped import write_results
from spacegaits_ocp.records.common import json_safe, write_json
from spacegaits_ocp.solve.result import SolveResult


def hzd_summary(report: SolveResult) -> dict:
    """The HZD entries of summary.json (added to the free collocation's)."""
    sol, ocp = report.solution, report.ocp
    zd = sol.zd_check
    return json_safe({
        "delta_zero_sq": sol.delta_zero_sq,
        "bezier": {
            "degree": int(sol.a.shape[1] - 1),
            "coordinates": ["q1", "q2", "q3", "q4"],
            "coefficients": sol.a,
            "theta_plus": sol.theta_plus,
            "theta_minus": sol.theta_minus,
            "phase_variable": "s = (q5 - theta_plus) / (theta_minus - theta_plus)",
            "free_coefficients": "a_2 .. a_M (a_0, a_1 from impact invariance)",
        },
        "zero_dynamics": {
            "delta_zero": sol.delta_zero,
            "theta_dot_plus": float(sol.theta_dot_nodes[0]),
            "theta_dot_minus": float(sol.theta_dot_nodes[-1]),
            "theta_dot_minus_integrated": zd["theta_dot_minus"],
            "step_time_quadrature": sol.step_time_quadrature,
            "step_time_integrated": sol.step_time,
            "nodes": ocp.n + 1,
            "costs_dense_simpson": sol.costs_dense,
            "quadrature": "Chebyshev-Lobatto (Clenshaw-Curtis) along theta",
        },
        "transcription": {
            "method": "hzd",
            "bezier_degree": int(sol.a.shape[1] - 1),
            "quadrature_intervals": ocp.n,
            "stability_margin": report.problem["transcription"]["stability_margin"],
            "decision_variables": int(ocp.nlp.w_sym().shape[0]),
        },
    })


def write_hzd_results(report: SolveResult, out: Path, plots: bool | str = True) -> dict:
    """summary.json, trajectory.csv and plots (the free collocation's writers and figures,
    :data:`~spacegaits_ocp.records.biped.DEFAULT_PLOTS`) plus the HZD keys."""
    out = Path(out)
    summary = write_results(report, out, plots=plots)
    summary.update(hzd_summary(report))
    write_json(out / "summary.json", summary)
    return summary
