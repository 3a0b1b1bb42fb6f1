"""Writing any solve's result directory: the writer of each back end, the outcome line.

:func:`write_result` writes any :class:`~spacegaits_ocp.solve.result.SolveResult` by its back
end; :func:`outcome_line` is the one line ``spacegaits solve`` prints.
"""

from __future__ import annotations

from importlib import import_module
from pathlib import Path

from spacegaits_ocp.records.common import PLOTS
from spacegaits_ocp.solve import backend_for, solve
from spacegaits_ocp.solve.result import SolveResult

#: The writer of each back end's results (``write(result, out_dir, plots) -> summary``), as
#: (module, function): a back end's records module is imported when it is first used, so that
#: writing a biped's result does not load the quadruped's.
WRITERS = {
    "biped-collocation": ("spacegaits_ocp.records.biped", "write_results"),
    "biped-hzd": ("spacegaits_ocp.records.hzd", "write_hzd_results"),
    "quadruped": ("spacegaits_ocp.records.quadruped", "write_results"),
}


#: The reader of each back end's result directories as a start
#: (``read(result_dir, problem, source, key) -> solution``), as (module, function).
READERS = {
    "biped-collocation": ("spacegaits_ocp.records.biped", "read_solution"),
    "biped-hzd": ("spacegaits_ocp.records.hzd", "read_hzd_solution"),
    "quadruped": ("spacegaits_ocp.records.quadruped", "read_solution"),
}


def _load(entry: tuple[str, str]):
    """The function an entry of :data:`WRITERS` or :data:`READERS` names."""
    module, name = entry
    return getattr(import_module(module), name)


def read_solution(result_dir, problem, source: str = "read_solution()", key: str = "result_dir"):
    """A result directory of a compatible problem as a start of ``problem``: what
    :func:`~spacegaits_ocp.solve.solve` takes as ``warm`` (its back end's ``warm_guess`` maps it
    onto the problem's mesh).

    Parameters
    ----------
    result_dir : str or pathlib.Path
        Written by ``spacegaits solve`` (or :func:`write_result`) for a problem of the same model
        and transcription method (the quadruped: and the same contact sequence); any mesh,
        cost or design.
    problem : Problem
        The problem to start.
    source, key : str
        Named in the :class:`~spacegaits_ocp.errors.InputError` (the command line passes
        ``"command line"``, ``"--guess"``).

    Returns
    -------
    object
        Biped free collocation: a :class:`~spacegaits_ocp.solution.Solution` with the problem's
        model and robot parameters; HZD: a :class:`~spacegaits_ocp.records.hzd.HZDStart` (that
        Solution and the NLP's blocks); quadruped: a
        :class:`~spacegaits_ocp.records.quadruped.QuadrupedStart`.

    Raises
    ------
    InputError
        The directory is missing, has no ``solution.json`` (a folder written before
        schema_version 2), or holds a result of another model, method or sequence.
    """
    return _load(READERS[backend_for(problem).name])(result_dir, problem, source=source, key=key)


def write_result(result: SolveResult, out_dir, plots: bool | str = True) -> dict:
    """Write a solve's result directory; returns the summary.json content.  ``plots``: the
    figures (:data:`~spacegaits_ocp.records.common.PLOTS`: ``"default"`` / True the two each
    result directory keeps, ``"all"``, ``"none"`` / False)."""
    return _load(WRITERS[result.backend])(result, Path(out_dir), plots=plots)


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


__all__ = ["PLOTS", "READERS", "WRITERS", "outcome_line", "read_solution", "solve_and_write", "write_result"]
