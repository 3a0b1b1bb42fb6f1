"""Continuation: a chain of related solves, each started from its solved predecessor.

Two kinds of chain share the rules here (one start from the predecessor's optimum with
IPOPT's warm-start options, optional cold starts beside it, the better kept, the order fixed
by the caller so that a chain's result never depends on how many workers ran it):

- :func:`design_chain`: one NLP with a free design variable held at a sequence of values
  through its bounds (the design search's profile over the stiffness,
  :mod:`spacegaits_ocp.solve.search`); nothing is rebuilt between the points.
- :func:`problem_chain`: a sequence of problems (e.g. a parameter study along one axis); each
  is solved by the driver (:func:`~spacegaits_ocp.solve.driver.local_solve`) from the
  predecessor's solution and, when asked, from its own cold starts.

Notation
--------
values    the chain's points in order (a design value [N/m] or a problem).
point i   solved from the predecessor's optimum (i > 0) and from the cold starts of
          ``cold`` (all of the file's starts at the first point; the default guess or nothing
          at the others); the lowest IPOPT success is kept (else the least infeasible).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from spacegaits_ocp.solve.backends import backend_named
from spacegaits_ocp.solve.backends.base import COLD, WARM
from spacegaits_ocp.solve.driver import best_index, local_solve
from spacegaits_ocp.transcription.nlp import NLPResult
from spacegaits_ocp.transcription.solution import SolverInfo


@dataclass
class ChainPoint:
    """One solved point of a :func:`design_chain`.

    Attributes
    ----------
    value : float
        The design value held [its unit, e.g. N/m].
    result : NLPResult
        IPOPT's best result at this point (blocks stripped when it crossed a process boundary).
    source : str
        Which start won: ``"cold <i>"`` or ``"continuation"``.
    tried : list of dict
        Every start at this point: source, status, objective, iterations.
    """

    value: float
    result: NLPResult
    source: str
    tried: list = field(default_factory=list)

    @property
    def success(self) -> bool:
        return bool(self.result.success)

    @property
    def objective(self) -> float:
        return float(self.result.f)


def design_chain(backend_name: str, problem, mesh, block: str, values, cold_first: int, cold_rest: int,
                 seed: int, progress=None, label: str = "", pre_cost: str | None = None) -> list[ChainPoint]:
    """Hold ``block`` (a scalar design variable of the problem's NLP) at each of ``values`` in
    turn and solve, each point from the predecessor's optimum and from cold starts
    (``cold_first`` of the back end's guesses at the first point, ``cold_rest`` at the others).

    Parameters
    ----------
    backend_name : str
        The back end (:func:`~spacegaits_ocp.solve.backends.backend_named`); the chain runs in
        this process (a worker may run one chain).
    problem : Problem
        A problem whose ``block`` is a decision variable (e.g. ``design.k_mode = "free"``).
    mesh : object
        The back end's mesh of the chain (None: the file's).
    block : str
        Name of the NLP block held fixed (``"k"``).
    values : sequence of float
        The chain's points, in the order they are solved.
    cold_first, cold_rest : int
        Cold starts at the first and at every later point.
    seed : int
        Seed of the cold starts (the file's, so that the chain is deterministic).
    progress : callable, optional
        One line per point.
    label : str
        Prefix of the progress lines (e.g. ``"profile up"``).
    pre_cost : str, optional
        A cost (the problem's warm-start cost, e.g. J1 for J2) whose own chain runs alongside:
        at each point its optimum (from its predecessor and the cold starts) is one more start
        of the problem's cost, and the problem's own cold starts are used at the first point only.
    """
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    backend = backend_named(backend_name)
    ocp = backend.build(problem, mesh)
    pre = backend.build(problem, mesh, cost=pre_cost) if pre_cost else None
    lo0, hi0 = (b.copy() for b in (ocp.nlp.blocks[block].lb, ocp.nlp.blocks[block].ub))
    cold_all = backend.cold_guesses(ocp, max(cold_first, cold_rest, 1), seed)
    cold_pre = backend.cold_guesses(pre, max(cold_first, cold_rest, 1), seed) if pre else []
    for nlp_owner in (ocp, pre) if pre else (ocp,):
        for name in (COLD, WARM):
            backend.ensure_solver(nlp_owner, name)
    out: list[ChainPoint] = []
    pre_last = None
    for i, v in enumerate(values):
        n_cold = cold_first if i == 0 else cold_rest
        jobs = []
        if pre is not None:
            pre.nlp.set_bounds(block, v, v)
            pre_jobs = [(w, COLD) for w in cold_pre[:n_cold]]
            if pre_last is not None:
                pre_jobs.append((_with_value(pre, pre_last, block, v), WARM))
            pre_res = [pre.nlp.solve(w0, solver=name) for w0, name in pre_jobs]
            pre_last = pre_res[best_index(pre_res)]
            pre_last.blocks = pre.nlp.blocks
            sol = backend.extract(pre, pre_last, SolverInfo(pre_last.status, pre_last.success, pre_last.iterations,
                                                            pre_last.wall_time, pre_last.time_function_eval))
            jobs.append((f"from {pre_cost}", backend.warm_guess(ocp, sol), WARM))
            n_cold = cold_first if i == 0 else 0
        ocp.nlp.set_bounds(block, v, v)
        jobs += [(f"cold {j}", w, COLD) for j, w in enumerate(cold_all[:n_cold])]
        if out:
            jobs.append(("continuation", _with_value(ocp, out[-1].result, block, v), WARM))
        results = [ocp.nlp.solve(w0, solver=name) for _, w0, name in jobs]
        b = best_index(results)
        tried = [{"source": src, "status": r.status, "objective": r.f, "iterations": r.iterations}
                 for (src, _, _), r in zip(jobs, results)]
        res = results[b]
        res.blocks = {}
        out.append(ChainPoint(float(v), res, jobs[b][0], tried))
        if progress:
            progress(f"  {label} {block} = {v:.6g}: {res.status}, objective {res.f:.6g} ({jobs[b][0]})")
    ocp.nlp.set_bounds(block, lo0, hi0)
    if pre is not None:
        pre.nlp.set_bounds(block, lo0, hi0)
    return out


def _with_value(ocp, res: NLPResult, block: str, value: float) -> np.ndarray:
    """The decision vector of ``res`` with ``block`` set to ``value``."""
    w = np.array(res.w, float)
    b = ocp.nlp.blocks[block]
    w[b.offset:b.offset + b.size] = value
    return w


def problem_chain(problems, cold_starts: int | None = 1, progress=None, **solve_options) -> list:
    """Solve ``problems`` in order, each from the predecessor's solution (and from
    ``cold_starts`` of its own guesses; None: the file's ``solver.starts``), keeping the better;
    returns their :class:`~spacegaits_ocp.solve.result.SolveResult`\\ s.  ``solve_options`` go to
    :func:`~spacegaits_ocp.solve.driver.local_solve`."""
    out = []
    for prob in problems:
        prev = out[-1].solution if out else None
        cold = local_solve(prob, starts=cold_starts, progress=progress, **solve_options) \
            if (prev is None or cold_starts != 0) else None
        warm = local_solve(prob, starts=0, also_from=[prev], progress=progress, **solve_options) \
            if prev is not None else None
        out.append(better(cold, warm, prob.cost))
    return out


def better(a, b, cost: str):
    """The better of two solve results: a successful one before a failed one, then the lower cost."""
    cands = [r for r in (a, b) if r is not None]
    return min(cands, key=lambda r: (not r.success, float(r.solution.costs[cost])))
