"""What the biped's two transcriptions (free collocation and HZD) share: the IPOPT scales,
the model parameters of a problem file and the analytic guess's knobs and their random draws.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from spacegaits_ocp.models.biped import BipedParameters
from spacegaits_ocp.problem import Problem

#: Typical hip torque [N m] (IPOPT scaling of u1, u2; u3, u4 scale with the weight m g).
TORQUE_SCALE = 50.0
#: IPOPT minimises OBJECTIVE_SCALE[cost] * cost: J2 and J3 are O(0.1), J1 O(1..100).
OBJECTIVE_SCALE = {"J1": 1.0, "J2": 10.0, "J3": 10.0}


def robot_parameters(problem: Problem) -> BipedParameters:
    """The ``[robot]`` and ``[environment]`` tables of a problem file as :class:`BipedParameters`."""
    return BipedParameters(**problem["robot"], gravity=problem.gravity,
                           slope=math.radians(problem["environment"]["slope"]))


def declare_friction_keys(nlp, Fy, impulse, friction: float, mu_margin: float) -> None:
    """Record, for the multipliers in the file's terms, how ``robot.friction`` and
    ``gait.mu_margin`` enter the constraint groups ``grf.friction_cone`` (rows
    ``+-F_x - mu_margin mu F_y``, F_y the stance normal force at each point) and
    ``impulse.friction_cone`` (``+-L_x - mu_margin mu L_y``, ``impulse`` = (L_x, L_y)).  Shared by
    the free-collocation and HZD transcriptions."""
    for key, factor in (("robot.friction", mu_margin), ("gait.mu_margin", friction)):
        nlp.key_expression(key, "grf.friction_cone", ca.vec(ca.vertcat(-factor * Fy, -factor * Fy)), "-")
        nlp.key_expression(key, "impulse.friction_cone", ca.vertcat(-factor * impulse[1], -factor * impulse[1]), "-")


def random_stiffness(rng: np.random.Generator, design: dict) -> float:
    """A multistart's stiffness guess [N/m]: log-uniform in [max(k_min, 100), max(k_max, 100)] when
    ``design["k_mode"]`` is free (one draw of ``rng``), else the fixed ``design["k"]``."""
    if design["k_mode"] != "free":
        return design["k"]
    lo, hi = max(design["k_min"], 100.0), max(design["k_max"], 100.0)
    return float(np.exp(rng.uniform(np.log(lo), np.log(hi)))) if hi > lo else lo


@dataclass
class GuessShape:
    """Knobs of the analytic initial guess (varied by the multistart).

    Attributes
    ----------
    step_time : float
        T [s].
    speed : float
        L / T [m/s].
    stiffness : float
        k [N/m].
    swing_retraction : float
        Mid-step shortening of the swing leg [m] (foot clearance).
    stance_compression : float
        Mid-step compression of the stance leg [m].
    torso_lean : float
        Constant torso angle phi_T [rad].
    """

    step_time: float
    speed: float
    stiffness: float
    swing_retraction: float = 0.05
    stance_compression: float = 0.0
    torso_lean: float = 0.0
