"""Back end of the biped by free direct collocation (``model = "biped"``,
``transcription.method = "collocation"``).

The NLP is :class:`~spacegaits_ocp.transcription.biped_gait.BipedGaitOCP` on a mesh of
interval fractions of the step; the guesses are its analytic symmetric step and seeded
variations; the checks are :func:`~spacegaits_ocp.solve.checks.biped.check_solution`; the
mesh is refined where the re-integration's local error or a dense-grid violation is too
large (:func:`~spacegaits_ocp.transcription.mesh.refine`).  With ``solver.warm_start`` a
J2 / J3 problem starts from the optimum of another cost (:data:`AUTO_WARM_START`); with
``transcription.presolve = P`` the multistart runs on P intervals first
(:func:`presolve_ladder`).
"""

from __future__ import annotations

import numpy as np

from spacegaits_ocp.models.biped import build_biped
from spacegaits_ocp.solve.backends.base import Backend
from spacegaits_ocp.solve.checks.biped import check_solution
from spacegaits_ocp.solve.result import CheckReport
from spacegaits_ocp.transcription.biped_gait import PHASE, BipedGaitOCP
from spacegaits_ocp.transcription.kernels import cache_dir
from spacegaits_ocp.transcription.mesh import refine
from spacegaits_ocp.transcription.nlp import NLPResult
from spacegaits_ocp.transcription.solution import Solution

#: IPOPT options of every biped NLP (free collocation and HZD) on top of the problem's: MUMPS
#: with the AMD ordering (about half the time per linear solve on the biped NLPs, and far
#: fewer iterations on J3 at k = 0; benchmarks/biped.py measures it).
IPOPT_OPTIONS = {"mumps_pivot_order": 0}

#: The cost whose optimum starts a problem of each cost under ``solver.warm_start = "auto"``,
#: keyed by (cost, k free): J2 from cold starts takes hundreds of iterations and finds poor
#: local optima, so at k = 0 it starts from J3 and with k free from J1; J3 with k free starts
#: from the J1 optimum (the spring-driven gait).  benchmarks/biped.py measures the choice.
AUTO_WARM_START = {("J2", False): "J3", ("J2", True): "J1", ("J3", True): "J1"}

#: The chains that run beside the design search's profile of each cost, in order, each
#: optimum starting the next cost at the same k: J3 from the spring-driven J1 gait, J2 from
#: J3 (the fixed-k warm start of J2); the HZD back end uses the same.
PROFILE_COSTS = {"J1": (), "J2": ("J1", "J3"), "J3": ("J1",)}
#: Ratio of consecutive meshes of the presolve ladder.
LADDER_RATIO = 2.5


def warm_start_cost(problem) -> str | None:
    """The cost solved first to start the problem's (None: start from the guesses), by
    ``solver.warm_start``: 'auto' (:data:`AUTO_WARM_START`), 'none', or a cost."""
    setting = problem["solver"]["warm_start"]
    if setting == "auto":
        pre = AUTO_WARM_START.get((problem.cost, problem["design"]["k_mode"] == "free"))
    else:
        pre = None if setting == "none" else setting
    return None if pre == problem.cost else pre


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


def extract(ocp: BipedGaitOCP, res: NLPResult, info) -> Solution:
    """The :class:`~spacegaits_ocp.transcription.solution.Solution` of an NLP result."""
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


class BipedBackend(Backend):
    """What the biped's two back ends share: the model Functions (built once per back end), the
    IPOPT options and the chains beside the design search's profile."""

    def __init__(self):
        self._model = None

    @property
    def model(self):
        """The biped's CasADi Functions, once per back end (kept serialized in the kernel cache
        directory between processes: :func:`~spacegaits_ocp.models.biped.build_biped`)."""
        if self._model is None:
            self._model = build_biped(cache_dir())
        return self._model

    def ipopt_options(self, ocp, warm):
        return {**super().ipopt_options(ocp, warm), **IPOPT_OPTIONS}

    def profile_costs(self, problem):
        return PROFILE_COSTS[problem.cost]


class BipedCollocation(BipedBackend):
    """The biped's periodic step by free direct collocation."""

    name = "biped-collocation"

    def build(self, problem, mesh=None, cost=None) -> BipedGaitOCP:
        mesh = self.initial_mesh(problem) if mesh is None else mesh
        return BipedGaitOCP(problem, self.model, mesh, cost=cost)

    def initial_mesh(self, problem) -> np.ndarray:
        return uniform(problem["transcription"]["intervals"])

    def search_mesh(self, problem) -> np.ndarray:
        """``search.intervals`` uniform intervals (0: the file's first mesh)."""
        n = problem["search"]["intervals"]
        return uniform(n) if n else self.initial_mesh(problem)

    def mesh_ladder(self, problem) -> list[np.ndarray]:
        tr = problem["transcription"]
        return [uniform(n) for n in presolve_ladder(tr["presolve"], tr["intervals"])]

    def warm_guess(self, ocp, solution):
        return ocp.guess_from_solution(solution)

    def extract(self, ocp, res, info):
        return extract(ocp, res, info)

    def check(self, problem, solution) -> CheckReport:
        gait, act = problem["gait"], problem["actuators"]
        limits = np.array([act["torque_max"]] * 2 + [act["force_max"]] * 2)
        return check_solution(solution, problem["checks"], gait["clearance"], gait["clearance_height"], limits)

    def refine(self, problem, solution, report):
        chk = problem["checks"]
        reint = report.refinement["reintegration"]
        return refine(solution.fractions, reint.local_error, report.refinement["interval_violation"],
                      solution.scheme.degree, chk["state_tolerance"], chk["force_tolerance"], chk["max_intervals"],
                      global_error=reint.global_error)

    def warm_start_cost(self, problem):
        return warm_start_cost(problem)


    def describe(self, solution, report):
        chk = report.checks
        return (f"mesh {solution.N}: {solution.cost} = {solution.costs[solution.cost]:.6g}, "
                f"k = {solution.stiffness:.1f} N/m, re-integration error {chk['reintegration'].value:.2e}, "
                f"dense violation {report.refinement['interval_violation'].max():.2e}, "
                + ("checks passed" if report.passed else "failed: " + ", ".join(report.failed())))

    def history_entry(self, solution, res, report):
        entry = super().history_entry(solution, res, report)
        entry["max_dense_violation"] = float(report.refinement["interval_violation"].max())
        return entry
