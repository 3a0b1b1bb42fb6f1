"""Energy costs of a gait, normalised by weight and distance.

J1 = 1/(m g L) int sum_i u_i^2 dt                 motor heat (springs excluded)
J2 = 1/(m g L) int sum_i |P_i| dt, P_i = u_i qd_i    absolute motor mechanical power
J3 = gamma J1 + J2

m total mass [kg], g gravity [m/s^2], L distance travelled [m] (the step length).
J2 enters an NLP exactly, through slack variables: P_i = P_i+ - P_i-, P_i+/- >= 0,
integrand P_i+ + P_i- (at the optimum one of the two is zero), never a smoothed |x|.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from spacegaits_ocp.models.phase import Phase
from spacegaits_ocp.transcription.collocation import PhaseGrid
from spacegaits_ocp.transcription.nlp import NLP

COST_NAMES = ("J1", "J2", "J3")
#: Speed [m/s] that turns the weight m g into a typical actuator power (slack scaling).
POWER_SPEED = 0.1


@dataclass
class CostExpressions:
    """The three costs as expressions of the decision vector.

    Attributes
    ----------
    objective : casadi.MX
        What the NLP minimises (the chosen cost, J2 through slacks).
    J1, J2, J3 : casadi.MX
        Each cost with J2 as the plain quadrature of |P| (for evaluating every
        cost on every solution).
    """

    objective: ca.MX
    J1: ca.MX
    J2: ca.MX
    J3: ca.MX

    def as_dict(self) -> dict[str, ca.MX]:
        return {"J1": self.J1, "J2": self.J2, "J3": self.J3}


def energy_integrand(phase: Phase) -> ca.Function:
    """``integrand(x, xdot, u, p) -> [sum_i u_i^2, P_1 .. P_nu]`` (1 + nu,).

    P is the phase's ``power`` output: the mechanical power of each actuator [W].
    """
    x, xdot, u, p = (ca.SX.sym(n, phase.outputs.size1_in(i)) for i, n in enumerate(("x", "xdot", "u", "p")))
    power = phase.outputs(x=x, xdot=xdot, u=u, p=p)["power"]
    return ca.Function(f"{phase.name}_energy_integrand", [x, xdot, u, p],
                       [ca.vertcat(ca.sumsqr(u), power)], ["x", "xdot", "u", "p"], ["l"])


def heat_integral(grid: PhaseGrid) -> ca.MX:
    """int_0^T sum_i u_i^2 dt [N^2 s], exactly: u is constant on each interval, sum_k h_k |u_k|^2
    (what the collocation quadrature gives, its weights on an interval summing to the
    interval's length; written from U so that the constraints stay linear in the interval
    kernel's outputs, see :mod:`.transcription.assembly`)."""
    return ca.sum2(grid.h * ca.sum1(grid.U**2))


def power_at_collocation(grid: PhaseGrid) -> ca.MX:
    """(nu, N d) actuator powers P at the collocation points [W]."""
    return grid.integrand_values[1:, :]


def absolute_power_integral(grid: PhaseGrid) -> ca.MX:
    """int_0^T sum_i |P_i| dt by the collocation quadrature [J] (non-smooth; for evaluation)."""
    return ca.sum2(grid.weights * ca.sum1(ca.fabs(power_at_collocation(grid))))


def absolute_power_integral_slack(nlp: NLP, grid: PhaseGrid, power_scale: float = 1.0) -> ca.MX:
    """int_0^T sum_i |P_i| dt with slack variables, for an NLP objective [J].

    ``power_scale`` [W] is a typical actuator power (IPOPT scaling of the slacks).

    Declares blocks ``<phase>.power_pos`` and ``<phase>.power_neg`` (nu, N d), >= 0.
    """
    P = power_at_collocation(grid)
    name = grid.phase.name
    pos = nlp.variable(f"{name}.power_pos", P.shape, lb=0.0, scale=power_scale)
    neg = nlp.variable(f"{name}.power_neg", P.shape, lb=0.0, scale=power_scale)
    nlp.constraint(f"{name}.power_split", P - (pos - neg), 0, 0, scale=power_scale)
    return ca.sum2(grid.weights * ca.sum1(pos + neg))


def build_costs(nlp: NLP, grid: PhaseGrid, cost: str, gamma: float, weight: float,
                distance: ca.MX) -> CostExpressions:
    """Declare the chosen cost as the objective and return all three.

    The grid must have been built with :func:`energy_integrand` as its integrand.

    Parameters
    ----------
    cost : str
        ``"J1"``, ``"J2"`` or ``"J3"``.
    gamma : float
        Weight of J1 in J3 [-].
    weight : float
        m g [N].
    distance : casadi.MX
        Distance travelled L [m].
    """
    if cost not in COST_NAMES:
        raise ValueError(f"cost must be one of {COST_NAMES}")
    norm = 1.0 / (weight * distance)
    J1 = norm * heat_integral(grid)
    J2 = norm * absolute_power_integral(grid)
    J3 = gamma * J1 + J2
    if cost == "J1":
        objective = J1
    else:
        J2_slack = norm * absolute_power_integral_slack(nlp, grid, power_scale=weight * POWER_SPEED)
        objective = J2_slack if cost == "J2" else gamma * J1 + J2_slack
    return CostExpressions(objective=objective, J1=J1, J2=J2, J3=J3)


def split_power(power: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positive and negative parts (P+, P-) of powers, P = P+ - P-, both >= 0."""
    return np.maximum(power, 0.0), np.maximum(-power, 0.0)
