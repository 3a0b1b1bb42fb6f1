"""Solve a problem file: multistart, mesh refinement, physical checks.

The first mesh is solved from ``starts`` initial guesses (the analytic default,
then seeded random variations), in parallel over ``workers`` processes; the best
IPOPT-feasible result is kept.  Its mesh is refined, warm-started from the
previous solution, until the re-integration error and the dense-grid path
violations are under the problem's tolerances (or the mesh budget is spent).
With ``solver.warm_start`` the first mesh is started from the optimum of another
cost of the same problem (:data:`AUTO_WARM_START`: J2 from J3 at fixed k, J2 and
J3 from J1 with k free), found by the multistart instead.  With
``transcription.presolve = P`` the multistart runs on P uniform intervals and its
best optimum is carried up a ladder of meshes about 2.5 times finer each
(:func:`presolve_ladder`), each warm-started from the last, to the file's mesh.
"""

from __future__ import annotations

import os
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from spacegaits_ocp.analysis.checks import CheckReport, check_solution
from spacegaits_ocp.models.biped import BipedModel, build_biped
from spacegaits_ocp.problem import Problem
from spacegaits_ocp.solution import Solution, SolverInfo
from spacegaits_ocp.transcription.biped_gait import PHASE, BipedGaitOCP
from spacegaits_ocp.transcription.mesh import refine
from spacegaits_ocp.transcription.nlp import WARM_OPTIONS, NLPResult


@dataclass
class SolveReport:
    """Outcome of :func:`solve_problem`.

    Attributes
    ----------
    problem : Problem
    solution : Solution
        The final gait (also when something failed: what was computed).
    checks : CheckReport
    success : bool
        IPOPT succeeded on the final mesh and every check passed.
    reason : str
        Empty on success, else IPOPT's status and / or the failed checks.
    history : list of dict
        One entry per solve: mesh size, status, iterations, cost, errors.
    starts : list of dict
        One entry per multistart guess on the first mesh.
    """

    problem: Problem
    solution: Solution
    checks: CheckReport
    success: bool
    reason: str
    history: list = field(default_factory=list)
    starts: list = field(default_factory=list)


def _log(progress, msg: str) -> None:
    if progress:
        progress(msg)


def default_progress(msg: str) -> None:
    sys.stderr.write(msg + "\n")
    sys.stderr.flush()


#: IPOPT options of every biped NLP (free collocation and HZD) on top of the problem's: MUMPS
#: with the AMD ordering.  Measured (benchmarks/biped.py, one start, whole pipeline, assembled
#: derivatives): J3 k = 0 20.2 s / 397 iterations with the default ordering against 2.7 s / 100
#: with AMD, J1 k free 6.8 s / 156 against 3.0 s / 104; per iteration its linear solves take
#: about half as long; on the HZD NLPs about 40 % less.
IPOPT_OPTIONS = {"mumps_pivot_order": 0}


#: The cost whose optimum starts a problem of each cost under ``solver.warm_start = "auto"``,
#: keyed by (cost, k free).  Measured with benchmarks/biped.py (one start):
#:
#: - J2 from cold starts takes hundreds of iterations and finds poor local optima.  At k = 0
#:   it starts from J3 (J2 = 0.04100 in 167 iterations; from J1 0.04286 in 184); with k free
#:   from J1 (0.00466 in 148; from J3 0.0247 in 225).
#: - J3 with k free, from the analytic guess, lands in one of several basins (J3 = 1.13 at
#:   k = 0, 0.17-0.21 or 0.019 at k = 2150-2330 N/m) as the mesh or the options change; from
#:   the J1 optimum (the spring-driven gait, J1 = 0.43) in the 0.019 one, 112 iterations.  At
#:   k = 0 the J1 optimum is the worse start (J3 = 1.141 in 216 iterations against 1.134 in 100).
AUTO_WARM_START = {("J2", False): "J3", ("J2", True): "J1", ("J3", True): "J1"}


