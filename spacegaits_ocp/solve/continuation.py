"""Continuation: a chain of related solves, each started from its solved predecessor.

Two kinds of chain share the rules here (one start from the predecessor's optimum with
IPOPT's warm-start options, optional cold starts beside it, the better kept, the order fixed
by the caller so that a chain's result never depends on how many workers ran it):

- :func:`design_chain`: one NLP with a free design variable held at a sequence of values
  through its bounds (the design search's profile over the stiffness,
  :mod:`spacegaits_ocp.solve.search`); nothing is rebuilt between the points.
- :func:`problem_chain`: a sequence of problems (e.g. a parameter study along one axis,
  :mod:`spacegaits_ocp.experiments.sweep`); each is solved by the driver
  (:func:`~spacegaits_ocp.solve.driver.local_solve`) from the predecessor's solution and, when
  asked, from its own cold starts.

:func:`outward_order` and :func:`nearest_value` order a chain that starts where a good
solution is known (e.g. the grid stiffness nearest a joint optimum) and walks outwards on both
sides; the studies of :mod:`spacegaits_ocp.experiments.studies` solve their grids so.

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
                 seed: int, progress=None, label: str = "", pre_costs: tuple[str, ...] = ()) -> list[ChainPoint]:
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
    pre_costs : tuple of str
        Costs whose own chains run alongside, in order (e.g. J1 then J3 for J2, the warm starts
        that lead J2 to its good gaits): at each point the first is solved from its predecessor
        and the cold starts, each next one also from the previous one's optimum there, and the
        problem's cost also from the last one's; the problem's own cold starts are then used at
        the first point only.
    """
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    backend = backend_named(backend_name)
    ocps = [backend.build(problem, mesh, cost=c) for c in pre_costs] + [backend.build(problem, mesh)]
    lo0, hi0 = (b.copy() for b in (ocps[-1].nlp.blocks[block].lb, ocps[-1].nlp.blocks[block].ub))
    n_cold = max(cold_first, cold_rest, 1)
    colds = [backend.cold_guesses(ocp, n_cold, seed) for ocp in ocps]
    for ocp in ocps:
        for name in (COLD, WARM):
            backend.ensure_solver(ocp, name)
    chains: list[list[ChainPoint]] = [[] for _ in ocps]
    for i, v in enumerate(values):
        previous = None  # the optimum of the chain before this one at this point
        for c, (ocp, cold) in enumerate(zip(ocps, colds)):
            ocp.nlp.set_bounds(block, v, v)
            cost = pre_costs[c] if c < len(pre_costs) else ocp.cost
            n = cold_first if i == 0 else (cold_rest if c == 0 else 0)
            jobs = [(f"cold {j}", w, COLD) for j, w in enumerate(cold[:n])]
            if previous is not None:
                jobs.append((f"from {previous[0]}", backend.warm_guess(ocp, previous[1]), WARM))
            if chains[c]:
                jobs.append(("continuation", _with_value(ocp, chains[c][-1].result, block, v), WARM))
            results = [ocp.nlp.solve(w0, solver=name) for _, w0, name in jobs]
            b = best_index(results)
            res = results[b]
            res.blocks = ocp.nlp.blocks
            tried = [{"source": src, "cost": cost, "status": r.status, "objective": r.f, "iterations": r.iterations}
                     for (src, _, _), r in zip(jobs, results)]
            if c + 1 < len(ocps):
                previous = (cost, backend.extract(ocp, res, SolverInfo(res.status, res.success, res.iterations,
                                                                      res.wall_time, res.time_function_eval)))
            chains[c].append(ChainPoint(float(v), res, jobs[b][0], tried))
        point = chains[-1][-1]
        point.tried = [t for ch in chains for t in ch[-1].tried]
        if progress:
            progress(f"  {label} {block} = {v:.6g}: {point.result.status}, objective {point.result.f:.6g} "
                     f"({point.source})")
    for ocp in ocps:
        ocp.nlp.set_bounds(block, lo0, hi0)
    for point in chains[-1]:
        point.result.blocks = {}
    return chains[-1]


def _with_value(ocp, res: NLPResult, block: str, value: float) -> np.ndarray:
    """The decision vector of ``res`` with ``block`` set to ``value``."""
    w = np.array(res.w, float)
    b = ocp.nlp.blocks[block]
    w[b.offset:b.offset + b.size] = value
    return w


@dataclass
class ProblemStep:
    """One solved point of a :func:`problem_chain`.

    Attributes
    ----------
    result : SolveResult
        The better of the point's solves.
    source : str
        Which start won: ``"continuation"`` (the predecessor's solution) or ``"cold <i>"``
        (guess ``i`` of the point's own multistart).
    iterations : int
        IPOPT iterations of every solve at this point (the kept one and the other) [-].
    """

    result: object
    source: str
    iterations: int


