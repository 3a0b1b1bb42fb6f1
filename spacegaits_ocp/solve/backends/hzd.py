"""Back end of the biped by hybrid zero dynamics (``model = "biped"``,
``transcription.method = "hzd"``).

The NLP is :class:`~spacegaits_ocp.transcription.hzd.BipedHZDOCP` (Bezier virtual
constraints, zero dynamics in closed form along theta, one fixed Chebyshev-Lobatto
quadrature: no mesh refinement); the solution is the independently integrated zero dynamics
(:mod:`spacegaits_ocp.solve.hzd_solution`); the checks are
:func:`~spacegaits_ocp.solve.checks.hzd.check_hzd_solution`.  With ``solver.compile =
"auto"`` the NLP is an MX graph over compiled kernels, otherwise expanded to SX.  A fixed-k
NLP is reused for another fixed k of the same problem (its bounds move,
:meth:`~spacegaits_ocp.transcription.hzd.BipedHZDOCP.retarget`).
"""

from __future__ import annotations

import numpy as np

from spacegaits_ocp.models.biped_hzd import build_biped_hzd
from spacegaits_ocp.solve.backends.biped import BipedBackend
from spacegaits_ocp.solve.checks.hzd import check_hzd_solution
from spacegaits_ocp.solve.hzd_solution import extract
from spacegaits_ocp.transcription.hzd import BipedHZDOCP, validate

#: Samples of a free-collocation step that an HZD guess is fitted to.
FIT_SAMPLES = 81


class BipedHZD(BipedBackend):
    """The biped's periodic step by hybrid zero dynamics."""

    name = "biped-hzd"

    def __init__(self):
        super().__init__()
        self._hzd: dict[int, object] = {}
        self._fixed: dict[tuple, BipedHZDOCP] = {}

    def hzd_model(self, degree: int):
        """The HZD Functions of Bezier degree ``degree`` (built once)."""
        if degree not in self._hzd:
            self._hzd[degree] = build_biped_hzd(self.model, degree)
        return self._hzd[degree]

    def validate(self, problem) -> None:
        validate(problem)

    def build(self, problem, mesh=None, cost=None) -> BipedHZDOCP:
        hzd = self.hzd_model(problem["transcription"]["bezier_degree"])
        key = (cost or problem.cost, problem["transcription"]["bezier_degree"])
        if problem["design"]["k_mode"] == "fixed":
            old = self._fixed.get(key)
            if old is not None and old.hzd is hzd and (old.problem is problem or old.retarget(problem)):
                return old
        ocp = BipedHZDOCP(problem, self.model, hzd, cost=cost)
        if problem["design"]["k_mode"] == "fixed":
            self._fixed[key] = ocp
        return ocp

    def expand(self, ocp) -> bool:
        return ocp.expand

    def warm_guess(self, ocp, solution):
        blocks = getattr(solution, "blocks", None)
        if blocks:
            return ocp.vector_from_blocks(blocks)
        # A free-collocation step: fit the Bezier polynomials to its actuated coordinates.
        t = np.linspace(0.0, solution.step_time, FIT_SAMPLES)
        X = solution.sample_states(t)
        keep = np.r_[True, np.diff(X[4]) > 1e-9]
        return ocp.guess_from_trajectory(X[4, keep], X[:4, keep], X[9, keep], solution.stiffness)

    def extract(self, ocp, res, info):
        return extract(ocp, res, info)

    def check(self, problem, solution):
        return check_hzd_solution(solution, problem)

    def max_refinements(self, problem) -> int:
        return 0


    def describe(self, solution, report):
        return (f"{solution.cost} = {solution.costs[solution.cost]:.6g}, k = {solution.stiffness:.1f} N/m, "
                f"delta_zero^2 = {solution.delta_zero_sq:.4f}, "
                + ("checks passed" if report.passed else "failed: " + ", ".join(report.failed())))

    def mesh_size(self, ocp) -> int:
        return ocp.n
