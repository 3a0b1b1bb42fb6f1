"""Result directories of the biped by HZD: the biped's files plus ``delta_zero_sq``, the
Bezier coefficients and the zero-dynamics data in ``summary.json``, and the NLP's blocks in
``solution.json`` (its ``hzd`` key, :mod:`spacegaits_ocp.records.biped`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from spacegaits_ocp.records.biped import SOLUTION_FORMAT, check_compatible, solution_from_dict, write_results
from spacegaits_ocp.records.common import json_safe, read_solution_json, write_json
from spacegaits_ocp.solve.result import SolveResult
from spacegaits_ocp.transcription.hzd import chebyshev_lobatto
from spacegaits_ocp.transcription.solution import Solution

#: Blocks of an HZD NLP that do not depend on the quadrature (kept across a change of
#: ``transcription.intervals``); the rates along theta are resampled (:data:`NODE_BLOCKS`).
CORE_BLOCKS = ("theta_minus", "k", "bezier.free")
#: Blocks with one value per quadrature node (n+1).
NODE_BLOCKS = ("zd.theta_dot", "zd.theta_ddot")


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


def hzd_solution_entries(report: SolveResult) -> dict:
    """The ``hzd`` key of solution.json: Bezier degree, quadrature, the NLP's blocks."""
    sol = report.solution
    return {"hzd": json_safe({
        "bezier_degree": int(sol.a.shape[1] - 1),
        "quadrature_intervals": int(sol.mesh_size),
        "theta_plus": sol.theta_plus,
        "theta_minus": sol.theta_minus,
        "coefficients": sol.a,
        "blocks": {name: np.asarray(v) for name, v in (sol.blocks or {}).items()},
    })}


def write_hzd_results(report: SolveResult, out: Path, plots: bool | str = True) -> dict:
    """summary.json, trajectory.csv, solution.json and plots (the free collocation's writers and
    figures, :data:`~spacegaits_ocp.records.biped.DEFAULT_PLOTS`) plus the HZD keys."""
    out = Path(out)
    summary = write_results(report, out, plots=plots, solution_extra=hzd_solution_entries(report))
    summary.update(hzd_summary(report))
    write_json(out / "summary.json", summary)
    return summary


@dataclass
class HZDStart(Solution):
    """A stored HZD step as a start of an HZD problem.

    A :class:`~spacegaits_ocp.solution.Solution` (the stored samples, interpolated linearly)
    with the NLP's ``blocks`` when they fit the problem: the HZD back end's ``warm_guess`` maps
    them onto its NLP (as a :class:`~spacegaits_ocp.solve.hzd_solution.BlocksStart`), and
    without them (another Bezier degree) fits its Bezier polynomials to the samples.

    Extra attributes
    ----------------
    blocks : dict or None
        {block name: array}: the stored decision vector, with the node rates resampled onto
        the problem's quadrature when ``transcription.intervals`` differs (the blocks of the
        lifted powers are then left out, and completed by the NLP); None when the problem's
        ``transcription.bezier_degree`` differs from the stored one.
    """

    blocks: dict | None = None


def blocks_for(hzd: dict, problem) -> dict | None:
    """The stored blocks (``hzd`` of a solution.json) for an HZD NLP of ``problem`` (see
    :class:`HZDStart`)."""
    tr = problem["transcription"]
    if int(hzd.get("bezier_degree", -1)) != tr["bezier_degree"]:
        return None
    blocks = {name: np.array(v, float) for name, v in (hzd.get("blocks") or {}).items()}
    n_old, n_new = int(hzd.get("quadrature_intervals", tr["intervals"])), tr["intervals"]
    if n_old == n_new:
        return blocks
    s_old, s_new = chebyshev_lobatto(n_old)[0], chebyshev_lobatto(n_new)[0]
    out = {name: blocks[name] for name in CORE_BLOCKS if name in blocks}
    for name in NODE_BLOCKS:
        if name in blocks and blocks[name].size == n_old + 1:
            out[name] = np.interp(s_new, s_old, blocks[name].ravel())[:, None]
    return out


def read_hzd_solution(result_dir, problem, source: str = "read_solution()", key: str = "result_dir") -> HZDStart:
    """The step stored in an HZD result directory, as a start of the HZD ``problem``.

    Parameters and errors as :func:`spacegaits_ocp.records.biped.read_solution` (the result must
    be of ``transcription.method = "hzd"``).

    Returns
    -------
    HZDStart
    """
    path = Path(result_dir)
    data = read_solution_json(path, source, key, f"a result directory of a {problem.model!r} problem solved by "
                              "'hzd' (written by spacegaits solve)")
    check_compatible(data, problem, path, source, key, SOLUTION_FORMAT)
    base = solution_from_dict(data, problem, path / "solution.json")
    fields = {f: getattr(base, f) for f in base.__dataclass_fields__}
    return HZDStart(**fields, blocks=blocks_for(data.get("hzd") or {}, problem))