def warm_start_cost(problem: Problem) -> str | None:
    """The cost solved first to start the problem's (None: start from the guesses), by
    ``solver.warm_start``: 'auto' (:data:`AUTO_WARM_START`), 'none', or a cost."""
    setting = problem["solver"]["warm_start"]
    if setting == "auto":
        pre = AUTO_WARM_START.get((problem.cost, problem["design"]["k_mode"] == "free"))
    else:
        pre = None if setting == "none" else setting
    return None if pre == problem.cost else pre


def ipopt_options(problem: Problem, warm: bool = False) -> dict:
    s = problem["solver"]
    opts = {"max_iter": s["max_iter"], "tol": s["tol"], **IPOPT_OPTIONS}
    if warm:
        opts.update(WARM_OPTIONS)
    return opts


def extract(ocp: BipedGaitOCP, res: NLPResult, info: SolverInfo) -> Solution:
    """The :class:`Solution` of an NLP result."""
    grid = ocp.grid
    Xc = res.block(f"{PHASE}.Xc")
    X0 = res.block(f"{PHASE}.X")
    if ocp.scheme.end_is_collocated:
        X = np.hstack([X0[:, :1], Xc[:, ocp.scheme.degree - 1 :: ocp.scheme.degree]])
    else:
        X = X0
    return Solution(
        problem=ocp.problem.name,
        cost=ocp.cost,
        model=ocp.model,
        params=ocp.params,
        scheme=ocp.scheme,
        fractions=grid.fractions.copy(),
        step_time=float(res.block("T")[0, 0]),
        stiffness=ocp.stiffness(res),
        X=X,
        Xc=Xc,
        U=res.block(f"{PHASE}.U"),
        impulse=res.block("impact.impulse").ravel(),
        dqe_plus=res.block("impact.dqe_plus").ravel(),
        costs=ocp.evaluate_costs(res.w),
        solver=info,
    )


# ----------------------------------------------------------------- multistart
_WORKER: dict = {}


@dataclass
class MultistartResult:
    """The best of several solves of one mesh.

    Attributes
    ----------
    ocp : BipedGaitOCP
        The NLP they solved (built in this process).
    best : NLPResult
        The lowest-objective IPOPT success (or, when none succeeded, the least infeasible).
    best_index : int
        Which guess it came from.
    results : list of NLPResult
        Every start, in guess order.
    build_time : float
        NLP and solver construction in this process [s].
    """

    ocp: BipedGaitOCP
    best: NLPResult
    best_index: int
    results: list
    build_time: float

    @property
    def iterations(self) -> int:
        return sum(r.iterations for r in self.results)

    @property
    def wall_time(self) -> float:
        return sum(r.wall_time for r in self.results)

    @property
    def time_function_eval(self) -> float:
        return sum(r.time_function_eval for r in self.results)

    def log(self) -> list[dict]:
        return [{"start": i, "status": r.status, "success": r.success, "objective": r.f,
                 "iterations": r.iterations, "wall_time_s": r.wall_time} for i, r in enumerate(self.results)]


def _build_solvers(problem: Problem, ocp: BipedGaitOCP, names: set[str]) -> float:
    """The solvers of the NLP that the guesses use: ``default`` (cold start) and / or ``warm``
    (small initial barrier); returns the build time [s] (about 0.6 s each)."""
    expand = problem["solver"]["expand"]
    return sum(ocp.nlp.build_solver(ipopt_options(problem, warm=name == "warm"), expand=expand, name=name)
               for name in sorted(names))


def _worker_init(problem: Problem, fractions: np.ndarray, cost: str | None, names: set[str]) -> None:
    ocp = BipedGaitOCP(problem, build_biped(), fractions, cost=cost)
    _build_solvers(problem, ocp, names)
    _WORKER["ocp"] = ocp


def _worker_solve(job: tuple[np.ndarray, str]) -> NLPResult:
    w0, solver = job
    res = _WORKER["ocp"].nlp.solve(w0, solver=solver)
    res.blocks = {}  # the caller's NLP has the same blocks; MX symbols stay in their process
    return res


