"""Writing any solve's result directory: the writer of each back end, the outcome line.

:func:`write_result` writes any :class:`~spacegaits_ocp.solve.result.SolveResult` by its back
end; :func:`outcome_line` is the one line ``spacegaits solve`` prints.
"""

from __future__ import annotations

from pathlib import Path

from spacegaits_ocp.records import biped, hzd, quadruped
from spacegaits_ocp.records.common import PLOTS
from spacegaits_ocp.solve import solve
from spacegaits_ocp.solve.result import SolveResult

#: The writer of each back end's results (``write(result, out_dir, plots) -> summary``).
WRITERS = {
    "biped-collocation": biped.write_results,
    "biped-hzd": hzd.write_hzd_results,
    "quadruped": quadruped.write_results,
}


def write_result(result: SolveResult, out_dir, plots: bool | str = True) -> dict:
    """Write a solve's result directory; returns the summary.json content.  ``plots``: the
    figures (:data:`~spacegaits_ocp.records.common.PLOTS`: ``"default"`` / True the two each
    result directory keeps, ``"all"``, ``"none"`` / False)."""
    return WRITERS[result.backend](result, Path(out_dir), plots=plots)


def outcome_line(result: SolveResult, summary: dict, out_dir) -> str:
    """One line for the terminal: verdict, every cost, the design, where the results are."""
    costs = ", ".join(f"{k} = {v:.6g}" for k, v in summary["costs"].items())
    verdict = "success" if result.success else f"FAILED ({result.reason})"
    design = result.solution.design
    parts = [f"k = {design['k']:.1f} N/m"] + [f"{n} = {v:.3f} m" for n, v in design.items() if n != "k"]
    if result.backend == "biped-collocation":
        detail = f"{summary['transcription']['intervals']} intervals"
    elif result.backend == "biped-hzd":
        detail = f"delta_zero^2 = {summary['delta_zero_sq']:.4f}"
    else:
        detail = f"speed {summary['gait']['speed']:.3f} m/s; {summary['hildebrand'].get('label')}"
    return f"{result.problem.name}: {verdict}; {costs}; {', '.join(parts)}; {detail}; results in {out_dir}/"


def solve_and_write(problem, out_dir, plots: bool | str = True, **solve_options) -> tuple[SolveResult, dict]:
    """Solve ``problem`` (:func:`~spacegaits_ocp.solve.solve` with ``solve_options``) and write its
    result directory; returns the result and the summary.json content."""
    result = solve(problem, **solve_options)
    return result, write_result(result, out_dir, plots=plots)


__all__ = ["PLOTS", "WRITERS", "outcome_line", "solve_and_write", "write_result"]