def problem_chain(problems, cold_first: int | None = 1, cold_rest: int | None = 1, progress=None, start=None,
                  start_of=None, done=None, rescue: bool = False, **solve_options) -> list[ProblemStep]:
    """Solve ``problems`` in order, each from the predecessor's solution and from its own cold
    starts, keeping the better (:func:`better`).

    Parameters
    ----------
    problems : sequence of Problem
        The chain's points, in the order they are solved.
    cold_first, cold_rest : int or None
        Cold starts (None: the file's ``solver.starts``) of a point without a predecessor and of
        every other point (0: from the predecessor alone).  A cold solve is the one
        ``spacegaits solve`` runs (:func:`~spacegaits_ocp.solve.solve`: the design search for a
        k-free problem); the start from the predecessor is solved by
        :func:`~spacegaits_ocp.solve.driver.local_solve` from it alone, as its ``warm`` start
        (on the file's mesh with IPOPT's warm-start options, then refined and checked).
    progress : callable, optional
        The solves' progress lines.
    start : solution, optional
        A start for the first problem (e.g. a stored predecessor's solution read back from its
        result directory): the first point is then solved as a later one.
    start_of : callable, optional
        ``start_of(i, step, problem)``: the start of ``problem`` (point ``i + 1``) from point
        ``i``'s :class:`ProblemStep` (default: its solution; e.g. the solution read back from
        the result directory just written, so that a chain resumed from disk starts every point
        exactly as the uninterrupted one).
    done : callable, optional
        ``done(i, step)``, called when point ``i`` is solved (before ``start_of``).
    rescue : bool
        A point whose start from the predecessor fails (IPOPT or the checks) and that had no
        cold solve (``cold_rest = 0``) is solved from ``cold_first`` cold starts as well, the
        better kept: one failed point (e.g. an infeasible first point) does not fail the rest
        of the chain, and a chain that succeeds pays nothing for it.
    solve_options
        Further options of both solves (``seed``, ``workers``).
    """
    from spacegaits_ocp.solve import solve  # the package's dispatcher (it imports this module)

    out: list[ProblemStep] = []
    prev = start
    for i, prob in enumerate(problems):
        n_cold = cold_first if prev is None else cold_rest
        cold = solve(prob, starts=n_cold, progress=progress, **solve_options) \
            if (prev is None or n_cold != 0) else None
        # the predecessor as the warm start on the file's mesh: no presolve ladder, no warm-start
        # cost (which would first pull the predecessor's optimum towards another cost's)
        warm = local_solve(prob, starts=0, warm=prev, progress=progress, **solve_options) \
            if prev is not None else None
        if rescue and cold is None and warm is not None and not warm.success:
            cold = solve(prob, starts=cold_first, progress=progress, **solve_options)
        kept = better(cold, warm, prob.cost)
        source = "continuation" if kept is warm else f"cold {kept.solution.solver.start_index}"
        step = ProblemStep(kept, source, sum(r.solution.solver.iterations for r in (cold, warm) if r is not None))
        out.append(step)
        if done is not None:
            done(i, step)
        if i + 1 < len(problems):
            prev = start_of(i, step, problems[i + 1]) if start_of is not None else kept.solution
    return out


def better(a, b, cost: str):
    """The better of two solve results: a successful one before a failed one, then the lower cost."""
    cands = [r for r in (a, b) if r is not None]
    return min(cands, key=lambda r: (not r.success, float(r.solution.costs[cost])))


def nearest_value(values, target: float | None) -> float:
    """The value of ``values`` nearest to ``target`` (without a target: the middle one of the
    sorted values, the upper of the two middle ones for an even count); the anchor of an
    :func:`outward_order`.

    Parameters
    ----------
    values : sequence of float
        The chain's points [their unit, e.g. N/m], in any order.
    target : float or None
        Where a good solution is known [same unit].
    """
    grid = np.sort(np.asarray(values, dtype=float))
    if target is None:
        return float(grid[len(grid) // 2])
    return float(grid[int(np.argmin(np.abs(grid - target)))])


def outward_order(values, anchor: float) -> list[tuple[float, float | None]]:
    """``(value, predecessor)`` pairs of a chain from ``anchor`` outwards: the anchor first
    (predecessor None), then the values above it in increasing order and those below it in
    decreasing order, each after the neighbour towards the anchor that it starts from.

    Parameters
    ----------
    values : sequence of float
        The chain's points (any order; ``anchor`` must be one of them).
    anchor : float
        The first point (e.g. :func:`nearest_value` of a known optimum).
    """
    grid = sorted(float(v) for v in values)
    i = grid.index(float(anchor))
    order: list[tuple[float, float | None]] = [(grid[i], None)]
    order += [(grid[j], grid[j - 1]) for j in range(i + 1, len(grid))]
    order += [(grid[j], grid[j + 1]) for j in range(i - 1, -1, -1)]
    return order
