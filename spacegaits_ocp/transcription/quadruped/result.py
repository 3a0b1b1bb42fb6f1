"""One solved quadruped gait (:class:`QuadrupedGaitResult`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from spacegaits_ocp.transcription.multiphase import PhaseValues
from spacegaits_ocp.transcription.nlp import NLPResult


@dataclass
class QuadrupedGaitResult:
    """One solved quadruped gait.

    Attributes
    ----------
    sequence : list of str
        Phase names of the stride.
    success : bool
        IPOPT converged (``Solve_Succeeded`` / ``Solved_To_Acceptable_Level``).
    status : str
        IPOPT's return status.
    iterations : int
    solve_time, build_time : float
        Wall times of the IPOPT call and of the NLP build [s].
    durations : numpy.ndarray
        (n,) phase durations [s].
    k, l0, d : float
        Stiffness [N/m], rest length [m], CoM-to-hip distance [m].
    cost_name : str
    cost : float
        The minimised cost (``seed`` [N^2 m^2] or ``J1``).
    costs : dict
        Both costs evaluated on the solution: ``seed`` and ``J1``.
    mean_abs_torque : float
        1/T int sum |tau| dt [N m].
    stride_time, stride_length, speed : float
        T [s], L [m], L / T [m/s].
    apex_height : float or None
        Ballistic CoM apex of the apex flight [m].
    max_violation : float
        Largest constraint or bound violation.
    phases : list of PhaseValues
        Numeric trajectories per phase.
    nlp : NLPResult
    """

    sequence: list[str]
    success: bool
    status: str
    iterations: int
    solve_time: float
    build_time: float
    durations: np.ndarray
    k: float
    l0: float
    d: float
    cost_name: str
    cost: float
    costs: dict
    mean_abs_torque: float
    stride_time: float
    stride_length: float
    speed: float
    apex_height: float | None
    max_violation: float
    phases: list[PhaseValues] = field(repr=False, default_factory=list)
    nlp: NLPResult | None = field(repr=False, default=None)


__all__ = ["QuadrupedGaitResult"]