def _guesses(ocp: BipedGaitOCP, starts: int, seed: int, warm: Solution | None,
             also_from: list[Solution]) -> list[tuple[np.ndarray, str]]:
    """(guess, solver) pairs.  Guess 0: the warm-start solution or the analytic default;
    then ``starts - 1`` seeded random variations; then one guess per solution of
    ``also_from``.  Guesses taken from solutions use the warm-start solver: a default
    initial barrier would first pull them far from the solution they came from."""
    out = []
    if warm is not None:
        out.append((ocp.guess_from_solution(warm), "warm"))
    else:
        out.append((ocp.guess_from_shape(ocp.default_shape()), "default"))
    for i in range(1, starts):
        rng = np.random.default_rng([seed, i])
        out.append((ocp.guess_from_shape(ocp.random_shape(rng)), "default"))
    out += [(ocp.guess_from_solution(s), "warm") for s in also_from]
    return out


def multistart(problem: Problem, model: BipedModel, fractions: np.ndarray, starts: int, workers: int,
               seed: int, warm: Solution | None = None, cost: str | None = None, progress=None,
               also_from: list[Solution] = ()) -> MultistartResult:
    """Solve the first mesh from several guesses (in ``workers`` processes when > 1)."""
    ocp = BipedGaitOCP(problem, model, fractions, cost=cost)
    guesses = _guesses(ocp, starts, seed, warm, list(also_from))
    names = {solver for _, solver in guesses}
    build = _build_solvers(problem, ocp, names)
    results: list[NLPResult] = []

    def report(res: NLPResult) -> None:
        res.blocks = ocp.nlp.blocks
        results.append(res)
        _log(progress, f"  start {len(results)}/{len(guesses)}: {res.status}, objective {res.f:.6g}, "
             f"{res.iterations} iterations, {res.wall_time:.1f} s")

    if workers > 1 and len(guesses) > 1:
        with ProcessPoolExecutor(max_workers=min(workers, len(guesses)), initializer=_worker_init,
                                 initargs=(problem, fractions, cost, names)) as pool:
            for res in pool.map(_worker_solve, guesses):
                report(res)
    else:
        for w0, solver in guesses:
            report(ocp.nlp.solve(w0, solver=solver))
    ok = [i for i, r in enumerate(results) if r.success]
    best = min(ok, key=lambda i: results[i].f) if ok else min(
        range(len(results)), key=lambda i: (results[i].max_violation, results[i].f))
    return MultistartResult(ocp=ocp, best=results[best], best_index=best, results=results, build_time=build)


# ------------------------------------------------------------------ the solve
#: Ratio of consecutive meshes of the presolve ladder.
LADDER_RATIO = 2.5


def presolve_ladder(presolve: int, intervals: int) -> list[int]:
    """Uniform mesh sizes solved before the file's ``intervals``: ``presolve``, then about
    :data:`LADDER_RATIO` times more each, all below ``intervals`` (empty when presolve is 0).

    >>> presolve_ladder(6, 30)
    [6, 15]
    """
    levels = []
    n = presolve
    while 0 < n < intervals:
        levels.append(n)
        n = max(n + 1, round(n * LADDER_RATIO))
    return levels


def uniform(n: int) -> np.ndarray:
    """(n,) fractions of n equal intervals."""
    return np.full(n, 1.0 / n)


def warm_solve(problem: Problem, model: BipedModel, fractions: np.ndarray, sol: Solution,
               cost: str | None = None) -> tuple[BipedGaitOCP, NLPResult, float]:
    """Build the NLP on ``fractions`` and solve it from ``sol`` with the warm-start options;
    returns the NLP, its result and the build time [s]."""
    ocp = BipedGaitOCP(problem, model, fractions, cost=cost)
    build = ocp.nlp.build_solver(ipopt_options(problem, warm=True), expand=problem["solver"]["expand"],
                                 name="warm")
    return ocp, ocp.nlp.solve(ocp.guess_from_solution(sol), solver="warm"), build


