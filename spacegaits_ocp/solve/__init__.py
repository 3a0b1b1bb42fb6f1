"""Solve a problem: the one driver over every back end.

:func:`solve` is what ``spacegaits solve`` runs: the local multistart, the presolve ladder,
mesh refinement and the physical checks (:mod:`.driver`) for any back end registered in
:mod:`.backends`, and returns a :class:`~.result.SolveResult`.
"""

from __future__ import annotations

from spacegaits_ocp.solve.backends import BACKENDS, backend_for, backend_named
from spacegaits_ocp.solve.driver import default_progress, local_solve
from spacegaits_ocp.solve.result import Check, CheckReport, SolveResult, failure_reason
from spacegaits_ocp.solve.search import search_solve, searches


def solve(problem, starts: int | None = None, workers: int | None = None, seed: int | None = None, warm=None,
          also_from=(), progress=default_progress) -> SolveResult:
    """Solve ``problem``: with a free k and ``search.method = "profile"`` (the default) by the
    design search (:func:`~.search.search_solve`; ``also_from`` solutions start further joint
    solves), otherwise, or when the caller gives a ``warm`` start, by the local multistart
    (:func:`~.driver.local_solve`, which documents the parameters)."""
    if warm is None and searches(problem):
        return search_solve(problem, starts=starts, workers=workers, seed=seed, also_from=also_from,
                            progress=progress)
    return local_solve(problem, starts=starts, workers=workers, seed=seed, warm=warm, also_from=also_from,
                       progress=progress)


__all__ = ["BACKENDS", "Check", "CheckReport", "SolveResult", "backend_for", "backend_named", "default_progress",
           "failure_reason", "local_solve", "search_solve", "solve"]
