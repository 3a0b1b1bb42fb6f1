"""Physical checks of a solved HZD step (each a :class:`~spacegaits_ocp.solve.result.Check`).

- the zero dynamics (theta, theta_dot) integrated from theta+: the quadrature error of the
  NLP is the largest relative difference of theta_dot at the nodes and of the step time
  (``zero_dynamics_quadrature``, ``step_time_quadrature``), and the cost by a dense Simpson
  rule on that trajectory (``cost_quadrature``);
- the full 10-state dynamics under the input-output linearising controller from the
  post-impact state to the touchdown event, then the impact map: it must reproduce the
  orbit (``closed_loop_reintegration``) and close it (``periodicity``);
- the path constraints on a dense grid of that trajectory, the impact (momentum, impulse
  cone, lift-off, invariance of the Bezier construction), passive energy conservation, and
  delta_zero^2 inside [margin, 1 - margin].
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import simpson

from spacegaits_ocp.fast_function import FastFunction
from spacegaits_ocp.models.biped import BipedModel
from spacegaits_ocp.models.biped_controller import VirtualConstraints
from spacegaits_ocp.models.biped_hzd import BipedHZDModel
from spacegaits_ocp.problem import Problem
from spacegaits_ocp.simulate.biped_closed_loop import ClosedLoop
from spacegaits_ocp.solve.checks.biped import impact_momentum_check, impulse_checks, passive_energy_check
from spacegaits_ocp.solve.hzd_solution import SAMPLE_INTERVALS, HZDSolution, check_functions, mapped
from spacegaits_ocp.solve.result import Check, CheckReport

#: Relative tolerance of the node quadrature of the cost against a dense Simpson rule ...
COST_TOLERANCE = 1e-3
#: ... on this many points of the integrated step.
DENSE_COST_POINTS = 4001


class FastClosedLoop(ClosedLoop):
    """:class:`~spacegaits_ocp.simulate.biped_closed_loop.ClosedLoop` of an HZD gait whose
    right-hand side and touchdown kinematics are evaluated buffered (the same Functions, ~20x
    less call overhead; the step, events and tolerances are the parent's)."""

    def __init__(self, model: BipedModel, hzd: BipedHZDModel, vc: VirtualConstraints, p, step_length: float,
                 closed_loop=None, scuffing: bool = False, leg_deflection_max: float = 0.0):
        super().__init__(model, hzd, vc, p, step_length, scuffing=scuffing, leg_deflection_max=leg_deflection_max)
        self._rhs = FastFunction(closed_loop if closed_loop is not None else hzd.closed_loop)
        self._kin = FastFunction(model.kinematics)
        self._swing = model.kinematics.name_out().index("swing_foot")
        self._flat = (np.asarray(vc.a, float).ravel(order="F"), vc.theta_plus, vc.theta_minus,
                      np.asarray(self.gains, float), self.p)

    def rhs(self, _t, x):
        return self._rhs.call_nocopy(x, *self._flat)[0].copy()

    def swing_foot(self, x) -> np.ndarray:
        return self._kin.call_nocopy(x, self.p)[self._swing].copy()


def check_hzd_solution(sol: HZDSolution, problem: Problem) -> CheckReport:
    """Every physical check of an HZD step (see the module docstring)."""
    tol = problem["checks"]
    gait = problem["gait"]
    par, model, p = sol.params, sol.model, sol.p
    stol, ftol = tol["state_tolerance"], tol["force_tolerance"]
    checks: dict[str, Check] = {}
    zd = sol.zd_check
    rel = np.abs(zd["theta_dot_at"] - sol.theta_dot_nodes) / np.maximum(np.abs(sol.theta_dot_nodes), 1e-12)
    checks["zero_dynamics_quadrature"] = Check(
        "zero_dynamics_quadrature", float(np.max(rel)) if np.all(np.isfinite(rel)) else float("inf"), stol,
        "max |theta_dot(NLP) - theta_dot(integrated)| / theta_dot over the nodes")
    checks["step_time_quadrature"] = Check(
        "step_time_quadrature", abs(sol.step_time_quadrature - zd["T"]) / sol.step_time
        if zd["reached"] else float("inf"), stol, "|T(quadrature) - T(integrated)| / T")

    # The costs by a dense Simpson rule on the integrated zero dynamics (|P| has kinks, where
    # the node quadrature converges only algebraically).
    tt = np.linspace(0.0, sol.step_time, DENSE_COST_POINTS)
    fns = sol.check_fns or check_functions(model, sol.hzd, False)
    n = tt.size
    integrand = np.array(mapped(fns.integrand, n)(sol.sample_states(tt), sol.sample_state_derivatives(tt),
                                                  sol.sample_inputs(tt), np.tile(p[:, None], n)))  # sum u^2, P_i
    norm = 1.0 / (par.total_mass * par.gravity * sol.step_length)
    J1 = norm * simpson(integrand[0], x=tt)
    J2 = norm * simpson(np.sum(np.abs(integrand[1:]), axis=0), x=tt)
    dense_costs = {"J1": J1, "J2": J2, "J3": problem[""]["gamma"] * J1 + J2}
    sol.costs_dense = dense_costs
    c = sol.cost
    checks["cost_quadrature"] = Check("cost_quadrature", abs(dense_costs[c] - sol.costs[c]) / abs(dense_costs[c]),
                                      COST_TOLERANCE, f"|{c}(nodes) - {c}(dense Simpson)| / {c}")

    # The full closed loop from the post-impact state on the surface.
    vc = VirtualConstraints(a=sol.a, theta_plus=sol.theta_plus, theta_minus=sol.theta_minus, source="hzd")
    loop = FastClosedLoop(model, sol.hzd, vc, p, sol.step_length, closed_loop=fns.closed_loop,
                          scuffing=not gait["clearance"], leg_deflection_max=gait["leg_deflection_max"])
    x0 = sol.X[:, 0]
    step = loop.step(x0, 1.5 * sol.step_time + 0.1, samples=tol["dense_points"] * SAMPLE_INTERVALS)
    ref = sol.sample_states(step.t)
    err = float(np.max(np.abs(step.x - ref))) if step.touchdown else float("inf")
    err = max(err, abs(step.duration - sol.step_time))
    checks["closed_loop_reintegration"] = Check(
        "closed_loop_reintegration", err, stol,
        "max |x(full closed loop) - x(zero dynamics)| [rad, m, rad/s, m/s] and |T(touchdown) - T| [s]")
    x_next = loop.impact(step.x_end)[0]
    checks["periodicity"] = Check("periodicity", float(np.max(np.abs(x_next - x0))) if step.touchdown
                                  else float("inf"), stol, "max |Delta(x(T)) - x(0)| of the closed loop")

    # Path constraints on the integrated trajectory.
    n = step.t.size
    P = np.tile(p[:, None], n)
    st = model.stance
    xdot = np.array(mapped(st.ode, n)(step.x, step.u, P))
    out = dict(zip(st.outputs.name_out(), [np.array(o) for o in mapped(st.outputs, n)(step.x, xdot, step.u, P)]))
    weight = par.total_mass * par.gravity
    Fx, Fy = out["grf"]
    checks["dense_grf_unilateral"] = Check("dense_grf_unilateral", float(np.max(np.maximum(-Fy, 0)) / weight),
                                           ftol, "max(-F_y)/(m g)")
    checks["dense_friction_cone"] = Check(
        "dense_friction_cone", float(np.max(np.maximum(np.abs(Fx) - par.friction * Fy, 0)) / weight), ftol,
        "max(|F_x| - mu F_y)/(m g)")
    if gait["clearance"]:
        inside = (step.t > 0.02 * sol.step_time) & (step.t < 0.98 * step.duration)
        below = np.where(inside, np.maximum(-out["swing_foot"][1], 0), 0.0) / par.leg_length
        checks["dense_clearance"] = Check("dense_clearance", float(below.max()), ftol, "max(-y_swing)/l0")
    act = problem["actuators"]
    ub = np.array([act["torque_max"], act["torque_max"], act["force_max"], act["force_max"]])
    checks["dense_actuator_limits"] = Check(
        "dense_actuator_limits", float(np.max(np.maximum(np.abs(step.u) / ub[:, None] - 1, 0))), ftol,
        "max(|u_i| / u_max - 1)")

    # Impact.
    checks["impact_momentum"] = impact_momentum_check(sol, tol["momentum_tolerance"])
    qb, dqb, _ = (np.array(o).ravel() for o in sol.hzd.virtual_constraint(sol.a, sol.theta_plus,
                                                                          sol.theta_minus, sol.theta_plus))
    xp = sol.x_plus
    inv_err = max(float(np.max(np.abs(xp[:4] - qb))), abs(xp[4] - sol.theta_plus),
                  float(np.max(np.abs(xp[5:9] - dqb * xp[9]))))
    checks["impact_invariance"] = Check("impact_invariance", inv_err, 1e-9,
                                        "max |Delta(x-) - surface at theta+| (pose and velocity)")
    checks.update(impulse_checks(sol))
    margin = problem["transcription"]["stability_margin"]
    checks["delta_zero_sq"] = Check("delta_zero_sq", sol.delta_zero_sq, 1.0 - margin + 1e-6,
                                    "delta_zero^2 (orbit exponentially stable for 0 < delta_zero^2 < 1)")
    checks["passive_energy"] = passive_energy_check(sol, tol["energy_tolerance"])
    return CheckReport(checks=checks)


# ------------------------------------------------------------------ the solve
