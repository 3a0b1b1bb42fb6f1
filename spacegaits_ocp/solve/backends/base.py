"""The protocol between the solve driver and a transcription back end.

A back end knows one kind of problem (a model family and a transcription method): how to
build its NLP on a mesh, which initial guesses to try, how to turn IPOPT's decision vector
into a solution with ``sample()``, which physical checks to run and how to refine the mesh.
The driver (:mod:`spacegaits_ocp.solve.driver`) owns everything that is the same for all of
them: the multistart (in parallel over worker processes), the warm-start cost, the presolve
ladder, the refinement loop, the design search and the report.

Notation
--------
mesh      the back end's description of a mesh: the biped's (N,) interval fractions of the
          step, the quadruped's {phase index: (N_j,) fractions}, or None where the back end
          has one fixed quadrature (HZD).
ocp       what :meth:`Backend.build` returns: an object with ``nlp``
          (:class:`~spacegaits_ocp.transcription.nlp.NLP`), ``problem`` and ``cost``.
w         a decision vector of ``ocp.nlp`` in physical units.
solution  what :meth:`Backend.extract` returns: it has ``cost`` (the minimised cost's name),
          ``costs`` {name: value}, ``design`` {name: value}, ``mesh_size``, ``solver``
          (:class:`~spacegaits_ocp.transcription.solution.SolverInfo`) and ``sample(t)``.
"""

from __future__ import annotations

import numpy as np

from spacegaits_ocp.solve.result import CheckReport
from spacegaits_ocp.transcription.nlp import WARM_OPTIONS, NLPResult

#: Name of the IPOPT solver for cold starts and for starts taken from a solution (a small
#: initial barrier: :data:`~spacegaits_ocp.transcription.nlp.WARM_OPTIONS`).
COLD, WARM = "default", "warm"


class Backend:
    """Base class of the back ends; subclasses override what differs.

    Attributes
    ----------
    name : str
        Registry name (``"biped-collocation"``, ``"biped-hzd"``, ``"quadruped"``).
    design_block : str
        Name of the NLP block of the stiffness k when it is free (the design search fixes it
        through that block's bounds).
    """

    name = ""
    design_block = "k"

    # ------------------------------------------------------------ building
    def validate(self, problem) -> None:
        """Raise :class:`~spacegaits_ocp.errors.InputError` for a problem this back end cannot
        build (checks beyond the schema's), before anything is solved or printed."""

    def build(self, problem, mesh=None, cost: str | None = None):
        """The NLP of ``problem`` on ``mesh`` (None: the file's initial mesh), minimising ``cost``
        (None: the problem's)."""
        raise NotImplementedError

    def search_mesh(self, problem):
        """The mesh of the design search's profile and joint solves (``search.intervals``; None:
        the file's)."""

    def mesh_ladder(self, problem) -> list:
        """Meshes solved before the file's own (coarse first; empty: start on the file's mesh)."""
        return []

    def initial_mesh(self, problem):
        """The file's own first mesh (None where the back end has a fixed quadrature)."""
        return

    def mesh_size(self, ocp) -> object:
        """What the history records of an NLP's mesh (intervals, or intervals per phase)."""
        return len(ocp.fractions)

    def ipopt_options(self, ocp, warm: bool) -> dict:
        """IPOPT options of the NLP's solvers (``warm``: starts taken from a solution)."""
        s = ocp.problem["solver"]
        opts = {"max_iter": s["max_iter"], "tol": s["tol"]}
        if warm:
            opts.update(WARM_OPTIONS)
        return opts

    def expand(self, ocp) -> bool:
        """Expand the NLP's MX graph to SX for IPOPT."""
        return bool(ocp.problem["solver"].get("expand", False))

    def ensure_solver(self, ocp, name: str) -> float:
        """Build the IPOPT solver ``name`` (:data:`COLD` or :data:`WARM`) of ``ocp`` unless it
        exists; returns the build time [s]."""
        if name in ocp.nlp._solvers:
            return 0.0
        return ocp.nlp.build_solver(self.ipopt_options(ocp, warm=name == WARM), expand=self.expand(ocp), name=name)

    # ------------------------------------------------------------ guesses
    def cold_guesses(self, ocp, starts: int, seed: int) -> list[np.ndarray]:
        """``starts`` decision vectors: the NLP's default guess shape, then seeded variations of it
        (``numpy.random.default_rng([seed, i])`` for guess i), each made a vector by
        :meth:`guess_of_shape`."""
        shapes = [ocp.default_shape()] + [ocp.random_shape(np.random.default_rng([seed, i]))
                                          for i in range(1, starts)]
        return [self.guess_of_shape(ocp, s) for s in shapes]

    def guess_of_shape(self, ocp, shape) -> np.ndarray:
        """The decision vector of a guess shape (the NLP's ``guess_from_shape``)."""
        return ocp.guess_from_shape(shape)

    def warm_guess(self, ocp, solution) -> np.ndarray:
        """A decision vector of ``ocp`` from a solution of a compatible problem (same model and
        phase sequence; any mesh, cost or design)."""
        raise NotImplementedError

    # ------------------------------------------------------------ results
    def extract(self, ocp, res: NLPResult, info) -> object:
        """The solution of an IPOPT result (``info``: :class:`~spacegaits_ocp.transcription.solution.SolverInfo`)."""
        raise NotImplementedError

    def check(self, problem, solution) -> CheckReport:
        """Every physical check of a solution."""
        raise NotImplementedError

    def refine(self, problem, solution, report: CheckReport):
        """A finer mesh where the checks need one, or None (nothing to refine, or the budget of
        ``checks.max_intervals`` is spent)."""
        return

    def needs_refinement(self, problem, report: CheckReport) -> bool:
        """Whether a failed check is one that a finer mesh can cure."""
        return not report.passed

    def max_refinements(self, problem) -> int:
        return int(problem["checks"].get("max_refinements", 0))

    def profile_costs(self, problem) -> tuple[str, ...]:
        """Costs whose chains run beside the design search's profile, in order, each optimum
        starting the next cost at the same design point (empty: the problem's cost alone)."""
        return ()

    def warm_start_cost(self, problem) -> str | None:
        """A cost to solve first, whose optimum starts this problem (None: start from the guesses)."""
        return None

    def point_details(self, solution) -> dict:
        """What the design search records of each profile point's gait beside its costs and
        design (e.g. the quadruped's mean torque per leg)."""
        return {}

    def describe(self, solution, report: CheckReport) -> str:
        """One progress line of a checked solution."""
        design = ", ".join(f"{k} = {v:.4g}" for k, v in solution.design.items())
        return (f"{solution.cost} = {solution.costs[solution.cost]:.6g}, {design}, "
                + ("checks passed" if report.passed else "failed: " + ", ".join(report.failed())))

    def history_entry(self, solution, res: NLPResult, report: CheckReport) -> dict:
        """The history row of one checked solve."""
        entry = {"mesh": solution.mesh_size, "cost": solution.cost,
                 "status": res.status, "iterations": res.iterations, "objective": res.f,
                 "wall_time_s": res.wall_time, "checks_passed": report.passed}
        if "reintegration" in report.checks:
            entry["reintegration_error"] = report.checks["reintegration"].value
        return entry