def _solution(ocp: BipedGaitOCP, res: NLPResult) -> Solution:
    return extract(ocp, res, SolverInfo(res.status, res.success, res.iterations, res.wall_time,
                                        res.time_function_eval))


def multistart_ladder(problem: Problem, model: BipedModel, starts: int, workers: int, seed: int,
                      tally: _Tally, history: list, cost: str | None = None, progress=None,
                      also_from: list[Solution] = ()) -> tuple[MultistartResult, BipedGaitOCP, NLPResult]:
    """The multistart on the first mesh of :func:`presolve_ladder` (the file's mesh when there is
    none), its best optimum carried up the ladder to the file's mesh.

    Returns the multistart, and the NLP and result on the file's mesh.
    """
    N0 = problem["transcription"]["intervals"]
    levels = presolve_ladder(problem["transcription"]["presolve"], N0) + [N0]
    cost = cost or problem.cost
    ms = multistart(problem, model, uniform(levels[0]), starts, workers, seed, cost=cost, progress=progress,
                    also_from=also_from)
    tally.add(ms)
    ocp, res = ms.ocp, ms.best
    for n in levels[1:]:
        history.append({"mesh": ocp.grid.N, "cost": cost, "status": res.status, "iterations": res.iterations,
                        "objective": res.f, "role": "presolve"})
        _log(progress, f"  presolve on {ocp.grid.N} intervals: {res.status}, {cost} = {res.f:.6g}; "
             f"warm start on {n}")
        ocp, res, build = warm_solve(problem, model, uniform(n), _solution(ocp, res), cost=cost)
        tally.add(res, build)
    return ms, ocp, res


@dataclass
class _Tally:
    """Build time, IPOPT wall and function-evaluation time and iterations of all solves."""

    build: float = 0.0
    wall: float = 0.0
    fun: float = 0.0
    iterations: int = 0

    def add(self, res: NLPResult | MultistartResult, build: float = 0.0) -> None:
        """Count one solve, or every start of a multistart (and its build time)."""
        if isinstance(res, MultistartResult):
            build += res.build_time
        self.build += build
        self.wall += res.wall_time
        self.fun += res.time_function_eval
        self.iterations += res.iterations


