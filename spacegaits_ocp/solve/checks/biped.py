"""Physical checks of a solved biped gait (free collocation), each with its value and tolerance.

- ``reintegration``: an independent high-accuracy integration (CVODES) of
  the stance with the same piecewise-constant inputs agrees with the collocated
  states (max abs error over mesh and collocation points).
- ``dense_grf_unilateral``, ``dense_friction_cone``, ``dense_clearance``: the path
  constraints hold on a dense grid of the integrated trajectory between the
  collocation points (violation relative to the weight m g, clearance to l0).
- ``impact_momentum``: angular momentum about the new stance foot is conserved
  through the impact (relative error), computed from the pre-impact state and
  the relabelled post-impact state.
- ``impact_map``: the solved impact agrees with the model's explicit impact map.
- ``impulse_cone``, ``liftoff``: the impulse is unilateral and in the cone, the
  former stance foot lifts off.
- ``passive_energy``: with u = 0 the stance conserves T + V from the gait's
  initial state for the step time (relative drift).

Beside the checks, :func:`margins` measures on the same dense grid how far the gait stays from
the limits (friction use, least normal force, clearance, actuator use); ``summary.json`` reports
them as ``margins`` beside the problem file's requested ``gait.mu_margin``, ``gait.normal_force_min``,
``gait.clearance_height`` and ``actuators.use_max``.
"""

from __future__ import annotations

import numpy as np

from spacegaits_ocp.simulate.reintegrate import integrate_passive, reintegrate
from spacegaits_ocp.solve.result import Check, CheckReport
from spacegaits_ocp.transcription.clearance import clearance_profile
from spacegaits_ocp.transcription.solution import Solution, evaluate_columns


def check_solution(sol: Solution, tolerances: dict, clearance: bool, clearance_height: float = 0.0,
                   input_limits: np.ndarray | None = None) -> CheckReport:
    """Run every check on a solved biped gait.

    Parameters
    ----------
    sol : Solution
    tolerances : dict
        The problem's ``[checks]`` table.
    clearance : bool
        Whether the swing foot must stay above the ground inside the step.
    clearance_height : float
        ``gait.clearance_height`` [m] (for :func:`margins`).
    input_limits : numpy.ndarray, optional
        (4,) the actuator limits [N m, N m, N, N] (``actuators.torque_max``, ``force_max``), for
        :func:`margins`' actuator use; None leaves it out.
    """
    model, p, par = sol.model, sol.p, sol.params
    stance = model.stance
    reint = reintegrate(stance.ode, sol.mesh_times, sol.X, sol.collocation_times, sol.Xc, sol.U, p,
                        dense_points=tolerances["dense_points"])
    checks = {
        "reintegration": Check("reintegration", reint.global_error, tolerances["state_tolerance"],
                               "max abs state error [rad, m, rad/s, m/s]"),
    }

    # Path constraints on the dense grid of the integrated (physical) trajectory.
    n = reint.t_dense.size
    P = np.tile(p[:, None], n)
    (xdot,) = evaluate_columns(stance.ode, reint.x_dense, reint.u_dense, P)
    out = dict(zip(stance.outputs.name_out(), evaluate_columns(stance.outputs, reint.x_dense, xdot, reint.u_dense, P)))
    weight = par.total_mass * par.gravity
    Fx, Fy = out["grf"]
    mu = par.friction
    unilateral = np.maximum(-Fy, 0) / weight
    cone = np.maximum(np.abs(Fx) - mu * Fy, 0) / weight
    per_point = np.maximum(unilateral, cone)
    ftol = tolerances["force_tolerance"]
    checks["dense_grf_unilateral"] = Check("dense_grf_unilateral", float(unilateral.max()), ftol,
                                           "max(-F_y)/(m g)")
    checks["dense_friction_cone"] = Check("dense_friction_cone", float(cone.max()), ftol,
                                          "max(|F_x| - mu F_y)/(m g)")
    if clearance:
        # The foot starts and ends on the ground: judge strictly inside the step.
        inside = (reint.t_dense > sol.mesh_times[0]) & (reint.t_dense < sol.mesh_times[-1])
        below = np.maximum(-out["swing_foot"][1], 0) / par.leg_length
        below = np.where(inside, below, 0.0)
        checks["dense_clearance"] = Check("dense_clearance", float(below.max()), ftol,
                                          "max(-y_swing)/l0")
        per_point = np.maximum(per_point, below)
    interval_violation = np.zeros(sol.N)
    np.maximum.at(interval_violation, reint.interval_dense, per_point)

    # Impact: momentum, agreement with the explicit map, impulse and lift-off.
    xT = sol.X[:, -1]
    checks["impact_momentum"] = impact_momentum_check(sol, tolerances["momentum_tolerance"])
    x_plus_map, impulse_map, _ = model.impact(xT, p)
    map_err = max(float(np.max(np.abs(np.array(x_plus_map).ravel() - sol.x_plus))),
                  float(np.max(np.abs(np.array(impulse_map).ravel() - sol.impulse))))
    checks["impact_map"] = Check("impact_map", map_err, tolerances["state_tolerance"],
                                 "max |solved - explicit map| (state, impulse)")
    checks.update(impulse_checks(sol))
    checks["passive_energy"] = passive_energy_check(sol, tolerances["energy_tolerance"])
    found = margins(sol, reint.t_dense, out, clearance_height if clearance else None, input_limits)
    return CheckReport(checks=checks, refinement={"reintegration": reint, "interval_violation": interval_violation},
                       details={"margins": found})


