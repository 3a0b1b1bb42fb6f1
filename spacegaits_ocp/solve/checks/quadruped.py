"""Physical checks of a solved quadruped stride (each a :class:`~spacegaits_ocp.solve.result.Check`).

- ``reintegration``: every phase integrated independently (CVODES, tolerance 1e-13) with
  the optimal piecewise-constant torques agrees with the collocated states (massless legs:
  the body states, since an airborne massless leg's angle is placed, not integrated);
- ``passive_energy``: with c = 0 and tau = 0 each phase conserves T + V from its start;
- ``dense_leg_force``: the stance legs' axial force stays >= 0 on the dense re-integrated grid.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from spacegaits_ocp.simulate.reintegrate import integrate_passive, reintegrate
from spacegaits_ocp.solve.result import Check, CheckReport
from spacegaits_ocp.transcription.clearance import clearance_profile


def phase_rhs(ph, massless: bool, n_body: int = 3):
    """``rhs(x, u, p) -> xdot`` of a phase for integration (``n_body`` body coordinates first).

    The model's ``ode``, except for massless legs (``m_l = I_l = 0``) in a phase with an
    airborne leg: there the airborne leg's rows of the mass matrix vanish (its angle is
    placed, not integrated), so ``ode`` is singular.  Then the body's accelerations solve
    the body rows ``M_bb qdd_b = Q_b - h_b`` exactly (``M`` has no body-leg coupling), and
    the leg angle is given ``qdd = tau`` (its residual row reads ``0 = tau``) so that the
    system stays regular; only the body states are physical in that case.
    """
    if not (massless and ph.airborne_legs):
        return ph.ode
    nq = ph.nq
    x, u, p = ca.SX.sym("x", ph.nx), ca.SX.sym("u", ph.nu), ca.SX.sym("p", ph.np)
    M = ph.mass_matrix(x, p)
    r = ph.residual(x, ca.vertcat(x[nq:], ca.SX.zeros(nq)), u, p)[nq:]  # h - Q
    mask = ca.diag(ca.DM([0.0] * n_body + [1.0] * (nq - n_body)))
    qdd = ca.solve(M + mask, -r)
    return ca.Function(f"{ph.name}_body_rhs", [x, u, p], [ca.vertcat(x[nq:], qdd)], ["x", "u", "p"], ["xdot"])


def body_rows(ph, n_body: int = 3) -> np.ndarray:
    """Indices of the ``n_body`` body coordinates and their rates in a phase's state vector."""
    nq = ph.nq
    return np.r_[0:n_body, nq:nq + n_body]


def _last_line(err: Exception) -> str:
    """The last line of an integrator's error message (CasADi's names the failure there)."""
    text = str(err).strip()
    return text.splitlines()[-1] if text else type(err).__name__


def check_stride(ocp, res, tolerances: dict) -> CheckReport:
    """Re-integrate every phase with its optimal torques, check passive energy and stance forces.

    Parameters
    ----------
    ocp : QuadrupedGaitOCP
    res : QuadrupedGaitResult
    tolerances : dict
        ``state_tolerance``, ``energy_tolerance``, ``force_tolerance`` (the problem's [checks]).
    """
    massless = ocp.massless_legs
    W = ocp.weight
    ic = ocp.names.index("c")
    per_phase, local, worst_force = [], [], 0.0
    worst_state, worst_energy = 0.0, 0.0
    dense, failed = [], []
    for j, (ph, v) in enumerate(zip(ocp.phases, res.phases)):
        rhs = phase_rhs(ph, massless, ocp.model.body_coordinates)
        rows = body_rows(ph, ocp.model.body_coordinates) if (massless and ph.airborne_legs) else np.arange(ph.nx)
        try:
            ri = reintegrate(rhs, v.mesh_times, v.X, v.collocation_times, v.Xc, v.U, v.p)
        except RuntimeError as err:
            # the integrator cannot follow the stride (e.g. an unphysical iterate of a failed
            # solve): the re-integration check fails and says where, the other phases go on
            failed.append(f"{v.prefix}: {_last_line(err)}")
            worst_state = worst_energy = float("inf")
            per_phase.append({"phase": v.prefix, "reintegration_error": float("inf"), "passive_energy_drift": None,
                              "compared": "integration failed"})
            local.append(np.full(v.U.shape[1], np.inf))
            continue
        dense.append((j, ph, v, ri, rhs))
        if len(rows) < ph.nx:
            # massless airborne leg: compare the body states (at the mesh points, integrating
            # the whole phase from x(0); interval-local errors on the body rows)
            glob = float(np.max(np.abs(ri.mesh_states[rows] - v.X[rows])))
            loc = np.array([float(np.max(np.abs(ri.mesh_states[rows, k + 1] - v.X[rows, k + 1])))
                            for k in range(v.U.shape[1])])
        else:
            glob, loc = ri.global_error, ri.local_error
        if ph.stance_legs:  # axial force on the dense re-integrated grid
            n = ri.x_dense.shape[1]
            out = ph.liftoff.map(n)(x=ri.x_dense, p=np.tile(v.p[:, None], n))
            for leg in ph.stance_legs:
                worst_force = max(worst_force, float(-np.min(np.array(out[f"liftoff_{leg}"]).ravel())) / W)
        # passive energy: c = 0, tau = 0 from the phase's collocated start
        p0 = v.p.copy()
        p0[ic] = 0.0
        try:
            _, X = integrate_passive(rhs, v.X[:, 0], v.duration, ph.nu, p0, samples=50)
        except RuntimeError as err:
            failed.append(f"{v.prefix} (passive): {_last_line(err)}")
            X = np.full((ph.nx, 2), np.nan)
        E = []
        for x in X.T:
            e = ph.energy(x=x, p=p0)
            E.append(float(e["kinetic"]) + float(e["potential_gravity"]) + float(e["potential_spring"]))
        E = np.array(E)
        scale = max(abs(E[0]), 1e-12)
        drift = float(np.max(np.abs(E - E[0])) / scale) if np.all(np.isfinite(E)) else float("inf")
        worst_state = max(worst_state, glob)
        worst_energy = max(worst_energy, drift)
        per_phase.append({"phase": v.prefix, "reintegration_error": glob, "passive_energy_drift": drift,
                          "compared": "body states" if len(rows) < ph.nx else "all states"})
        local.append(np.asarray(loc))
    note = ("massless legs: airborne leg angles are placed, not integrated; body states compared"
            if massless else "")
    failures = "".join(f"; integration failed in {f}" for f in failed)
    checks = {
        "reintegration": Check("reintegration", worst_state, tolerances["state_tolerance"], "m, rad, m/s, rad/s",
                               "CVODES (tolerance 1e-13) per phase with the optimal piecewise-constant torques; "
                               + note + failures),
        "passive_energy": Check("passive_energy", worst_energy, tolerances["energy_tolerance"], "-",
                                "relative drift of T + V, c = 0 and tau = 0, each phase from its start" + failures),
        "dense_leg_force": Check("dense_leg_force", worst_force, tolerances["force_tolerance"], "-",
                                 "most negative axial stance force on the dense grid / weight"),
    }
    return CheckReport(checks=checks, refinement={"per_phase": per_phase, "local_error": local},
                       details={"checks_per_phase": per_phase, "margins": margins(ocp, res, dense)})


