"""What a solve returns: physical checks, the check report and the one result type.

Every back end (biped free collocation, biped HZD, quadruped) reports its checks as
:class:`Check` objects in one :class:`CheckReport` and its outcome as a
:class:`SolveResult`, whose ``solution`` has ``sample(t)`` (a trajectory table) whatever
the model.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Check:
    """One physical check.

    Attributes
    ----------
    name : str
    value : float
        The measured quantity (an error or a violation; smaller is better).
    tolerance : float
    unit : str
        What ``value`` measures and in which unit.
    note : str
        How it was measured, where that is not obvious from the name.
    """

    name: str
    value: float
    tolerance: float
    unit: str = "-"
    note: str = ""

    @property
    def passed(self) -> bool:
        return bool(np.isfinite(self.value) and self.value <= self.tolerance)

    def to_dict(self) -> dict:
        out = {"value": float(self.value), "tolerance": float(self.tolerance), "unit": self.unit,
               "passed": self.passed}
        if self.note:
            out["note"] = self.note
        return out


@dataclass
class CheckReport:
    """All checks of a solution, and what the back end's mesh refinement needs.

    Attributes
    ----------
    checks : dict
        name -> :class:`Check`, in the order they were run.
    refinement : object
        Back-end data for :meth:`~spacegaits_ocp.solve.backends.base.Backend.refine` (the biped's
        re-integration and per-interval violations, the quadruped's per-phase local errors);
        None where the back end does not refine.
    details : dict
        Further per-phase or per-interval values written to summary.json (e.g. the quadruped's
        ``checks_per_phase``).
    """

    checks: dict
    refinement: object = None
    details: dict = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks.values())

    def failed(self) -> list[str]:
        return [n for n, c in self.checks.items() if not c.passed]

    def to_dict(self) -> dict:
        return {n: c.to_dict() for n, c in self.checks.items()}


def failure_reason(ipopt_success: bool, status: str, report: CheckReport | None) -> str:
    """Empty when IPOPT succeeded and every check passed, else IPOPT's status and / or the
    failed checks with their values and tolerances."""
    reasons = []
    if not ipopt_success:
        reasons.append(f"IPOPT: {status}")
    failed = report.failed() if report is not None else []
    if failed:
        reasons.append("failed checks: " + ", ".join(
            f"{n} ({report.checks[n].value:.3g} > {report.checks[n].tolerance:.3g})" for n in failed))
    return "; ".join(reasons)


@dataclass
class SolveResult:
    """The outcome of :func:`spacegaits_ocp.solve.solve` for one problem, whatever its model.

    Attributes
    ----------
    problem : Problem
    backend : str
        Name of the back end that solved it (:data:`~spacegaits_ocp.solve.backends.BACKENDS`).
    solution : object
        The final gait (also when something failed: what was computed); it has ``costs``
        (J1, J2, J3 and the model's others), ``design`` ({name: value}), ``solver``
        (:class:`~spacegaits_ocp.transcription.solution.SolverInfo`) and ``sample(t)``.
    checks : CheckReport
    success : bool
        IPOPT succeeded on the final mesh and every check passed.
    reason : str
        Empty on success, else IPOPT's status and / or the failed checks.
    history : list of dict
        One entry per solve after the multistart: mesh, status, iterations, objective, role.
    starts : list of dict
        One entry per multistart guess on the first mesh.
    ocp : object
        The back end's NLP of the final mesh (for multipliers and block values).
    nlp_result : NLPResult
        IPOPT's result on the final mesh.
    search : dict or None
        The design search (profile over k and its certificate) when one ran.
    notes : list of str
        What the reader of the result should know (e.g. a profile point reported instead of
        the joint solve).
    """

    problem: object
    backend: str
    solution: object
    checks: CheckReport
    success: bool
    reason: str
    history: list = field(default_factory=list)
    starts: list = field(default_factory=list)
    ocp: object = field(default=None, repr=False)
    nlp_result: object = field(default=None, repr=False)
    search: dict | None = None
    notes: list = field(default_factory=list)

    @property
    def cost(self) -> float:
        """The value of the problem's own cost on the final gait."""
        return float(self.solution.costs[self.problem.cost])