def margins(sol: Solution, t_dense: np.ndarray, out: dict, clearance_height: float | None,
            input_limits: np.ndarray | None) -> dict:
    """How far the gait stays from its limits, on the dense grid of the re-integration.

    Parameters
    ----------
    sol : Solution
    t_dense : numpy.ndarray
        (n,) dense times [s].
    out : dict
        The stance outputs on that grid (``grf`` (2, n), ``swing_foot`` (2, n), ...).
    clearance_height : float or None
        The clearance profile's height [m] (None: no clearance constraint).
    input_limits : numpy.ndarray or None
        (4,) actuator limits.

    Returns
    -------
    dict
        ``friction_use`` max |F_x| / (mu F_y) over the step (where F_y > 0; the gait asks for at
        most ``gait.mu_margin``), ``impulse_friction_use`` |L_x| / (mu L_y), ``normal_force_min``
        min F_y / (m g), ``clearance_above_profile_min`` [m] min of y_swing - h 4 s (1 - s) strictly
        inside the step, ``swing_foot_height_max`` [m], and ``actuator_use`` max |u_i| / limit_i
        (the gait asks for at most ``actuators.use_max``).
    """
    par = sol.params
    mu = par.friction
    Fx, Fy = out["grf"]
    loaded = Fy > 0
    found = {
        "friction_use": float(np.max(np.abs(Fx[loaded]) / (mu * Fy[loaded]))) if np.any(loaded) else None,
        "impulse_friction_use": float(abs(sol.impulse[0]) / (mu * sol.impulse[1])) if sol.impulse[1] > 0 else None,
        "normal_force_min": float(Fy.min() / (par.total_mass * par.gravity)),
        "swing_foot_height_max": float(out["swing_foot"][1].max()),
    }
    if clearance_height is not None:
        T = sol.mesh_times[-1] - sol.mesh_times[0]
        s = (t_dense - sol.mesh_times[0]) / T
        inside = (s > 0.0) & (s < 1.0)
        gap = out["swing_foot"][1] - clearance_profile(clearance_height, s)
        found["clearance_above_profile_min"] = float(gap[inside].min()) if np.any(inside) else None
    if input_limits is not None:
        found["actuator_use"] = float(np.max(np.abs(sol.U) / np.asarray(input_limits, float)[:, None]))
    return found


def impact_momentum_check(sol: Solution, tolerance: float) -> Check:
    """Relative change of angular momentum about the new stance foot through the impact."""
    model, p = sol.model, sol.p
    xT = sol.X[:, -1]
    swing = np.array(model.kinematics(x=xT, p=p)["swing_foot"]).ravel()
    H_pre = float(model.angular_momentum(xT, swing, p))
    H_post = float(model.angular_momentum(sol.x_plus, np.zeros(2), p))
    return Check("impact_momentum", abs(H_post - H_pre) / max(abs(H_pre), 1e-12), tolerance,
                 "|H+ - H-|/|H-| about the new stance foot")


def impulse_checks(sol: Solution) -> dict[str, Check]:
    """The impact impulse in the friction cone and the former stance foot lifting off."""
    lx, ly = sol.impulse
    mu = sol.params.friction
    cone_imp = max(0.0, -ly, abs(lx) - mu * ly) / max(abs(ly), 1e-12)
    vy = float(sol.lifted_foot_velocity[1])
    return {
        "impulse_cone": Check("impulse_cone", cone_imp, 1e-6, "max(-L_y, |L_x| - mu L_y)/|L_y|"),
        "liftoff": Check("liftoff", max(0.0, -vy), 0.0, "downward velocity of the former stance foot [m/s]"),
    }


def passive_energy_check(sol: Solution, tolerance: float) -> Check:
    """Drift of T + V over a passive (u = 0) stance from the gait's initial state, for any k
    (the model's stance ODE integrated by :func:`~spacegaits_ocp.simulate.reintegrate.integrate_passive`)."""
    stance, p = sol.model.stance, sol.p
    _, xs = integrate_passive(stance.ode, sol.X[:, 0], sol.step_time, stance.nu, p)
    n = xs.shape[1]
    E = sum(e.ravel() for e in evaluate_columns(stance.energy, xs, np.tile(p[:, None], n)))
    scale = max(abs(E[0]), float(np.max(np.abs(E))), 1e-12)
    return Check("passive_energy", float(np.max(np.abs(E - E[0]))) / scale, tolerance,
                 "max |E - E0| / |E0|, u = 0")