def solve_problem(problem: Problem, starts: int | None = None, workers: int | None = None,
                  seed: int | None = None, model: BipedModel | None = None, warm: Solution | None = None,
                  also_from: list[Solution] = (), progress=default_progress) -> SolveReport:
    """Solve a biped problem: multistart, refinement and checks.

    Parameters
    ----------
    problem : Problem
    starts, seed : int, optional
        Override the file's ``solver.starts`` / ``solver.seed``.
    workers : int, optional
        Processes for the multistart (default: as many as starts, at most the CPU count).
    model : BipedModel, optional
        Reuse built model Functions.
    warm : Solution, optional
        Start the first mesh from this solution (instead of the analytic guess).
    also_from : list of Solution
        Further guesses (e.g. the k = 0 optimum for a k-free problem, so that the free
        optimum is never costlier than the fixed one).
    progress : callable or None
        Receives one line per step.
    """
    if problem.model != "biped" or problem["transcription"]["method"] != "collocation":
        raise ValueError(f"solve_problem solves biped free-collocation problems, not {problem.model} / "
                         f"{problem['transcription']['method']} (see commands.solve.BACKENDS)")
    model = model or build_biped()
    s = problem["solver"]
    starts = s["starts"] if starts is None else starts
    seed = s["seed"] if seed is None else seed
    workers = min(starts + len(also_from), os.cpu_count() or 1) if workers is None else workers
    chk = problem["checks"]
    N0 = problem["transcription"]["intervals"]
    history: list[dict] = []
    tally = _Tally()
    # The presolve ladder serves the cold multistart (J2's J3 warm start included), not a
    # caller's warm start.
    ladder = presolve_ladder(problem["transcription"]["presolve"], N0) if warm is None else []

    pre = warm_start_cost(problem)
    if warm is None and pre is not None:
        # Run the multistart on that cost and start this one from its best optimum.
        _log(progress, f"{problem.name}: warm start, solving {pre} first ({starts} start(s))")
        _, ocp0, res0 = multistart_ladder(problem, model, starts, workers, seed, tally, history, cost=pre,
                                          progress=progress, also_from=also_from)
        history.append({"mesh": N0, "cost": pre, "status": res0.status, "iterations": res0.iterations,
                        "objective": res0.f, "role": "warm start"})
        warm = _solution(ocp0, res0)
        starts = 1
    _log(progress, f"{problem.name}: {problem.cost}, k {problem['design']['k_mode']}, "
         f"{starts} start(s) on {ladder[0] if ladder and warm is None else N0} intervals")
    if warm is None:
        ms, ocp, res = multistart_ladder(problem, model, starts, workers, seed, tally, history,
                                         progress=progress, also_from=also_from)
    else:
        ms = multistart(problem, model, uniform(N0), starts, workers, seed, warm=warm, progress=progress,
                        also_from=also_from)
        tally.add(ms)
        ocp, res = ms.ocp, ms.best
    meshes = ladder + [N0]
    start_index = ms.best_index

    def info():
        return SolverInfo(res.status, res.success, tally.iterations, tally.wall, tally.fun, tally.build,
                          list(meshes), starts, start_index)

    sol = extract(ocp, res, info())
    report = check_solution(sol, chk, problem["gait"]["clearance"])
    history.append(_history_entry(sol, res, report))
    _log(progress, _describe(sol, res, report))
    for _ in range(chk["max_refinements"]):
        if report.passed or not res.success:
            break
        new = refine(sol.fractions, report.reint.local_error, report.interval_violation,
                     ocp.scheme.degree, chk["state_tolerance"], chk["force_tolerance"], chk["max_intervals"],
                     global_error=report.reint.global_error)
        if new is None:
            _log(progress, "  mesh budget (checks.max_intervals) spent")
            break
        ocp, res, build = warm_solve(problem, model, new, sol)
        tally.add(res, build)
        meshes.append(len(new))
        sol = extract(ocp, res, info())
        report = check_solution(sol, chk, problem["gait"]["clearance"])
        history.append(_history_entry(sol, res, report))
        _log(progress, _describe(sol, res, report))
    sol.solver = info()
    reason = failure_reason(res, report)
    return SolveReport(problem=problem, solution=sol, checks=report, success=not reason,
                       reason=reason, history=history, starts=ms.log())


def failure_reason(res: NLPResult, report: CheckReport) -> str:
    """Empty when IPOPT succeeded and every check passed, else IPOPT's status and / or the
    failed checks with their values and tolerances."""
    reasons = []
    if not res.success:
        reasons.append(f"IPOPT: {res.status}")
    failed = report.failed()
    if failed:
        reasons.append("failed checks: " + ", ".join(
            f"{n} ({report.checks[n].value:.3g} > {report.checks[n].tolerance:.3g})" for n in failed))
    return "; ".join(reasons)


def _history_entry(sol: Solution, res: NLPResult, report: CheckReport) -> dict:
    return {
        "mesh": sol.N,
        "cost": sol.cost,
        "status": res.status,
        "iterations": res.iterations,
        "objective": res.f,
        "wall_time_s": res.wall_time,
        "reintegration_error": report.checks["reintegration"].value,
        "max_dense_violation": float(report.interval_violation.max()),
        "checks_passed": report.passed,
    }


def _describe(sol: Solution, res: NLPResult, report: CheckReport) -> str:
    return (f"  mesh {sol.N}: {res.status}, {sol.cost} = {sol.costs[sol.cost]:.6g}, k = {sol.stiffness:.1f} N/m, "
            f"re-integration error {report.checks['reintegration'].value:.2e}, "
            f"dense violation {report.interval_violation.max():.2e}, "
            + ("checks passed" if report.passed else "failed: " + ", ".join(report.failed())))