def margins(ocp, res, dense) -> dict:
    """How far the stride stays from its limits, on the dense re-integrated grid of each phase.

    Parameters
    ----------
    ocp : QuadrupedGaitOCP
    res : QuadrupedGaitResult
    dense : list of (int, Phase, PhaseValues, Reintegration, casadi.Function)
        One per re-integrated phase: its index, phase, values, re-integration (``t_dense``,
        ``x_dense``, ``u_dense``) and the ``rhs(x, u, p)`` it integrated (:func:`phase_rhs`).

    Returns
    -------
    dict
        ``friction_use`` max |F_t| / (mu F_n) over the stance feet where F_n > 0 (the gait asks
        for at most ``gait.mu_margin``); ``normal_force_min`` min F_n / (m_t g) inside the window
        of ``gait.normal_force_min`` (:meth:`~spacegaits_ocp.transcription.quadruped.nlp.QuadrupedGaitOCP.normal_force_window`);
        ``clearance_above_profile_min`` [m] min over the airborne feet, strictly inside their
        swing, of their height above the terrain minus h 4 s (1 - s) (after a lift-off, above the
        foot's height at the phase's start when that is below the terrain, as the NLP states it; legs with mass only: a
        massless airborne leg's angle is placed, not integrated); ``actuator_use``
        max |tau| / torque_max.
    """
    s = ocp.settings
    mu, W = ocp.value("friction"), ocp.weight
    use, n_min, gap = [], [], []
    durations = np.array([v.duration for v in res.phases])
    for j, ph, v, ri, rhs in dense:
        n = ri.x_dense.shape[1]
        frac = (ri.t_dense - v.mesh_times[0]) / v.duration
        P = np.tile(v.p[:, None], n)
        if ph.stance_legs:
            xdot = np.array(rhs.map(n)(ri.x_dense, ri.u_dense, P))
            out = ph.outputs.map(n)(x=ri.x_dense, xdot=xdot, u=ri.u_dense, p=P)
            for leg in ph.stance_legs:
                r = np.array(out[f"friction_margin_{leg}"])
                # tangential force: the norm over the tangent axes' row pairs (the Coulomb cone)
                fn = (r[0] + r[1]) / (2.0 * mu)
                ft = np.sqrt(sum((0.5 * (r[i + 1] - r[i])) ** 2 for i in range(0, r.shape[0], 2)))
                loaded = fn > 1e-9 * W
                if np.any(loaded):
                    use.append(float(np.max(np.abs(ft[loaded]) / (mu * fn[loaded]))))
                window = ocp.normal_force_window(j, leg, frac)
                if np.any(window):
                    n_min.append(float(fn[window].min() / W))
        if s.clearance and ph.airborne_legs and not ocp.massless_legs:
            td = ph.touchdown.map(n)(x=ri.x_dense, p=P)
            for leg in ph.airborne_legs:
                s_sw = ocp.swing_fraction(j, leg, frac, durations)
                inside = (s_sw > 0.0) & (s_sw < 1.0)
                h = np.array(td[f"touchdown_{leg}"]).ravel() - clearance_profile(s.clearance_height, s_sw)
                if leg in ocp.lifted_into(j):  # the floor of a just-lifted foot: its height at x_j(0)
                    h -= min(float(h[0]), 0.0)
                if np.any(inside):
                    gap.append(float(h[inside].min()))
    U = np.hstack([v.U for v in res.phases])
    return {"friction_use": max(use) if use else None,
            "normal_force_min": min(n_min) if n_min else None,
            "clearance_above_profile_min": min(gap) if gap else None,
            "actuator_use": float(np.max(np.abs(U)) / s.torque_max) if U.size else None}
