"""Sequential design (seed 000): optimise the gait first, then only the stiffness for it.

With the motion q(t) of a solved step held fixed, the leg spring and the leg motor act in
parallel, so the total axial leg force u_i - k q_i that the motion needs does not depend
on k: re-tuning the springs to k changes only the motor forces,

    u_i(k) = u_i(k0) + (k - k0) q_i,   i = 3, 4 (stance and swing leg deflections),

and leaves the hip torques, the ground forces, the impact and the speed as they were.
On the collocation quadrature of the transcription (the NLP's own, so that at k = k0 the
costs are exactly the solution's) J1(k) is a quadratic in k with the closed-form minimiser

    k* = k0 - sum_c w_c (u3 q3 + u4 q4) / sum_c w_c (q3^2 + q4^2),

J2(k) = 1/(m g L) sum_c w_c sum_i |u_i(k) dq_i| is convex and piecewise linear (its minimum
lies on a kink or a bound) and J3 = gamma J1 + J2 is convex (bounded scalar minimisation).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from spacegaits_ocp.transcription.solution import Solution

#: Indices of the leg deflections q3, q4 among the inputs / coordinates.
LEGS = (2, 3)


@dataclass(frozen=True)
class SequentialStiffness:
    """The stiffness that minimises one cost for a fixed motion.

    Attributes
    ----------
    cost : str
        The cost minimised over k.
    k : float
        Its minimiser within the bounds [N/m].
    costs : dict
        J1, J2, J3 of the motion with springs k [-].
    costs_at_k0 : dict
        The same at the solution's own stiffness (equal to ``Solution.costs``).
    max_motor_force : float
        Largest |u3|, |u4| at the collocation points with springs k [N].
    """

    cost: str
    k: float
    costs: dict
    costs_at_k0: dict
    max_motor_force: float


@dataclass(frozen=True)
class _Quadrature:
    w: np.ndarray       # (M,) weights of the collocation points [s]
    u: np.ndarray       # (4, M) inputs at k0 [N m, N]
    q: np.ndarray       # (4, M) coordinates q1..q4 [rad, m]
    dq: np.ndarray      # (4, M) their rates [rad/s, m/s]
    norm: float         # 1 / (m g L) [1/(N m)]


def _quadrature(sol: Solution) -> _Quadrature:
    d = sol.scheme.degree
    h = np.diff(sol.mesh_times)
    w = (h[:, None] * sol.scheme.B[None, 1:]).ravel()
    u = np.repeat(sol.U, d, axis=1)
    weight = sol.params.total_mass * sol.params.gravity
    return _Quadrature(w=w, u=u, q=sol.Xc[:4], dq=sol.Xc[5:9], norm=1.0 / (weight * sol.step_length))


def _inputs(qd: _Quadrature, dk: float) -> np.ndarray:
    u = qd.u.copy()
    for i in LEGS:
        u[i] = u[i] + dk * qd.q[i]
    return u


def costs_with_stiffness(sol: Solution, k: float, gamma: float) -> dict:
    """J1, J2, J3 of the solution's motion with leg springs ``k`` [N/m] (motors adjusted)."""
    qd = _quadrature(sol)
    u = _inputs(qd, k - sol.stiffness)
    J1 = qd.norm * float(qd.w @ np.sum(u ** 2, axis=0))
    J2 = qd.norm * float(qd.w @ np.sum(np.abs(u * qd.dq), axis=0))
    return {"J1": J1, "J2": J2, "J3": gamma * J1 + J2}


def sequential_stiffness(sol: Solution, cost: str, gamma: float, k_min: float = 0.0,
                         k_max: float = 1e5) -> SequentialStiffness:
    """Minimise ``cost`` over k in [k_min, k_max] with the motion of ``sol`` fixed."""
    qd = _quadrature(sol)
    k0 = sol.stiffness

    def value(k: float) -> float:
        return costs_with_stiffness(sol, k, gamma)[cost]

    if cost == "J1":
        num = sum(float(qd.w @ (qd.u[i] * qd.q[i])) for i in LEGS)
        den = sum(float(qd.w @ (qd.q[i] ** 2)) for i in LEGS)
        k = float(np.clip(k0 - num / den, k_min, k_max))
    elif cost == "J2":
        # Kinks where a leg motor's force changes sign: u_i + (k - k0) q_i = 0.
        kinks = [k0 - qd.u[i][j] / qd.q[i][j] for i in LEGS for j in range(qd.w.size) if qd.q[i][j] != 0.0]
        candidates = [k for k in kinks if k_min <= k <= k_max] + [k_min, k_max]
        k = min(candidates, key=value)
    elif cost == "J3":
        k = float(minimize_scalar(value, bounds=(k_min, k_max), method="bounded",
                                  options={"xatol": 1e-6 * max(1.0, k_max)}).x)
    else:
        raise ValueError(f"cost must be J1, J2 or J3, got {cost!r}")
    u = _inputs(qd, k - k0)
    return SequentialStiffness(cost=cost, k=float(k), costs=costs_with_stiffness(sol, k, gamma),
                               costs_at_k0=costs_with_stiffness(sol, k0, gamma),
                               max_motor_force=float(np.abs(u[list(LEGS)]).max()))
